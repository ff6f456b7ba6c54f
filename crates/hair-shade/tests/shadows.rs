//! Deep shadow maps and grid transmittance against Beer-Lambert on a slab of
//! hair of known density.

use hair_core::{Aabb, Groom, Vec3};
use hair_shade::{DeepShadowMap, DeepShadowParams, GridShadow, ShadowCaster};

/// Deterministic uniform numbers in [0, 1).
fn uniform(seed: u64, i: u64) -> f32 {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03);
    x ^= x >> 33;
    x = x.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    x ^= x >> 33;
    (x >> 40) as f32 / (1u64 << 24) as f32
}

const THICKNESS: f32 = 0.2;
const WIDTH: f32 = 0.001;
const OPACITY: f32 = 0.5;
const STRANDS: usize = 4000;

/// A slab `[-0.5, 0.5] x [0, THICKNESS] x [-0.5, 0.5]` of straight strands
/// crossing it along x or z (alternately), at uniform random heights and
/// offsets. Light from +y sees an optical depth per unit depth of
/// `sigma = STRANDS * WIDTH * OPACITY / (1 * THICKNESS)`.
fn slab() -> Groom {
    Groom::from_strands((0..STRANDS).map(|i| {
        let y = THICKNESS * uniform(1, i as u64);
        let c = uniform(2, i as u64) - 0.5;
        (0..21)
            .map(|v| {
                let s = v as f32 / 20.0 - 0.5;
                if i % 2 == 0 {
                    Vec3::new(s, y, c)
                } else {
                    Vec3::new(c, y, s)
                }
            })
            .collect::<Vec<_>>()
    }))
    .unwrap()
}

fn sigma() -> f32 {
    STRANDS as f32 * WIDTH * OPACITY / THICKNESS
}

fn caster(g: &Groom) -> ShadowCaster<'_> {
    ShadowCaster {
        groom: g,
        root_width: WIDTH,
        tip_ratio: 1.0,
        opacity: OPACITY,
    }
}

/// Mean transmittance over a grid of points at height `y` in the slab's middle.
fn mean_over_plane(y: f32, t: impl Fn(Vec3) -> f32) -> f32 {
    let n = 60;
    let mut sum = 0.0;
    for i in 0..n {
        for k in 0..n {
            let x = -0.35 + 0.7 * (i as f32 + 0.5) / n as f32;
            let z = -0.35 + 0.7 * (k as f32 + 0.5) / n as f32;
            sum += t(Vec3::new(x, y, z));
        }
    }
    sum / (n * n) as f32
}

#[test]
fn deep_shadow_of_a_hair_slab_follows_beer_lambert_within_5_percent() {
    let g = slab();
    let bounds = Aabb::from_points(&[Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, THICKNESS, 0.5)]);
    let params = DeepShadowParams {
        resolution: 512,
        error_tolerance: 0.005,
        bias: Some(0.0),
    };
    let map = DeepShadowMap::build(Vec3::y(), &bounds, &caster(&g), None, &params);
    assert!(map.node_count() > 0);
    let mut report = Vec::new();
    for depth in [0.05, 0.1, 0.15, 0.2, 0.25] {
        let y = THICKNESS - depth;
        let measured = mean_over_plane(y, |p| map.transmittance(p));
        let expected = (-sigma() * depth.min(THICKNESS)).exp();
        report.push((depth, measured, expected));
        println!("depth {depth}: deep shadow {measured:.4}, Beer-Lambert {expected:.4}");
        assert!(
            (measured / expected - 1.0).abs() < 0.05,
            "depth {depth}: deep shadow {measured}, Beer-Lambert {expected}; all {report:?}"
        );
    }
    // Above the slab, fully lit.
    assert!(mean_over_plane(THICKNESS + 0.05, |p| map.transmittance(p)) > 0.999);
}

