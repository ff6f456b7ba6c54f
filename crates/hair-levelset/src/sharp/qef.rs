//! Feature points from tangent planes: the point minimising the squared
//! distances to the planes of a cell's crossings (a quadric error function,
//! solved by a truncated eigen decomposition as in dual contouring), and the
//! distinct face normals among a set of planes.

use hair_core::Vec3;

/// A tangent plane: a point on it and its unit normal.
pub(super) type Plane = (Vec3, Vec3);

/// The minimiser of a quadric error function.
pub(super) struct QefSolution {
    /// The point minimising `sum (n_i . (x - p_i))^2`.
    pub x: Vec3,
    /// Mean squared distance of the planes from `x`.
    pub residual: f32,
    /// Directions the planes fix (3 at a corner, 2 along an edge).
    pub rank: usize,
}

/// Eigen decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations:
/// (eigenvalues, eigenvectors as columns).
#[allow(
    clippy::needless_range_loop,
    reason = "Jacobi rotations index rows and columns together"
)]
fn symmetric_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..20 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off < 1e-14 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-18 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// The point minimising `sum (n_i . (x - p_i))^2`, nearest the mass point
/// along directions the planes do not fix, with the mean squared residual
/// and the number of directions fixed; `None` for fewer than two planes.
#[allow(
    clippy::needless_range_loop,
    reason = "3x3 normal equations indexed by row and column"
)]
pub(super) fn solve_qef(planes: &[Plane]) -> Option<QefSolution> {
    if planes.len() < 2 {
        return None;
    }
    let m = planes.iter().fold(Vec3::zeros(), |s, (p, _)| s + p) / planes.len() as f32;
    let mut a = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (p, n) in planes {
        let d = f64::from(n.dot(&(p - m)));
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += f64::from(n[i] * n[j]);
            }
            r[i] += f64::from(n[i]) * d;
        }
    }
    let (lambda, v) = symmetric_eigen(a);
    let lmax = lambda.iter().cloned().fold(0.0, f64::max);
    let mut x = [0.0f64; 3];
    let mut rank = 0;
    for k in 0..3 {
        if lambda[k] < 0.1 * lmax || lambda[k] <= 0.0 {
            continue;
        }
        rank += 1;
        let u = [v[0][k], v[1][k], v[2][k]];
        let c = (u[0] * r[0] + u[1] * r[1] + u[2] * r[2]) / lambda[k];
        for i in 0..3 {
            x[i] += c * u[i];
        }
    }
    let x = m + Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32);
    let residual = planes.iter().map(|(p, n)| n.dot(&(x - p)).powi(2)).sum::<f32>() / planes.len() as f32;
    x.iter()
        .all(|c| c.is_finite())
        .then_some(QefSolution { x, residual, rank })
}

/// Up to three distinct normals among `planes`, greedy by support: the
/// normal with the most planes within 25 degrees first, then the best
/// supported of those farther than that from the ones taken, each averaged
/// over the planes within 25 degrees. A crossing next to a corner whose
/// normal came from a bent cell is one plane among dozens: taken as the
/// farthest from the others, it made a corner of the wrong faces (L rot
/// seed 9, pieces 0.46 cell off the shell).
pub(super) fn distinct_normals(planes: &[Plane]) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(3);
    while out.len() < 3 {
        let seed = planes
            .iter()
            .filter(|(_, n)| out.iter().all(|m| m.dot(n) <= 0.9))
            .map(|(_, n)| (planes.iter().filter(|(_, m)| m.dot(n) > 0.9).count(), n))
            .max_by_key(|(count, _)| *count)
            .map(|(_, n)| n);
        let Some(seed) = seed else { break };
        let sum = planes
            .iter()
            .filter(|(_, n)| n.dot(seed) > 0.9)
            .fold(Vec3::zeros(), |s, (_, n)| s + n);
        out.push(sum.normalize());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qef_finds_the_corner_of_three_planes_and_the_edge_point_nearest_the_mass_point() {
        let planes = [
            (Vec3::new(0.7, 0.2, 0.1), Vec3::x()),
            (Vec3::new(0.1, 0.6, 0.3), Vec3::y()),
            (Vec3::new(0.3, 0.1, 0.4), Vec3::z()),
        ];
        let s = solve_qef(&planes).unwrap();
        assert!(
            (s.x - Vec3::new(0.7, 0.6, 0.4)).norm() < 1e-5 && s.residual < 1e-10 && s.rank == 3,
            "{}",
            s.x
        );
        // Two planes: the edge x = 0.7, y = 0.6, z at the mass point's.
        let s = solve_qef(&planes[..2]).unwrap();
        assert!(
            (s.x - Vec3::new(0.7, 0.6, 0.2)).norm() < 1e-5 && s.rank == 2,
            "{}",
            s.x
        );
    }
}
