//! Render hairs interpolated from keyhairs (paper section 5: only the
//! keyhairs are simulated, the rest of the hairs interpolated from them; paper
//! section 4: each render hair is drawn as a B-spline).
//!
//! Each keyhair `i` spawns `per_keyhair` render hairs. The first is the
//! keyhair itself; the others get roots `p = r_i + o`, where `o` is a
//! deterministic jittered point (hashed from `seed`, `i`, `j`) of the disk of
//! radius `spread * s_i / 2` in the plane of `r_i`'s nearest roots, and `s_i`
//! is the mean distance from `r_i` to its three nearest roots (the local root
//! spacing). The shape is blended from the three keyhairs whose roots are
//! nearest `p` (among `i` and its six nearest roots) with inverse-square
//! distance weights `w_k ~ 1 / (|p - r_k|^2 + e^2)`, as root-relative offsets:
//!
//! ```text
//! x_j = p + sum_k w_k (P_k(s_j) - r_k),     N_j = normalize(sum_k w_k N_k(s_j))
//! ```
//!
//! with `s_j` the vertex's fraction of the strand (keyhairs with other vertex
//! counts are sampled by linear interpolation). Offsets are carried in world
//! space, which is exact for translated keyhairs and smooth across the scalp.

use hair_core::{Groom, Vec3};
use rayon::prelude::*;

use crate::ShadeError;
use crate::camera::{any_perpendicular, normalize_or};

/// A small deterministic hash of `(seed, a, b)` to `[0, 1)` (SplitMix64's
/// finaliser): the root jitter of the render hairs, reproducible on every
/// platform and thread count.
pub fn hash01(seed: u64, a: u64, b: u64) -> f32 {
    let mut x = seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    x ^= x >> 30;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 31;
    (x >> 40) as f32 / (1u64 << 24) as f32
}

/// How many render hairs to make and how far to spread them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpolationParams {
    /// Render hairs per keyhair (the first is the keyhair itself).
    pub per_keyhair: usize,
    /// Root disk radius as a fraction of half the local root spacing.
    pub spread: f32,
    /// Seed of the root jitter.
    pub seed: u64,
}

impl Default for InterpolationParams {
    fn default() -> Self {
        Self {
            per_keyhair: 10,
            spread: 1.0,
            seed: 1,
        }
    }
}

/// Interpolated render hairs.
#[derive(Debug, Clone)]
pub struct RenderHairs {
    /// The render hairs, `per_keyhair` consecutive strands per keyhair.
    pub groom: Groom,
    /// Their normals (when keyhair normals were given), one per vertex.
    pub normals: Option<Vec<Vec3>>,
    /// The keyhair each render hair was spawned from.
    pub parent: Vec<u32>,
}

const NEIGHBOURS: usize = 6;

/// Most render-hair vertices one interpolation makes (2^27). About
/// [`BYTES_PER_RENDER_VERTEX`] bytes of each are live at the peak (spawned
/// and joined positions, normals, the renderer's per-vertex shading), so the
/// cap keeps a render under about 8.6 GB; more is refused with the estimate
/// before anything is allocated.
pub const MAX_RENDER_VERTICES: usize = 1 << 27;

/// Bytes per render-hair vertex at the peak of a render (see
/// [`MAX_RENDER_VERTICES`]).
pub const BYTES_PER_RENDER_VERTEX: usize = 64;