#[test]
fn compression_shrinks_a_groom_map_and_stays_within_its_tolerance() {
    let head = hair_core::TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 24, 32);
    let g = hair_testkit::strands::falling_groom(Vec3::zeros(), 0.1, 6000, 16, 2).unwrap();
    let hair = ShadowCaster {
        groom: &g,
        root_width: 0.0004,
        tip_ratio: 0.25,
        opacity: 0.5,
    };
    let bounds = head.bounds().union(&g.bounds());
    let light = Vec3::new(0.3, 1.0, 0.4);
    let build = |eps| {
        let p = DeepShadowParams {
            resolution: 256,
            error_tolerance: eps,
            bias: Some(0.0),
        };
        DeepShadowMap::build(light, &bounds, &hair, Some(&head), &p)
    };
    let exact = build(0.0);
    let compressed = build(0.02);
    assert_eq!(exact.fragment_count(), compressed.fragment_count());
    assert!(
        2 * compressed.node_count() < exact.node_count(),
        "{} compressed nodes vs {} exact",
        compressed.node_count(),
        exact.node_count()
    );
    // Per map pixel, the compressed function is within the tolerance of the exact one
    // at every depth (checked on a depth ladder through the groom).
    let mut worst = 0.0f32;
    for (i, p) in g.positions().iter().enumerate().step_by(7) {
        let [x, y, z] = exact.light_space(*p);
        let (x, y) = (x as u32, y as u32);
        for dz in [-0.02, -0.005, 0.0, 0.003, 0.01, 0.03] {
            let a = exact.pixel_transmittance(x, y, z + dz);
            let b = compressed.pixel_transmittance(x, y, z + dz);
            worst = worst.max((a - b).abs());
            assert!(
                (a - b).abs() <= 0.02 + 1e-4,
                "vertex {i}, dz {dz}: exact {a}, compressed {b}"
            );
        }
    }
    assert!(
        worst > 0.0,
        "the compressed map should differ from the exact one somewhere"
    );
}

#[test]
fn grid_transmittance_through_the_slab_follows_beer_lambert_within_5_percent() {
    let g = slab();
    let grid = GridShadow::from_hair(&caster(&g), 0.05).unwrap();
    let below = mean_over_plane(-0.1, |p| grid.transmittance(p, Vec3::y()));
    let expected = (-sigma() * THICKNESS).exp();
    println!("below the slab: grid {below:.4}, Beer-Lambert {expected:.4}");
    assert!(
        (below / expected - 1.0).abs() < 0.05,
        "grid {below}, Beer-Lambert {expected}"
    );
    let above = mean_over_plane(THICKNESS + 0.15, |p| grid.transmittance(p, Vec3::y()));
    assert!(above > 0.99, "{above}");
    // The baked lookup agrees with the exact march inside the slab, up to the
    // trilinear interpolation of T between vertices a quarter of the slab apart.
    let baked = grid.bake(Vec3::y()).unwrap();
    for y in [0.03, 0.1, 0.17] {
        let exact = mean_over_plane(y, |p| grid.transmittance(p, Vec3::y()));
        let fast = mean_over_plane(y, |p| baked.transmittance(p));
        assert!((exact - fast).abs() < 0.03, "y {y}: exact {exact}, baked {fast}");
    }
}

#[test]
fn the_head_shadows_everything_behind_it() {
    let head = hair_core::TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 24, 32);
    let g = Groom::from_strands([vec![Vec3::new(0.0, 0.3, 0.0), Vec3::new(0.01, 0.3, 0.0)]]).unwrap();
    let bounds = head.bounds().union(&g.bounds());
    let map = DeepShadowMap::build(
        Vec3::y(),
        &bounds,
        &caster(&g),
        Some(&head),
        &DeepShadowParams::default(),
    );
    assert_eq!(map.transmittance(Vec3::new(0.0, -0.15, 0.0)), 0.0);
    assert_eq!(map.transmittance(Vec3::new(0.0, 0.15, 0.03)), 1.0);
    assert_eq!(map.transmittance(Vec3::new(0.2, -0.15, 0.0)), 1.0);
}
