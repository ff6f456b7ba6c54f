//! Transported normals on a *simulated* frame (issue 7, must hold): rest
//! normals carried by the parallel-transport frames to a frame of a hair-sim
//! run, against the normals recomputed from that frame's own density SDF.
//! The distributions are printed (`--nocapture`).
//!
//! The motion: the groom first settles under gravity for 1 s with the head
//! still (the generated and the TressFX grooms are not at equilibrium: from
//! the raw generator pose the hair sags by up to 0.86 of its length in the
//! first second, which is not a moderate deformation), the settled frame is
//! the rest pose of the normals, then the head turns 30 degrees about the
//! vertical through the neck in 0.5 s (12 frames at 1/24 s), and frame 36,
//! the end of the turn, is compared. Besides the untransported rest normals
//! the test prints a second baseline, the rest normals turned rigidly with the
//! head: parallel transport has to beat the first (it follows the head's
//! turn), and is measured against the second (what the strands' own
//! deformation adds or costs).
//!
//! Measured (load 13 on 2 cores does not change the numbers), median / 75th
//! / 90th percentile of the angle to the recomputed normals, in degrees:
//! - procedural groom, 3,000 x 16, cell 6.7 mm; head-frame vertex
//!   displacement median 1.8%, 90th percentile 7.1%, max 54% of the strand
//!   length: transported 9.2 / 16.2 / 28.9, untransported 25.4 / 30.8 / 40.8,
//!   head-rigid 6.3 / 13.3 / 26.2;
//! - Sintel, every other keyhair (5,700 x 16) on its collider mesh, cell
//!   5.8 mm; displacement median 0.7%, p90 4.7%, max 47%: transported 5.4 /
//!   12.1 / 24.8, untransported 27.9 / 32.0 / 41.0, head-rigid 4.6 / 11.3 /
//!   24.5.
//!
//! Transport follows the head (a third of the untransported error) but the
//! strands' own deformation costs it 1-3 degrees of median against the rigid
//! baseline: the recomputed shell hardly changes its normals where single
//! strands bend, while parallel transport turns each normal with its strand's
//! tangent and accumulates the twist (holonomy) of the frames from the root.

use hair_core::{Groom, TriangleMesh, Vec3};
use hair_shade::{ShellParams, TransportedNormals, angles_deg, shell_normals};
use hair_sim::{Scene, Simulation};
use hair_testkit::data;
use nalgebra::Rotation3;

/// Frames of settling (the head still), then of the turn.
const SETTLE_FRAMES: u64 = 24;
const TURN_FRAMES: u64 = 12;

/// Effects, solver and head motion shared by both scenes: hold for 1 s, then
/// turn 30 degrees about +y (w, x, y, z = cos 15, 0, sin 15, 0) by 1.5 s.
const MOTION: &str = r#"
[solver]
dt_s = 0.041666666666666664
substeps = 6

[[effects]]
kind = "gravity"
[[effects]]
kind = "springs"
[[effects]]
kind = "drag"
[[effects]]
kind = "strain_limit"
[[effects]]
kind = "collisions"

[[head.keyframes]]
time_s = 0.0
[[head.keyframes]]
time_s = 1.0
[[head.keyframes]]
time_s = 1.5
rotation = [0.9659258, 0.0, 0.258819, 0.0]
"#;

const PROCEDURAL: &str = r#"
frames = 36
[groom.generator]
seed = 7
strand_count = 3000
vertices_per_strand = 16
length_m = 0.2
style = "straight"
[groom.generator.scalp]
center_m = [0.0, 1.6, 0.0]
radii_m = [0.095, 0.095, 0.095]

[[colliders]]
kind = "sphere"
center = [0.0, 1.6, 0.0]
radius_m = 0.095

[head]
pivot = [0.0, 1.5, 0.0]
"#;

/// `[median, 75th, 90th]` percentiles.
fn percentiles(mut a: Vec<f32>) -> [f32; 3] {
    a.sort_by(f32::total_cmp);
    let q = |x: f32| a[((a.len() - 1) as f32 * x).round() as usize];
    [q(0.5), q(0.75), q(0.9)]
}

struct Measured {
    transported: [f32; 3],
    untransported: [f32; 3],
    head_rigid: [f32; 3],
}

