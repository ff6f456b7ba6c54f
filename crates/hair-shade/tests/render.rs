//! End-to-end rendering: determinism across thread counts, visible hair,
//! occlusion by the head, and option validation.

use hair_core::{Groom, TriangleMesh, Vec3};
use hair_shade::{
    InterpolationParams, RenderInput, RenderOptions, ShadeError, ShadingModel, ShadowMode,
    interpolate_render_hairs, render,
};
use hair_testkit::data;
use hair_testkit::strands::falling_groom;
use hair_testkit::threads::with_threads;

fn scene() -> (Groom, hair_core::TriangleMesh, Vec<Vec3>) {
    let head = TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 24, 32);
    let keys = falling_groom(Vec3::zeros(), 0.1, 400, 12, 5).unwrap();
    let normals: Vec<Vec3> = keys.positions().iter().map(|p| p.normalize()).collect();
    let r = interpolate_render_hairs(
        &keys,
        Some(&normals),
        &InterpolationParams {
            per_keyhair: 4,
            ..Default::default()
        },
    )
    .unwrap();
    (r.groom, head, r.normals.unwrap())
}

#[test]
fn same_image_twice_and_on_one_and_two_threads() {
    let (hair, head, normals) = scene();
    let input = RenderInput {
        normals: Some(&normals),
        head: Some(&head),
        ..RenderInput::hair(&hair)
    };
    for (shadows, shading) in [
        (ShadowMode::Deep, ShadingModel::Blend(0.5)),
        (ShadowMode::Grid, ShadingModel::KajiyaKay),
    ] {
        let options = RenderOptions {
            width: 160,
            height: 120,
            shadows,
            shading,
            deep_shadows: hair_shade::DeepShadowParams {
                resolution: 256,
                ..Default::default()
            },
            ..Default::default()
        };
        let one = with_threads(1, || render(&input, &options).unwrap().image);
        let two = with_threads(2, || render(&input, &options).unwrap().image);
        let again = with_threads(2, || render(&input, &options).unwrap().image);
        assert!(one.pixels == two.pixels, "{shadows:?}: 1 and 2 threads differ");
        assert!(two.pixels == again.pixels, "{shadows:?}: two runs differ");
    }
}

#[test]
fn hair_shows_where_strands_project_and_nowhere_else() {
    let (hair, _, _) = scene();
    let options = RenderOptions {
        width: 200,
        height: 150,
        shadows: ShadowMode::None,
        ..Default::default()
    };
    let r = render(&RenderInput::hair(&hair), &options).unwrap();
    let bg: [f32; 3] = options.background.into();
    let img = &r.image;
    // Mid-strand vertices land on hair pixels.
    let mut hit = 0;
    let mut tried = 0;
    for s in hair.strands().step_by(37) {
        let p = s.positions[s.len() / 2];
        let [x, y, _] = r.camera.project(p, img.width, img.height).unwrap();
        let (x, y) = (x as u32, y as u32);
        tried += 1;
        if img.pixel(x, y) != bg {
            hit += 1;
        }
    }
    assert!(
        hit as f32 >= 0.95 * tried as f32,
        "{hit} of {tried} strand points are hair pixels"
    );
    // Corners are far from any strand.
    for (x, y) in [(0, 0), (199, 0), (0, 149), (199, 149)] {
        assert_eq!(img.pixel(x, y), bg);
    }
    let covered = img.pixels.iter().filter(|p| **p != bg).count();
    assert!(covered > img.pixels.len() / 20, "only {covered} hair pixels");
    assert!(r.stats.fragments > 0 && r.stats.samples > hair.vertex_count());
}

#[test]
fn hair_hidden_behind_the_head_changes_nothing() {
    let head = TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 32, 48);
    // One strand right behind the sphere as seen from +z.
    let hidden = Groom::from_strands([vec![
        Vec3::new(-0.03, 0.0, -0.12),
        Vec3::new(0.0, -0.01, -0.12),
        Vec3::new(0.03, 0.0, -0.12),
    ]])
    .unwrap();
    let empty_hair = Groom::from_strands(Vec::<Vec<Vec3>>::new()).unwrap();
    let camera = hair_shade::Camera::look_at(Vec3::new(0.0, 0.0, 0.6), Vec3::zeros(), Vec3::y(), 40.0);
    let options = RenderOptions {
        width: 120,
        height: 90,
        camera: Some(camera),
        shadows: ShadowMode::None,
        hair_width: Some(0.004),
        ..Default::default()
    };
    let with = render(
        &RenderInput {
            head: Some(&head),
            ..RenderInput::hair(&hidden)
        },
        &options,
    )
    .unwrap();
    let without = render(
        &RenderInput {
            head: Some(&head),
            ..RenderInput::hair(&empty_hair)
        },
        &options,
    )
    .unwrap();
    assert!(with.image.pixels == without.image.pixels);
    assert_eq!(with.stats.fragments, 0);
    // The same strand in front of the head does show.
    let front = hidden
        .with_positions(
            hidden
                .positions()
                .iter()
                .map(|p| Vec3::new(p.x, p.y, 0.12))
                .collect(),
        )
        .unwrap();
    let shown = render(
        &RenderInput {
            head: Some(&head),
            ..RenderInput::hair(&front)
        },
        &options,
    )
    .unwrap();
    assert!(shown.stats.fragments > 0);
    assert!(shown.image.pixels != without.image.pixels);
}

