//! The scene TOML parser on arbitrary bytes: a typed error naming the file
//! and a line inside it, or a scene that validates, builds its effects and
//! head motion, and parses again to the same scene. Never a panic.
#![no_main]

use hair_sim::Scene;
use libfuzzer_sys::fuzz_target;

const ORIGIN: &str = "fuzz.toml";

fuzz_target!(|data: &[u8]| {
    // Not text: the pipeline refuses the file by name before parsing.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scene::from_toml_str(text, ORIGIN) {
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with(ORIGIN), "{msg}");
            assert!(e.line() <= text.lines().count() + 1, "{msg}");
        }
        Ok(scene) => {
            if let Err(e) = scene.validate() {
                panic!("parsed but does not validate: {e}");
            }
            for e in &scene.effects {
                let _ = e.needs();
            }
            let _ = scene.head_motion().at(0.5);
            let _ = (
                scene.mesh_paths(),
                scene.density_target_sources(),
                scene.strand_params(),
            );
            assert_eq!(Scene::from_toml_str(text, ORIGIN).ok().as_ref(), Some(&scene));
        }
    }
});