/// Simulates `scene` on `groom`, takes the settled frame as the rest pose
/// and the end of the turn as the deformed frame, and compares the normals.
fn measure(label: &str, scene: &Scene, groom: &Groom, meshes: &[TriangleMesh]) -> Measured {
    let params = ShellParams::default();
    let mut sim = Simulation::new(scene, groom, meshes).unwrap();
    for _ in 0..SETTLE_FRAMES {
        sim.step_frame().unwrap();
    }
    let head_rest = sim.head_at(sim.time_s());
    let rest = groom.with_positions(sim.positions().to_vec()).unwrap();
    let rest_x = sim.positions_f64().to_vec();
    let at_rest = shell_normals(&rest, &params).unwrap();
    let transport = TransportedNormals::at_rest(&rest, &at_rest.normals).unwrap();
    for _ in 0..TURN_FRAMES {
        sim.step_frame().unwrap();
    }
    // The head's motion since the rest frame.
    let head = sim.head_at(sim.time_s()).compose(&head_rest.inverse());
    let rot: Rotation3<f32> = head.rotation.to_rotation_matrix().cast::<f32>();
    let frame = rest.with_positions(sim.positions().to_vec()).unwrap();

    // Deformation of the hair itself: displacement in the head's frame over strand length.
    let to_head = head.inverse();
    let mut disp = Vec::with_capacity(rest.vertex_count());
    for s in rest.strands() {
        let length: f32 = s.segment_lengths().sum::<f32>().max(f32::MIN_POSITIVE);
        for v in rest.strand_range(s.index) {
            disp.push((to_head.apply(&sim.positions_f64()[v]) - rest_x[v]).norm() as f32 / length);
        }
    }
    let max_disp = disp.iter().copied().fold(0.0, f32::max);

    let recomputed = shell_normals(&frame, &params).unwrap();
    let transported = transport.pose_with_head_rotation(&frame, &rot).unwrap();
    let head_rigid: Vec<Vec3> = at_rest.normals.iter().map(|n| rot * n).collect();
    let m = Measured {
        transported: percentiles(angles_deg(&transported, &recomputed.normals)),
        untransported: percentiles(angles_deg(&at_rest.normals, &recomputed.normals)),
        head_rigid: percentiles(angles_deg(&head_rigid, &recomputed.normals)),
    };
    let d = percentiles(disp);
    println!(
        "{label}: {} strands x {} vertices, cell {:.4} m; head turn {:.1} deg in {TURN_FRAMES} frames after \
         {SETTLE_FRAMES} of settling; displacement / strand length in the head frame: median {:.3}, \
         p90 {:.3}, max {:.3}; fallbacks rest {} frame {}",
        rest.strand_count(),
        rest.vertex_count() / rest.strand_count().max(1),
        at_rest.sdf.cell_size(),
        head.rotation.angle().to_degrees(),
        d[0],
        d[2],
        max_disp,
        at_rest.fallbacks,
        recomputed.fallbacks,
    );
    println!(
        "{label}: angle to the recomputed normals (median, p75, p90 deg): transported {:?}, \
         untransported {:?}, head-rigid {:?}",
        m.transported, m.untransported, m.head_rigid
    );
    m
}

#[test]
fn transported_normals_stay_within_20_degrees_median_on_a_simulated_head_turn() {
    let scene = Scene::from_toml_str(&format!("{PROCEDURAL}{MOTION}"), "simulated_normals.toml").unwrap();
    let groom = scene.generate_groom().unwrap().unwrap();
    let m = measure("procedural", &scene, &groom, &[]);
    assert!(m.transported[0] < 20.0, "median {}", m.transported[0]);
    // The head turned by 30 degrees: carried normals follow it, rest ones do not.
    assert!(
        m.transported[0] + 5.0 < m.untransported[0],
        "transported {:?} vs untransported {:?}",
        m.transported,
        m.untransported
    );
}

#[test]
fn sintel_transported_normals_on_a_simulated_head_turn() {
    let (Some(full), Some(collider)) = (data::groom(data::SINTEL_GROOM), data::mesh(data::SINTEL_COLLIDER))
    else {
        return;
    };
    // Every other keyhair (5,700 x 16) keeps the test to seconds.
    let groom = full.select_strands((0..full.strand_count()).step_by(2));
    let text = format!(
        "frames = 36\n[groom]\npath = \"unused.tfx\"\n[[colliders]]\nkind = \"mesh\"\npath = \"collider.obj\"\n\
         [head]\npivot = [0.0, 1.45, 0.0]\n{MOTION}"
    );
    let scene = Scene::from_toml_str(&text, "simulated_normals_sintel.toml").unwrap();
    let m = measure("sintel (every other keyhair)", &scene, &groom, &[collider]);
    assert!(m.transported[0] < 20.0, "median {}", m.transported[0]);
    assert!(m.transported[0] < m.untransported[0]);
}