#[test]
fn bad_inputs_are_rejected_with_reasons() {
    let (hair, _, _) = scene();
    let short = [Vec3::x()];
    let e = render(
        &RenderInput {
            normals: Some(&short),
            ..RenderInput::hair(&hair)
        },
        &RenderOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, ShadeError::LengthMismatch { array: "normals", .. }),
        "{e}"
    );
    let e = render(
        &RenderInput::hair(&hair),
        &RenderOptions {
            width: 0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("size"), "{e}");
    let mut nan = hair.clone();
    let third_strand_vertex_2 = hair.strand_range(3).start + 2;
    nan.positions_mut()[third_strand_vertex_2].x = f32::NAN;
    let e = render(&RenderInput::hair(&nan), &RenderOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            ShadeError::NonFinite {
                strand: 3,
                vertex: 2,
                ..
            }
        ),
        "{e}"
    );
    let mut head = TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 8, 8);
    head.triangles[5][1] = 10_000;
    let e = render(
        &RenderInput {
            head: Some(&head),
            ..RenderInput::hair(&hair)
        },
        &RenderOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ShadeError::BadMesh { triangle: 5, .. }), "{e}");
}

#[test]
fn shading_models_give_different_images() {
    let (hair, head, normals) = scene();
    let input = RenderInput {
        normals: Some(&normals),
        head: Some(&head),
        ..RenderInput::hair(&hair)
    };
    let img = |shading| {
        render(
            &input,
            &RenderOptions {
                width: 120,
                height: 90,
                shading,
                shadows: ShadowMode::None,
                ..Default::default()
            },
        )
        .unwrap()
        .image
    };
    let kk = img(ShadingModel::KajiyaKay);
    let vol = img(ShadingModel::Volumetric);
    assert!(kk.pixels != vol.pixels);
    assert!(
        kk.pixels
            .iter()
            .chain(&vol.pixels)
            .all(|p| p.iter().all(|c| c.is_finite()))
    );
}

#[test]
fn a_second_light_adds_light_everywhere_it_reaches() {
    let (hair, head, _) = scene();
    let input = RenderInput {
        head: Some(&head),
        ..RenderInput::hair(&hair)
    };
    let one = RenderOptions {
        width: 120,
        height: 90,
        shadows: ShadowMode::Deep,
        ..Default::default()
    };
    let mut two = one.clone();
    two.lights.push(hair_shade::DirectionalLight::new(
        Vec3::new(-0.7, 0.2, 0.5),
        Vec3::new(0.4, 0.45, 0.6),
    ));
    let a = render(&input, &one).unwrap().image;
    let b = render(&input, &two).unwrap().image;
    let mut brighter = 0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        assert!(
            q.iter().zip(p).all(|(y, x)| *y >= *x - 1e-6),
            "a light removed light: {p:?} -> {q:?}"
        );
        if q.iter().sum::<f32>() > p.iter().sum::<f32>() + 1e-3 {
            brighter += 1;
        }
    }
    assert!(brighter > a.pixels.len() / 10, "{brighter} pixels got brighter");
}

#[test]
fn shell_rendering_is_deterministic_and_covers_the_hair() {
    let (hair, head, _) = scene();
    let shell = hair_shade::shell_normals(&hair, &hair_shade::ShellParams::default()).unwrap();
    let input = RenderInput {
        head: Some(&head),
        ..RenderInput::hair(&hair)
    };
    let options = RenderOptions {
        width: 120,
        height: 90,
        ..Default::default()
    };
    let one = with_threads(1, || {
        hair_shade::render_shell(&shell.sdf, &input, &options).unwrap()
    });
    let two = with_threads(2, || {
        hair_shade::render_shell(&shell.sdf, &input, &options).unwrap()
    });
    assert!(one.image.pixels == two.image.pixels);
    let head_only = render(
        &RenderInput {
            head: Some(&head),
            ..RenderInput::hair(&Groom::from_strands(Vec::<Vec<Vec3>>::new()).unwrap())
        },
        &RenderOptions {
            camera: Some(one.camera),
            shadows: ShadowMode::None,
            ..options.clone()
        },
    )
    .unwrap();
    let changed = one
        .image
        .pixels
        .iter()
        .zip(&head_only.image.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > one.image.pixels.len() / 10,
        "the shell covers only {changed} pixels"
    );
}

#[test]
fn sintel_hair_shows_where_its_strands_project() {
    let Some((groom, bust)) = data::sintel() else {
        return;
    };
    let options = RenderOptions {
        width: 320,
        height: 180,
        shadows: ShadowMode::None,
        ..Default::default()
    };
    let input = RenderInput {
        head: Some(&bust),
        ..RenderInput::hair(&groom)
    };
    let r = render(&input, &options).unwrap();
    let bust_only = render(
        &RenderInput {
            head: Some(&bust),
            ..RenderInput::hair(&Groom::from_strands(Vec::<Vec<Vec3>>::new()).unwrap())
        },
        &RenderOptions {
            camera: Some(r.camera),
            ..options.clone()
        },
    )
    .unwrap();
    // Tips of strands in front of the bust (nearer than it, or over the background)
    // change their pixel; count over every 10th strand.
    let (mut changed, mut total) = (0, 0);
    for s in groom.strands().step_by(10) {
        let tip = s.positions[s.len() - 2];
        let Some([x, y, _]) = r.camera.project(tip, 320, 180) else {
            continue;
        };
        if !(0.0..320.0).contains(&x) || !(0.0..180.0).contains(&y) {
            continue;
        }
        total += 1;
        if r.image.pixel(x as u32, y as u32) != bust_only.image.pixel(x as u32, y as u32) {
            changed += 1;
        }
    }
    println!("{changed} of {total} sampled strand tips change their pixel");
    // Strands hidden behind the bust or head (the back of the hair) do not.
    assert!(changed as f32 > 0.4 * total as f32, "{changed} of {total}");
    assert!(r.stats.fragments > 100_000);
}
