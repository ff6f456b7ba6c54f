//! Malformed scenes give clear errors naming the key and line.

use hair_sim::effects::WindParams;
use hair_sim::scene::{ColliderSpec, EventSpec};
use hair_sim::{Scene, SceneError};

fn err(text: &str) -> SceneError {
    Scene::from_toml_str(text, "bad.toml").unwrap_err()
}

const GOOD: &str = r#"
frames = 10
output = "run.mcap"

[groom]
path = "hair.tfx"

[strands]
density_kg_m3 = 1300.0

[solver]
dt_s = 0.04
substeps = 4
integrator = "implicit"
linear_solver = "sparse"

[[colliders]]
kind = "mesh"
path = "head.obj"
sdf_resolution = 32

[[colliders]]
kind = "capsule"
a = [0.0, 0.0, 0.0]
b = [0.0, 1.0, 0.0]
radius_m = 0.1

[head]
pivot = [0.0, 1.5, 0.0]
[[head.keyframes]]
time_s = 0.0
[[head.keyframes]]
time_s = 1.0
rotation = [0.0, 0.0, 1.0, 0.0]

[[effects]]
kind = "gravity"
[[effects]]
kind = "wind"
velocity_m_s = [3.0, 0.0, 0.0]
seed = 9
[[effects]]
kind = "collisions"
friction_static = 0.5

[[events]]
action = "teleport"
frame = 5
translation = [10.0, 0.0, 0.0]
"#;

#[test]
fn a_good_scene_parses_with_every_section() {
    let s = Scene::from_toml_str(GOOD, "good.toml").unwrap();
    assert_eq!(s.frames, 10);
    assert_eq!(s.output.as_deref(), Some("run.mcap"));
    assert_eq!(s.groom.path.as_deref(), Some("hair.tfx"));
    assert_eq!(s.solver.kind(), hair_sim::SolverKind::Sparse);
    assert_eq!(s.mesh_paths(), vec!["head.obj"]);
    assert!(matches!(s.colliders[1], ColliderSpec::Capsule { .. }));
    assert_eq!(s.effects.len(), 3);
    assert!(matches!(s.effects[1].get::<WindParams>(), Some(w) if w.seed == 9 && w.turbulence == 0.3));
    assert!(matches!(s.events[0], EventSpec::Teleport { frame: 5, .. }));
    assert_eq!(s.head_motion().keys.len(), 2);
    assert_eq!(s.effect_kinds(), ["gravity", "wind", "collisions"]);
}

#[test]
fn typo_in_a_key_names_the_key_and_its_line() {
    let text = GOOD.replace("substeps = 4", "substep = 4");
    let e = err(&text);
    let line = text.lines().position(|l| l.starts_with("substep =")).unwrap() + 1;
    assert_eq!(e.line(), line, "{e}");
    assert!(e.to_string().contains("substep"), "{e}");
    assert!(e.to_string().starts_with("bad.toml:"), "{e}");
}

#[test]
fn typo_inside_an_effect_names_the_key_and_its_line() {
    let text = GOOD.replace("friction_static = 0.5", "friction_statc = 0.5");
    let e = err(&text);
    let line = text
        .lines()
        .position(|l| l.starts_with("friction_statc"))
        .unwrap()
        + 1;
    assert!(e.to_string().contains("friction_statc"), "{e}");
    assert_eq!(e.line(), line, "{e}");
}

#[test]
fn unknown_effect_kind_is_refused() {
    let text = GOOD.replace("kind = \"gravity\"", "kind = \"gravitee\"");
    let e = err(&text);
    assert!(e.to_string().contains("gravitee"), "{e}");
    assert!(e.line() > 0, "{e}");
}

#[test]
fn negative_dt_names_solver_dt_s_and_its_line() {
    let text = GOOD.replace("dt_s = 0.04", "dt_s = -0.04");
    let e = err(&text);
    let line = text.lines().position(|l| l.starts_with("dt_s")).unwrap() + 1;
    assert_eq!(e.line(), line, "{e}");
    assert!(e.to_string().contains("solver.dt_s"), "{e}");
    assert!(e.to_string().contains("> 0"), "{e}");
}

