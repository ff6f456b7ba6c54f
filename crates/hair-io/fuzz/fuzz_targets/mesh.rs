//! The OBJ and tfxmesh readers on arbitrary bytes: an error or a mesh whose
//! triangles index its vertices, never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    let result = if which % 2 == 0 {
        hair_io::parse_obj_mesh(bytes, Path::new("fuzz.obj"))
    } else {
        hair_io::parse_tfxmesh(bytes, Path::new("fuzz.tfxmesh"))
    };
    if let Ok(m) = result {
        assert_eq!(m.first_bad_triangle(), None);
    }
});
