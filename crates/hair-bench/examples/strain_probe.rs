//! Where the largest edge strain of a real-groom run is: per frame, the
//! worst edge (strand, vertex, rest length, length, pinned flags, collider
//! distance of both ends). Ratboy when ../shared/data is present.
//!
//! `cargo run -p hair-bench --release --example strain_probe [frames]`

use hair_bench::data::{RATBOY_BODY, RATBOY_GROOM, load_groom, load_mesh, workspace_dir};
use hair_sim::collider::ColliderShape;
use hair_sim::{Scene, Simulation};

fn main() {
    let frames: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(12);
    let scene_path = workspace_dir().join("scenes/ratboy.toml");
    let Ok(text) = std::fs::read_to_string(&scene_path) else {
        println!("skipped: no scene");
        return;
    };
    let scene = match Scene::from_toml_str(&text, "ratboy.toml") {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    };
    let (Some(groom), Some(mesh)) = (load_groom(RATBOY_GROOM), load_mesh(RATBOY_BODY)) else {
        println!("skipped: no real data");
        return;
    };
    let exact = ColliderShape::mesh(&mesh, 8, true).expect("mesh");
    let mut sim = Simulation::new(&scene, &groom, std::slice::from_ref(&mesh)).expect("sim");
    let m = sim.model().clone();
    let rest_inside = m
        .rest
        .iter()
        .filter(|p| exact.query(p, 1.0).is_some_and(|(d, _)| d < 0.0))
        .count();
    println!("rest vertices inside the body: {rest_inside} of {}", m.rest.len());
    for _ in 0..frames {
        let st = match sim.step_frame() {
            Ok(s) => s,
            Err(e) => {
                println!("{e}");
                break;
            }
        };
        let x = sim.positions_f64();
        let mut worst = (0.0, 0usize, 0usize);
        let mut over = 0;
        for s in 0..m.strand_count() {
            let r = m.range(s);
            for i in r.start..r.end - 1 {
                let l = (x[i + 1] - x[i]).norm();
                let rest = m.rest_length[i][0];
                let e = (l - rest).abs() / rest;
                if e > 0.5 {
                    over += 1;
                }
                if e > worst.0 {
                    worst = (e, s, i);
                }
            }
        }
        let (e, s, i) = worst;
        let r = m.range(s);
        let dist = |p| exact.query(p, 1.0).map_or(f64::NAN, |(d, _)| d);
        println!(
            "frame {} strain {:.3} (stats {:.3}) edges>0.5: {over}; strand {s} ({} verts, len {:.4} m) vertex {} rest {:.2e} len {:.2e} pinned {}/{} dist {:.2e}/{:.2e} rest dist {:.2e}/{:.2e}",
            st.frame,
            e,
            st.max_strain,
            r.len(),
            m.strand_length[s],
            i - r.start,
            m.rest_length[i][0],
            (x[i + 1] - x[i]).norm(),
            m.pinned[i],
            m.pinned[i + 1],
            dist(&x[i]),
            dist(&x[i + 1]),
            dist(&m.rest[i]),
            dist(&m.rest[i + 1]),
        );
    }
}
