//! The scalp's shape: an axis-aligned ellipsoid, its implicit function,
//! surface points and normals, and the push that keeps generated vertices
//! outside it.

use crate::Vec3;
use crate::bspline::normalize_or;

/// An axis-aligned ellipsoid (a sphere when the radii are equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre.
    pub center: Vec3,
    /// Semi-axis lengths along x, y, z (all positive).
    pub radii: Vec3,
}

impl Ellipsoid {
    /// `sum(((p - c) / r)^2)`: below 1 inside, 1 on the surface, above 1 outside.
    pub fn implicit(&self, p: &Vec3) -> f32 {
        (p - self.center).component_div(&self.radii).norm_squared()
    }

    /// The surface point in unit-sphere direction `u`: `center + radii * u`.
    pub fn surface_point(&self, u: &Vec3) -> Vec3 {
        self.center + self.radii.component_mul(u)
    }

    /// Outward unit normal at the surface point of unit-sphere direction `u`.
    pub fn normal(&self, u: &Vec3) -> Vec3 {
        normalize_or(u.component_div(&self.radii), Vec3::y())
    }

    /// `p` scaled away from the centre so that its implicit value is at
    /// least `(1 + clearance)^2`; points already that far out are unchanged.
    pub fn push_outside(&self, p: &Vec3, clearance: f32) -> Vec3 {
        let f = self.implicit(p);
        let want = (1.0 + clearance) * (1.0 + clearance);
        if f >= want {
            return *p;
        }
        if f > 1e-12 {
            self.center + (p - self.center) * (want / f).sqrt()
        } else {
            // At the centre: any direction will do; go up.
            self.center + Vec3::new(0.0, self.radii.y * (1.0 + clearance), 0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ScalpParams;

    #[test]
    fn push_outside_reaches_the_clearance() {
        let e = ScalpParams::default().ellipsoid();
        for p in [
            Vec3::new(0.01, 0.02, -0.03),
            Vec3::zeros(),
            Vec3::new(0.0, 0.1, 0.0),
        ] {
            let q = e.push_outside(&p, 0.01);
            assert!(e.implicit(&q) >= 1.0201 * (1.0 - 1e-6), "{q:?}");
        }
        let far = Vec3::new(1.0, 1.0, 1.0);
        assert_eq!(e.push_outside(&far, 0.01), far);
    }
}
