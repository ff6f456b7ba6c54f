//! Volumetric normals: transported rest normals against normals recomputed
//! from the deformed hair's own shell (issue 7: median within 20 degrees for
//! a moderate deformation). Distributions are printed (`--nocapture`).
//!
//! Two deformations: a rigid turn of head and hair (the recomputed normals
//! then differ from the turned rest normals only by the grid's
//! discretisation noise, the floor any method can reach), and a swing of
//! every strand about its root, growing quadratically to the tip (a shape
//! change of the hair volume). Measured: under a turn the transported
//! normals reach the floor (Sintel, 20 degrees: median 8.8 against 17.6
//! untransported); under a swing they are no closer than the untransported
//! rest normals (Sintel, 10 degrees: median 16.5 against 16.4; 20 degrees:
//! 23.7 against 23.4), because the recomputed shell changes shape in ways the
//! tangent frames do not see.

use hair_core::{Groom, Vec3};
use hair_shade::{ShellParams, TransportedNormals, angles_deg, shell_normals};
use hair_testkit::data;
use hair_testkit::strands::falling_groom;
use nalgebra::{Rotation3, Unit};

/// Each strand swung about `axis` through its root by an angle growing
/// quadratically along it to `max_deg` at the tip; the first segment stays
/// rigid (vertex 1 does not move).
fn swing(g: &Groom, axis: Vec3, max_deg: f32) -> Groom {
    let axis = Unit::new_normalize(axis);
    let mut p = g.positions().to_vec();
    for s in g.strands() {
        let r = g.strand_range(s.index);
        let n = s.len();
        let root = s.positions[0];
        for v in 2..n {
            let f = (v - 1) as f32 / (n - 2) as f32;
            let rot = Rotation3::from_axis_angle(&axis, (max_deg * f * f).to_radians());
            p[r.start + v] = root + rot * (s.positions[v] - root);
        }
    }
    g.with_positions(p).unwrap()
}

/// `(p10, median, p90)` of the angles in degrees.
fn spread(mut a: Vec<f32>) -> (f32, f32, f32) {
    a.sort_by(f32::total_cmp);
    let q = |x: f32| a[((a.len() - 1) as f32 * x).round() as usize];
    (q(0.1), q(0.5), q(0.9))
}

struct Comparison {
    transported: (f32, f32, f32),
    untransported: (f32, f32, f32),
}

fn compare(rest: &Groom, deformed: &Groom, head_turn: &Rotation3<f32>, params: &ShellParams) -> Comparison {
    let at_rest = shell_normals(rest, params).unwrap();
    let transported = TransportedNormals::at_rest(rest, &at_rest.normals)
        .unwrap()
        .pose_with_head_rotation(deformed, head_turn)
        .unwrap();
    let recomputed = shell_normals(deformed, params).unwrap();
    Comparison {
        transported: spread(angles_deg(&transported, &recomputed.normals)),
        untransported: spread(angles_deg(&at_rest.normals, &recomputed.normals)),
    }
}

fn turned(g: &Groom, rot: &Rotation3<f32>) -> Groom {
    let c = g.bounds().center();
    g.with_positions(g.positions().iter().map(|p| c + rot * (p - c)).collect())
        .unwrap()
}

#[test]
fn transported_normals_follow_a_rigid_turn_to_the_discretisation_floor() {
    let rest = falling_groom(Vec3::zeros(), 0.1, 3000, 16, 11).unwrap();
    let params = ShellParams {
        cell_size: Some(0.006),
        ..Default::default()
    };
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vec3::new(1.0, 0.2, 0.3)), 30f32.to_radians());
    let c = compare(&rest, &turned(&rest, &rot), &rot, &params);
    println!(
        "procedural, rigid 30 deg turn: transported {:?}, untransported {:?}",
        c.transported, c.untransported
    );
    assert!(c.transported.1 < 20.0, "median {}", c.transported.1);
    assert!(c.untransported.1 > c.transported.1 + 10.0);
}

#[test]
fn transported_normals_follow_a_moderate_swing_within_20_degrees_median() {
    let rest = falling_groom(Vec3::zeros(), 0.1, 3000, 16, 11).unwrap();
    let params = ShellParams {
        cell_size: Some(0.006),
        ..Default::default()
    };
    let c = compare(
        &rest,
        &swing(&rest, Vec3::z(), 5.0),
        &Rotation3::identity(),
        &params,
    );
    println!(
        "procedural, 5 deg swing: transported {:?}, untransported {:?}",
        c.transported, c.untransported
    );
    assert!(c.transported.1 < 20.0, "median {}", c.transported.1);
}

#[test]
fn sintel_transported_normals_under_turn_and_swing() {
    let Some(rest) = data::groom(data::SINTEL_GROOM) else {
        return;
    };
    let params = ShellParams::default();
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vec3::new(1.0, 0.0, 0.3)), 20f32.to_radians());
    let turn = compare(&rest, &turned(&rest, &rot), &rot, &params);
    println!(
        "sintel, rigid 20 deg turn: transported {:?}, untransported {:?}",
        turn.transported, turn.untransported
    );
    assert!(turn.transported.1 < 20.0);
    assert!(turn.untransported.1 > turn.transported.1 + 5.0);
    for deg in [5.0, 10.0, 20.0] {
        let c = compare(
            &rest,
            &swing(&rest, Vec3::new(1.0, 0.0, 0.3), deg),
            &Rotation3::identity(),
            &params,
        );
        println!(
            "sintel, {deg} deg swing: transported {:?}, untransported {:?}",
            c.transported, c.untransported
        );
        if deg <= 10.0 {
            assert!(
                c.transported.1 < 20.0,
                "{deg} deg swing: median {}",
                c.transported.1
            );
        }
    }
}
