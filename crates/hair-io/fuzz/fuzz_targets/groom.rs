//! Every groom reader on arbitrary bytes: an error or a valid groom, never a
//! panic, hang or huge allocation. The first byte picks the reader.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    let result = match which % 4 {
        0 => hair_io::parse_tfx(bytes, Path::new("fuzz.tfx")),
        1 => hair_io::parse_cyhair(bytes, Path::new("fuzz.hair")),
        2 => hair_io::parse_obj_polylines(bytes, Path::new("fuzz.obj")),
        _ => hair_io::parse_groom(bytes, Path::new("fuzz")),
    };
    if let Ok(g) = result {
        assert!(g.validate(hair_io::READ_MIN_SEGMENT).is_ok());
    }
});
