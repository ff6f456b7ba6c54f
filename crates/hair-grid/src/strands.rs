//! Strands as curves for splatting: points spaced along every segment, so a
//! coarse grid sees continuous hair rather than one dot per control vertex
//! (a raw vertex splat of a groom whose segments are longer than a cell is a
//! sponge of isolated blobs, whose shell fails the eikonal check almost
//! everywhere).

use hair_core::{Groom, Vec3};

/// Points along each strand's polyline, at most `spacing` apart: each
/// segment `[a, b)` contributes `ceil(|b - a| / spacing)` evenly spaced
/// points starting at `a`, and each strand's last vertex is added once. The
/// count per unit length is then about `1 / spacing`, so the splatted
/// density measures hair length per cell. A non-positive or non-finite
/// spacing returns the vertices themselves.
pub fn strand_samples(groom: &Groom, spacing: f32) -> Vec<Vec3> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return groom.positions().to_vec();
    }
    let mut out = Vec::with_capacity(groom.vertex_count());
    for s in groom.strands() {
        for w in s.positions.windows(2) {
            let d = w[1] - w[0];
            // Cap the subdivision so a corrupt coordinate cannot allocate without bound.
            let n = ((d.norm() / spacing).ceil() as usize).clamp(1, 1 << 16);
            out.extend((0..n).map(|k| w[0] + d * (k as f32 / n as f32)));
        }
        if let Some(last) = s.positions.last() {
            out.push(*last);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_evenly_spaced_and_keep_the_ends() {
        let g = Groom::from_strands([vec![
            Vec3::zeros(),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
        ]])
        .unwrap();
        let p = strand_samples(&g, 0.25);
        // 4 points on the first segment, 2 on the second, plus the tip.
        assert_eq!(p.len(), 7);
        assert_eq!(p[0], Vec3::zeros());
        assert_eq!(p[4], Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(*p.last().unwrap(), Vec3::new(1.0, 0.5, 0.0));
        for w in p.windows(2) {
            assert!((w[1] - w[0]).norm() <= 0.25 + 1e-6);
        }
    }

    #[test]
    fn bad_spacing_falls_back_to_the_vertices() {
        let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::x()]]).unwrap();
        assert_eq!(strand_samples(&g, 0.0), g.positions());
        assert_eq!(strand_samples(&g, f32::NAN), g.positions());
    }
}