#[test]
fn out_of_range_values_in_arrays_name_the_entry() {
    let text = GOOD.replace("radius_m = 0.1", "radius_m = 0.0");
    let e = err(&text);
    assert!(e.to_string().contains("colliders[1].radius_m"), "{e}");
    let line = text.lines().position(|l| l.starts_with("radius_m")).unwrap() + 1;
    assert_eq!(e.line(), line, "{e}");

    let text = GOOD.replace(
        "friction_static = 0.5",
        "friction_static = 0.5\nfriction_kinetic = 0.9",
    );
    let e = err(&text);
    assert!(e.to_string().contains("effects[2].friction_kinetic"), "{e}");

    let text = GOOD.replace("time_s = 1.0", "time_s = 0.0");
    assert!(err(&text).to_string().contains("head.keyframes[1].time_s"));

    let text = GOOD.replace(
        "rotation = [0.0, 0.0, 1.0, 0.0]",
        "rotation = [0.0, 0.0, 0.0, 0.0]",
    );
    assert!(err(&text).to_string().contains("rotation"));
}

#[test]
fn missing_groom_and_conflicting_groom_sources_are_refused() {
    let text = GOOD.replace("[groom]\npath = \"hair.tfx\"", "");
    let e = err(&text);
    assert!(e.to_string().contains("groom"), "{e}");
    let text = GOOD.replace(
        "path = \"hair.tfx\"",
        "path = \"hair.tfx\"\n[groom.generator]\nstrand_count = 3",
    );
    assert!(err(&text).to_string().contains("not both"));
    let text = GOOD.replace(
        "path = \"hair.tfx\"",
        "[groom.generator]\nvertices_per_strand = 1",
    );
    let e = err(&text);
    assert!(
        e.to_string().contains("groom.generator.vertices_per_strand"),
        "{e}"
    );
    assert!(e.line() > 0, "{e}");
    let text = GOOD.replace("path = \"hair.tfx\"", "path = \"\"");
    assert!(err(&text).to_string().contains("groom.path"));
}

#[test]
fn wrong_types_and_syntax_errors_have_lines() {
    let text = GOOD.replace("substeps = 4", "substeps = \"four\"");
    let e = err(&text);
    assert!(e.line() > 0, "{e}");
    let e = err("frames = [1,\n");
    assert!(e.line() >= 1, "{e}");
    let text = GOOD.replace("substeps = 4", "substeps = -4");
    assert!(err(&text).line() > 0);
}

#[test]
fn missing_mesh_for_a_mesh_collider_is_an_error() {
    let s = Scene::from_toml_str(GOOD, "good.toml").unwrap();
    let g = hair_testkit::strands::sintel_like(4, 4);
    let e = hair_sim::Simulation::new(&s, &g, &[]).unwrap_err();
    assert!(
        matches!(e, hair_sim::SimError::MeshCount { expected: 1, got: 0 }),
        "{e}"
    );
}

#[test]
fn minimal_procedural_and_generator_grooms_both_build() {
    let simple = Scene::from_toml_str(
        "[groom.procedural]\nstrands = 12\nvertices = 6\ncenter = [0.0, 1.6, 0.0]\nradius_m = 0.1\n",
        "simple.toml",
    )
    .unwrap();
    let g = simple.generate_groom().unwrap().unwrap();
    assert_eq!((g.strand_count(), g.vertex_count()), (12, 72));
    let generated = Scene::from_toml_str(
        "[groom.generator]\nstrand_count = 9\nvertices_per_strand = 5\n",
        "gen.toml",
    )
    .unwrap();
    let g = generated.generate_groom().unwrap().unwrap();
    assert_eq!((g.strand_count(), g.vertex_count()), (9, 45));
    let e = err("[groom.procedural]\nstrands = 12\nvertices = 1\n");
    assert!(e.to_string().contains("groom.procedural.vertices"), "{e}");
    assert_eq!(e.line(), 3, "{e}");
    let file = Scene::from_toml_str(GOOD, "good.toml").unwrap();
    assert!(file.generate_groom().is_none());
}

/// A build without the `volumetric` feature refuses a volumetric effect by
/// name (and key path) instead of running without it.
#[cfg(not(feature = "volumetric"))]
#[test]
fn a_build_without_the_volumetric_feature_refuses_smoothing_by_name() {
    let text = "[groom.generator]\nstrand_count = 4\n[[effects]]\nkind = \"springs\"\n[[effects]]\nkind = \"smoothing\"\n";
    let err = hair_sim::Scene::from_toml_str(text, "s.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("volumetric") && err.contains("effects"), "{err}");
}
