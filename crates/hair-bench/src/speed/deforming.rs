//! The cost of a deforming character: Sintel's hair on her collider mesh
//! skinned by [`hair_testkit::skinning::skinned_bust`] (the neck bends, the
//! head turns 40°, the shoulders rise; the mesh queried exactly, its
//! bounding volumes refitted every step, the roots bound to it) next to the
//! same groom on the same mesh as a rigid head (the baked distance field)
//! turning 15°, both from rest, on 2 threads, in one run.

use anyhow::Result;
use hair_sim::scene::{ColliderSpec, KeyframeSpec, MeshAnimationSpec, Scene};
use hair_sim::{SolverKind, StageTimes};
use hair_testkit::skinning::{BustRig, skinned_bust};

use super::Subject;
use crate::Effort;
use crate::report::Table;
use crate::step::benchmark_scene;
use crate::with_threads;

/// Frames of the skinned sequence (2 s at 24 per second, and the last pose).
const SEQUENCE_FRAMES: usize = 49;

/// The "Deforming character" section: vertex-steps per second of both.
pub fn deforming_cost(subjects: &[Subject], effort: Effort) -> Result<String> {
    let mut md = String::from("## Deforming character\n\n");
    let Some(s) = subjects.iter().find(|s| s.name == "Sintel") else {
        return Ok(md);
    };
    let Some(mesh) = s.mesh.as_ref() else {
        md += "skipped: no real data (the Sintel collider mesh is needed).\n\n";
        return Ok(md);
    };
    let frames = effort.pick(24, 6, 2);
    let rigid_collider = ColliderSpec::Mesh {
        path: "sintel-collider.obj".into(),
        sdf_resolution: 64,
        exact: false,
        animation: None,
    };
    let mut rigid = benchmark_scene(SolverKind::Banded, s.substeps, vec![rigid_collider]);
    rigid.head.pivot = [0.0, 1.45, 0.0];
    let quarter = 7.5f64.to_radians().sin_cos();
    rigid.head.keyframes = vec![
        KeyframeSpec {
            time_s: 0.0,
            translation: [0.0; 3],
            rotation: [1.0, 0.0, 0.0, 0.0],
        },
        KeyframeSpec {
            time_s: 1.0,
            translation: [0.0; 3],
            rotation: [quarter.1, 0.0, quarter.0, 0.0],
        },
    ];
    let mut deforming: Scene = rigid.clone();
    deforming.head.keyframes.clear();
    deforming.colliders = vec![ColliderSpec::Mesh {
        path: "bust.%04d.obj".into(),
        sdf_resolution: 64,
        exact: true,
        animation: Some(MeshAnimationSpec::ObjSequence {
            first_frame: 1,
            last_frame: SEQUENCE_FRAMES as u64,
            frame_rate: 24.0,
            start_time_s: 0.0,
        }),
    }];
    deforming.scalp = Some(hair_sim::scene::ScalpSpec {
        collider: Some(0),
        path: None,
        animation: None,
        tolerance_m: 0.01,
    });
    let anim = skinned_bust(mesh, &BustRig::SINTEL, SEQUENCE_FRAMES, 24.0);
    let run = |scene: &Scene, animated: bool| -> Result<(f64, StageTimes)> {
        with_threads(2, || -> Result<_> {
            let mut sim = if animated {
                hair_sim::Simulation::with_animated(scene, &s.groom, &[], std::slice::from_ref(&anim))?
            } else {
                hair_sim::Simulation::new(scene, &s.groom, std::slice::from_ref(mesh))?
            };
            let mut times = StageTimes::default();
            let mut steps = 0u64;
            for _ in 0..frames {
                let f = sim.step_frame()?;
                steps += u64::from(f.steps);
                times += &f.times;
            }
            Ok((
                steps as f64 * s.groom.vertex_count() as f64 / times.wall_s.max(1e-12),
                times,
            ))
        })?
    };
    let (rigid_rate, rigid_times) = run(&rigid, false)?;
    let (deform_rate, deform_times) = run(&deforming, true)?;
    md += &format!(
        "{} ({} vertices), the first {frames} frames from rest, {} steps per frame, 2 threads.\n\n",
        s.source,
        s.groom.vertex_count(),
        s.substeps
    );
    let mut t = Table::new(&[
        "head",
        "vertex-steps/s",
        "projection s",
        "wall s",
        "cost vs rigid",
    ]);
    for (name, rate, times) in [
        ("rigid (baked SDF, keyframes)", rigid_rate, &rigid_times),
        ("skinned (exact, BVH refit)", deform_rate, &deform_times),
    ] {
        t.row(vec![
            name.into(),
            format!("{rate:.3e}"),
            format!("{:.2}", times.projection_s),
            format!("{:.2}", times.wall_s),
            format!("{:.2}x", rigid_rate / rate),
        ]);
    }
    md += &t.to_markdown();
    md += "\n";
    Ok(md)
}
