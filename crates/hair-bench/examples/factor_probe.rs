//! Min-of-batches timing of one 16-vertex strand's factorisation and solve,
//! block banded (the default solver) vs scalar banded, robust to a loaded
//! machine: `cargo run --release -p hair-bench --example factor_probe`.
use hair_sim::V3;
use hair_sim::packed::PackedBand;
use hair_sim::system::{Band, BlockBand, StrandSystem, assemble_blocks, assemble_rhs};
use nalgebra::Matrix3;
use std::time::Instant;

fn min_time(mut f: impl FnMut()) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..300 {
        let t = Instant::now();
        for _ in 0..100 {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / 100.0);
    }
    best
}

fn main() {
    let n = 16;
    let mut sys = StrandSystem::with_capacity(n);
    sys.reset(n, 1e-2, true);
    for i in 0..n {
        sys.force[i] = V3::new(0.1, -1.0, 0.2);
        for j in i + 1..(i + 4).min(n) {
            let u = V3::new(1.0, 0.1 * j as f64, 0.3).normalize();
            let k = u * u.transpose() * 50.0 + Matrix3::identity() * 0.5;
            sys.add_pair(i, j, &k, &(k * 0.01), &V3::zeros());
        }
    }
    let pinned: Vec<bool> = (0..n).map(|i| i < 2).collect();
    let v = vec![V3::new(0.0, 0.1, 0.0); n];
    let dvk = vec![V3::zeros(); n];
    let mass = vec![1e-6; n];
    let mut blocks = BlockBand::default();
    let mut rhs = vec![V3::zeros(); n];
    let t_assemble =
        min_time(|| assemble_blocks(&sys, &mass, &pinned, &v, &dvk, 1e-2, &mut blocks, &mut rhs));
    let mut band = Band::default();
    blocks.to_band(&mut band);
    let scalar = band.clone();
    let unfactored = blocks.clone();
    let t_block = min_time(|| {
        blocks = unfactored.clone();
        assert!(blocks.factorize());
    });
    let t_scalar = min_time(|| {
        band = scalar.clone();
        assert!(band.factorize());
    });
    let t_block_solve = min_time(|| blocks.solve_in_place(&mut rhs));
    let mut flat = vec![1.0; 3 * n];
    let t_scalar_solve = min_time(|| band.solve_in_place(&mut flat));
    let us = |t: f64| t * 1e6;
    // Lane-packed: N copies of the strand per PackedBand, time per strand.
    fn packed<const N: usize>(sys: &StrandSystem, mass: &[f64], pinned: &[bool], rhs: &[V3]) -> [f64; 3] {
        let mut p = PackedBand::<N>::default();
        let t_assemble = min_time(|| p.assemble(std::array::from_fn(|_| (sys, mass, pinned))));
        let unfactored = p.clone();
        let t_factor = min_time(|| {
            p = unfactored.clone();
            assert!(p.factorize().iter().all(|&ok| ok));
        });
        for l in 0..N {
            p.set_rhs(l, rhs);
        }
        let t_solve = min_time(|| p.solve_in_place());
        [t_assemble, t_factor, t_solve].map(|t| t / N as f64)
    }
    let mut b = vec![V3::zeros(); n];
    assemble_rhs(&sys, &pinned, &dvk, 1e-2, &mut b);
    for (lanes, t) in [
        (1, packed::<1>(&sys, &mass, &pinned, &b)),
        (2, packed::<2>(&sys, &mass, &pinned, &b)),
        (4, packed::<4>(&sys, &mass, &pinned, &b)),
    ] {
        println!(
            "  packed x{lanes}: assemble {:.2}, factor {:.2}, solve {:.2} us per strand (factor includes a copy)",
            us(t[0]),
            us(t[1]),
            us(t[2])
        );
    }
    println!("per 16-vertex strand (min of 300 batches):");
    println!("  assemble blocks      {:.2} us", us(t_assemble));
    println!(
        "  block  factor/solve  {:.2} / {:.2} us",
        us(t_block),
        us(t_block_solve)
    );
    println!(
        "  scalar factor/solve  {:.2} / {:.2} us",
        us(t_scalar),
        us(t_scalar_solve)
    );
}