/// The `NEIGHBOURS` nearest other roots of every root (sweep over roots
/// sorted by x; ties broken by index, so the result is deterministic).
fn nearest_roots(roots: &[Vec3]) -> Vec<Vec<u32>> {
    let mut order: Vec<u32> = (0..roots.len() as u32).collect();
    order.sort_by(|&a, &b| {
        roots[a as usize]
            .x
            .total_cmp(&roots[b as usize].x)
            .then(a.cmp(&b))
    });
    let mut rank = vec![0usize; roots.len()];
    for (r, &i) in order.iter().enumerate() {
        rank[i as usize] = r;
    }
    (0..roots.len())
        .into_par_iter()
        .map(|i| {
            let p = roots[i];
            let mut best: Vec<(f32, u32)> = Vec::with_capacity(NEIGHBOURS + 1);
            fn consider(best: &mut Vec<(f32, u32)>, d2: f32, j: u32) {
                if best.len() == NEIGHBOURS && (d2, j) >= best[NEIGHBOURS - 1] {
                    return;
                }
                let at = best.partition_point(|&e| e < (d2, j));
                best.insert(at, (d2, j));
                best.truncate(NEIGHBOURS);
            }
            let r = rank[i];
            let bound = |best: &Vec<(f32, u32)>| {
                if best.len() < NEIGHBOURS {
                    f32::INFINITY
                } else {
                    best[NEIGHBOURS - 1].0
                }
            };
            let (mut lo, mut hi) = (r, r + 1);
            loop {
                let mut moved = false;
                if lo > 0 {
                    let j = order[lo - 1];
                    let dx = p.x - roots[j as usize].x;
                    if dx * dx <= bound(&best) {
                        consider(&mut best, (roots[j as usize] - p).norm_squared(), j);
                        lo -= 1;
                        moved = true;
                    }
                }
                if hi < order.len() {
                    let j = order[hi];
                    let dx = roots[j as usize].x - p.x;
                    if dx * dx <= bound(&best) {
                        consider(&mut best, (roots[j as usize] - p).norm_squared(), j);
                        hi += 1;
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
            best.into_iter().map(|e| e.1).collect()
        })
        .collect()
}

/// `P(s) - P(0)` on a polyline, `s` in `[0, 1]` by vertex index.
fn offset_at(p: &[Vec3], s: f32) -> Vec3 {
    let f = s * (p.len() - 1) as f32;
    let i = (f.floor() as usize).min(p.len() - 2);
    let t = f - i as f32;
    p[i] * (1.0 - t) + p[i + 1] * t - p[0]
}

fn value_at(p: &[Vec3], s: f32) -> Vec3 {
    offset_at(p, s) + p[0]
}

/// Interpolates render hairs from `keyhairs` (and their per-vertex `normals`).
pub fn interpolate_render_hairs(
    keyhairs: &Groom,
    normals: Option<&[Vec3]>,
    params: &InterpolationParams,
) -> Result<RenderHairs, ShadeError> {
    let roots = check_keyhairs(keyhairs, normals, params)?;
    let neighbours = nearest_roots(&roots);
    let keys = Keyhairs {
        groom: keyhairs,
        normals,
        roots,
        neighbours,
    };
    let spread = if params.spread.is_finite() {
        params.spread.max(0.0)
    } else {
        1.0
    };
    let per_key: Vec<Spawned> = (0..keyhairs.strand_count())
        .into_par_iter()
        .map(|i| keys.spawn(i, spread, params))
        .collect();
    join_render_hairs(&keys, per_key, params.per_keyhair)
}

/// Rejects normals of the wrong length, zero render hairs per keyhair,
/// keyhairs of fewer than two vertices and non-finite roots; returns the
/// roots.
fn check_keyhairs(
    keyhairs: &Groom,
    normals: Option<&[Vec3]>,
    params: &InterpolationParams,
) -> Result<Vec<Vec3>, ShadeError> {
    if let Some(n) = normals
        && n.len() != keyhairs.vertex_count()
    {
        return Err(ShadeError::LengthMismatch {
            array: "keyhair normals",
            got: n.len(),
            expected: keyhairs.vertex_count(),
        });
    }
    if params.per_keyhair == 0 {
        return Err(ShadeError::BadOption {
            option: "per_keyhair",
            reason: "must be at least 1".into(),
        });
    }
    let vertices = keyhairs.vertex_count().max(1);
    let render_vertices = vertices.saturating_mul(params.per_keyhair);
    if render_vertices > MAX_RENDER_VERTICES {
        return Err(ShadeError::BadOption {
            option: "per_keyhair",
            reason: format!(
                "{} render hairs per keyhair make {render_vertices} vertices, about {:.1} GB; at most {MAX_RENDER_VERTICES} vertices, so at most {} per keyhair for these {vertices} keyhair vertices",
                params.per_keyhair,
                render_vertices as f64 * BYTES_PER_RENDER_VERTEX as f64 / 1e9,
                MAX_RENDER_VERTICES / vertices
            ),
        });
    }
    if let Some(s) = keyhairs.strands().find(|s| s.len() < 2) {
        return Err(hair_core::GroomError::TooFewVertices {
            strand: s.index,
            count: s.len(),
        }
        .into());
    }
    let roots: Vec<Vec3> = keyhairs.strands().map(|s| s.positions[0]).collect();
    if let Some((i, _)) = roots
        .iter()
        .enumerate()
        .find(|(_, r)| !r.iter().all(|c| c.is_finite()))
    {
        return Err(ShadeError::NonFinite {
            strand: i,
            vertex: 0,
            what: "root position",
        });
    }
    Ok(roots)
}

/// The keyhairs render hairs are blended from, with their roots and each
/// root's nearest other roots.
struct Keyhairs<'a> {
    groom: &'a Groom,
    normals: Option<&'a [Vec3]>,
    roots: Vec<Vec3>,
    neighbours: Vec<Vec<u32>>,
}

/// The render hairs spawned from one keyhair.
struct Spawned {
    positions: Vec<Vec3>,
    /// Empty without keyhair normals.
    normals: Vec<Vec3>,
    /// Offset of each render hair's first vertex in `positions`.
    offsets: Vec<u32>,
}

/// Where a keyhair's render hairs are rooted: a disk around its root in the
/// plane of the nearest roots.
struct RootDisk {
    centre: Vec3,
    radius: f32,
    /// Orthonormal axes of the disk's plane.
    e1: Vec3,
    e2: Vec3,
}

impl Keyhairs<'_> {
    /// Keyhair `i`'s root disk: radius `spread * s_i / 2`, `s_i` the mean
    /// distance to its three nearest roots; the scalp plane from the two
    /// nearest roots, else perpendicular to the root segment.
    fn root_disk(&self, i: usize, spread: f32) -> RootDisk {
        let key = self.groom.strand(i);
        let r = self.roots[i];
        let nb = &self.neighbours[i];
        let spacing = if nb.is_empty() {
            0.0
        } else {
            let m = nb.len().min(3);
            nb[..m]
                .iter()
                .map(|&j| (self.roots[j as usize] - r).norm())
                .sum::<f32>()
                / m as f32
        };
        let radius = 0.5 * spacing * spread;
        let root_dir = normalize_or(key.positions[1] - key.positions[0], Vec3::y());
        let plane_n = match nb.as_slice() {
            [a, b, ..] => normalize_or(
                (self.roots[*a as usize] - r).cross(&(self.roots[*b as usize] - r)),
                root_dir,
            ),
            _ => root_dir,
        };
        let e1 = any_perpendicular(plane_n);
        let e2 = plane_n.cross(&e1);
        RootDisk {
            centre: r,
            radius,
            e1,
            e2,
        }
    }

    /// Keyhair `i`'s `per_keyhair` render hairs: itself, then hairs rooted
    /// at jittered points of its root disk.
    fn spawn(&self, i: usize, spread: f32, params: &InterpolationParams) -> Spawned {
        let k = params.per_keyhair;
        let key = self.groom.strand(i);
        let n_vert = key.len();
        let disk = self.root_disk(i, spread);
        let eps2 = (1e-3 * disk.radius).powi(2) + 1e-30;
        let mut out = Spawned {
            positions: Vec::with_capacity(k * n_vert),
            normals: Vec::new(),
            offsets: Vec::with_capacity(k + 1),
        };
        for j in 0..k {
            out.offsets.push(out.positions.len() as u32);
            if j == 0 {
                out.positions.extend_from_slice(key.positions);
                if let Some(nv) = self.normals {
                    out.normals.extend_from_slice(&nv[self.groom.strand_range(i)]);
                }
                continue;
            }
            let u1 = hash01(params.seed, i as u64, 2 * j as u64);
            let u2 = hash01(params.seed, i as u64, 2 * j as u64 + 1);
            let rho = disk.radius * u1.sqrt();
            let theta = std::f32::consts::TAU * u2;
            let p = disk.centre + (disk.e1 * theta.cos() + disk.e2 * theta.sin()) * rho;
            let weights = self.blend_weights(i, p, eps2);
            self.blend(i, p, &weights, n_vert, &mut out);
        }
        out
    }

    /// The three roots nearest `p` among keyhair `i`'s and its neighbours',
    /// with normalised inverse-square weights `1 / (|p - r_k|^2 + eps2)`.
    fn blend_weights(&self, i: usize, p: Vec3, eps2: f32) -> Vec<(f32, usize)> {
        let mut cand: Vec<(f32, u32)> = std::iter::once(i as u32)
            .chain(self.neighbours[i].iter().copied())
            .map(|c| ((self.roots[c as usize] - p).norm_squared(), c))
            .collect();
        cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        cand.truncate(3);
        let wsum: f32 = cand.iter().map(|c| 1.0 / (c.0 + eps2)).sum();
        cand.iter()
            .map(|c| (1.0 / (c.0 + eps2) / wsum, c.1 as usize))
            .collect()
    }

    /// Appends the render hair rooted at `p` with `n_vert` vertices:
    /// `x_j = p + sum_k w_k (P_k(s_j) - r_k)`, and with normals
    /// `N_j = normalize(sum_k w_k N_k(s_j))` (keyhair `i`'s own where the
    /// sum vanishes).
    fn blend(&self, i: usize, p: Vec3, weights: &[(f32, usize)], n_vert: usize, out: &mut Spawned) {
        for v in 0..n_vert {
            let s = v as f32 / (n_vert - 1) as f32;
            let mut x = p;
            for &(w, c) in weights {
                x += offset_at(self.groom.strand(c).positions, s) * w;
            }
            out.positions.push(x);
            if let Some(nv) = self.normals {
                let mut acc = Vec3::zeros();
                for &(w, c) in weights {
                    acc += value_at(&nv[self.groom.strand_range(c)], s) * w;
                }
                let own = nv[self.groom.strand_range(i)][v];
                out.normals.push(normalize_or(acc, own));
            }
        }
    }
}

/// The render hairs of every keyhair in keyhair order, as one groom (roots
/// pinned, thickness from the parent keyhair).
fn join_render_hairs(
    keys: &Keyhairs<'_>,
    per_key: Vec<Spawned>,
    k: usize,
) -> Result<RenderHairs, ShadeError> {
    let keyhairs = keys.groom;
    let mut positions = Vec::with_capacity(per_key.iter().map(|p| p.positions.len()).sum());
    let mut all_normals = Vec::new();
    let mut offsets = vec![0u32];
    let mut parent = Vec::with_capacity(k * keyhairs.strand_count());
    for (i, spawned) in per_key.into_iter().enumerate() {
        let base = positions.len() as u32;
        for w in spawned.offsets.windows(2) {
            offsets.push(base + w[1]);
        }
        positions.extend(spawned.positions);
        offsets.push(positions.len() as u32);
        all_normals.extend(spawned.normals);
        parent.extend(std::iter::repeat_n(i as u32, k));
    }
    let pinned = {
        let mut p = vec![false; positions.len()];
        for &o in &offsets[..offsets.len() - 1] {
            p[o as usize] = true;
        }
        p
    };
    let thickness = keyhairs
        .thickness()
        .map(|t| parent.iter().map(|&i| t[i as usize]).collect());
    let groom = Groom::new(positions, offsets, pinned, thickness)?;
    Ok(RenderHairs {
        groom,
        normals: keys.normals.map(|_| all_normals),
        parent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn comb(n: usize) -> Groom {
        // A row of parallel straight strands 1 cm apart along x, hanging down.
        Groom::from_strands((0..n).map(|i| {
            let x = i as f32 * 0.01;
            (0..5)
                .map(|v| Vec3::new(x, -0.02 * v as f32, 0.001 * (i % 3) as f32))
                .collect::<Vec<_>>()
        }))
        .unwrap()
    }

    #[test]
    fn one_per_keyhair_reproduces_the_keyhairs() {
        let g = comb(8);
        let r = interpolate_render_hairs(
            &g,
            None,
            &InterpolationParams {
                per_keyhair: 1,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(r.groom.positions(), g.positions());
        assert_eq!(r.groom.strand_offsets(), g.strand_offsets());
    }

    #[test]
    fn render_hairs_stay_near_their_keyhair_and_keep_its_shape() {
        let g = comb(10);
        let normals = vec![Vec3::z(); g.vertex_count()];
        let p = InterpolationParams {
            per_keyhair: 6,
            spread: 1.0,
            seed: 3,
        };
        let r = interpolate_render_hairs(&g, Some(&normals), &p).unwrap();
        assert_eq!(r.groom.strand_count(), 60);
        r.groom.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        for s in r.groom.strands() {
            let parent = g.strand(r.parent[s.index] as usize);
            // Roots within half the mean distance to the parent's three nearest roots.
            let r0 = parent.positions[0];
            let mut d: Vec<f32> = g
                .strands()
                .map(|o| (o.positions[0] - r0).norm())
                .filter(|&d| d > 0.0)
                .collect();
            d.sort_by(f32::total_cmp);
            let radius = 0.5 * (d[0] + d[1] + d[2]) / 3.0;
            assert!(
                (s.positions[0] - r0).norm() <= radius * 1.0001,
                "strand {}",
                s.index
            );
            // Identical keyhair shapes: every render hair is a translate of them.
            for v in 1..s.len() {
                let d = (s.positions[v] - s.positions[0]) - (parent.positions[v] - parent.positions[0]);
                assert!(d.norm() < 1e-5);
            }
        }
        assert!(r.normals.unwrap().iter().all(|n| (n - Vec3::z()).norm() < 1e-5));
        // Deterministic.
        let again = interpolate_render_hairs(&g, Some(&normals), &p).unwrap();
        assert_eq!(again.groom, r.groom);
    }

    #[test]
    fn nearest_roots_match_brute_force() {
        let roots: Vec<Vec3> = (0..200)
            .map(|i| Vec3::new(hash01(5, i, 0), hash01(5, i, 1), hash01(5, i, 2)))
            .collect();
        let nb = nearest_roots(&roots);
        for i in 0..roots.len() {
            let mut all: Vec<(f32, u32)> = (0..roots.len() as u32)
                .filter(|&j| j as usize != i)
                .map(|j| ((roots[j as usize] - roots[i]).norm_squared(), j))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let want: Vec<u32> = all[..NEIGHBOURS].iter().map(|e| e.1).collect();
            assert_eq!(nb[i], want);
        }
    }

    #[test]
    fn mismatched_normals_are_rejected() {
        let g = comb(3);
        let e =
            interpolate_render_hairs(&g, Some(&[Vec3::z()]), &InterpolationParams::default()).unwrap_err();
        assert!(matches!(
            e,
            ShadeError::LengthMismatch {
                array: "keyhair normals",
                ..
            }
        ));
    }
}
