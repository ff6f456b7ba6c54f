//! Cameras and lights: a perspective look-at camera that can frame a bounding
//! box, directional lights, and the orthographic light-space projection used by
//! the deep shadow maps.

use hair_core::{Aabb, Vec3};

/// A pinhole camera looking from `eye` at `target`. Image `y` runs down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position (world).
    pub eye: Vec3,
    /// Point the camera looks at (world).
    pub target: Vec3,
    /// Approximate up direction (world); need not be orthogonal to the view.
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target`.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, fov_y_deg: f32) -> Self {
        Self {
            eye,
            target,
            up,
            fov_y_deg,
        }
    }

    /// A camera looking at the centre of `bounds` from direction `from`
    /// (pointing from the box toward the eye), just far enough that all eight
    /// corners of the box fall inside a `width x height` image with a 4%
    /// margin on each side.
    pub fn framing(bounds: &Aabb, from: Vec3, width: u32, height: u32) -> Self {
        let fov_y_deg = 30.0f32;
        let center = bounds.center();
        let dir = normalize_or(from, Vec3::z());
        let up = if dir.y.abs() > 0.95 { Vec3::z() } else { Vec3::y() };
        let aspect = width.max(1) as f32 / height.max(1) as f32;
        let tan_y = 0.92 * (0.5 * fov_y_deg).to_radians().tan();
        let tan_x = tan_y * aspect;
        let probe = Self::look_at(center + dir, center, up, fov_y_deg);
        let (right, cam_up, forward) = probe.basis();
        // A corner at offset c from the centre is inside when, at distance d,
        // |c.right| <= tan_x (d + c.forward) and likewise vertically.
        let ext = bounds.extent();
        let mut distance = 1e-6f32.max(0.5 * ext.norm() * 1e-3);
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 } * ext.x,
                if i & 2 == 0 { -0.5 } else { 0.5 } * ext.y,
                if i & 4 == 0 { -0.5 } else { 0.5 } * ext.z,
            );
            let along = c.dot(&forward);
            distance = distance
                .max(c.dot(&right).abs() / tan_x - along)
                .max(c.dot(&cam_up).abs() / tan_y - along);
        }
        // Keep the eye outside the box's bounding sphere.
        distance = distance.max(0.5 * ext.norm() * 1.05);
        Self::look_at(center + dir * distance, center, up, fov_y_deg)
    }

    /// Where `p_world` lands in a `width x height` image: `(x_px, y_px, depth)`
    /// with pixel centres at `i + 0.5`, `y` down, and depth along the view
    /// axis; `None` behind the camera.
    pub fn project(&self, p_world: Vec3, width: u32, height: u32) -> Option<[f32; 3]> {
        Projection::perspective(self, width, height, 0.0).project(p_world)
    }

    /// The camera's orthonormal basis `(right, up, forward)`.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let forward = normalize_or(self.target - self.eye, -Vec3::z());
        let mut right = forward.cross(&self.up);
        if right.norm_squared() < 1e-12 {
            right = forward.cross(&any_perpendicular(forward));
        }
        let right = right.normalize();
        let up = right.cross(&forward);
        (right, up, forward)
    }
}

/// A light at infinity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the scene toward the light.
    pub direction: Vec3,
    /// Linear RGB intensity.
    pub color: Vec3,
}

impl DirectionalLight {
    /// A light shining from `direction` (scene toward light; normalised here).
    pub fn new(direction: Vec3, color: Vec3) -> Self {
        Self {
            direction: normalize_or(direction, Vec3::y()),
            color,
        }
    }

    /// The default key light: from the upper front right, white.
    pub fn key() -> Self {
        Self::new(Vec3::new(0.6, 0.8, 0.6), Vec3::repeat(1.0))
    }
}

/// `v / |v|`, or `fallback` when `v` is zero or not finite.
pub(crate) fn normalize_or(v: Vec3, fallback: Vec3) -> Vec3 {
    let n = v.norm();
    if n > 1e-20 && n.is_finite() {
        v / n
    } else {
        fallback
    }
}

/// Some unit vector perpendicular to unit `v`.
pub(crate) fn any_perpendicular(v: Vec3) -> Vec3 {
    let a = if v.x.abs() < 0.6 {
        Vec3::x()
    } else if v.y.abs() < 0.6 {
        Vec3::y()
    } else {
        Vec3::z()
    };
    (a - v * v.dot(&a)).normalize()
}

/// A world-to-raster map: pixel coordinates (centres at `i + 0.5`), a depth
/// that increases away from the viewer, and the pixels per world unit at a
/// depth (to size hair widths).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Projection {
    origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// Perspective: focal length in pixels. Orthographic: pixels per world unit.
    scale: f32,
    cx: f32,
    cy: f32,
    perspective: bool,
    near: f32,
}

impl Projection {
    pub(crate) fn perspective(camera: &Camera, width: u32, height: u32, near: f32) -> Self {
        let (right, up, forward) = camera.basis();
        let half_y = (0.5 * camera.fov_y_deg.clamp(1.0, 170.0)).to_radians();
        Self {
            origin: camera.eye,
            right,
            up,
            forward,
            scale: 0.5 * height as f32 / half_y.tan(),
            cx: 0.5 * width as f32,
            cy: 0.5 * height as f32,
            perspective: true,
            near,
        }
    }

    /// Looking along `-light_dir` at `bounds`, covering the box with a
    /// `resolution^2` map; depth 0 is the box's nearest plane to the light.
    pub(crate) fn orthographic(light_dir: Vec3, bounds: &Aabb, resolution: u32) -> Self {
        let forward = -normalize_or(light_dir, Vec3::y());
        let right = any_perpendicular(forward);
        let up = right.cross(&forward);
        let c = bounds.center();
        let radius = (0.5 * bounds.extent().norm()).max(1e-6) * 1.02;
        Self {
            origin: c - forward * radius,
            right,
            up,
            forward,
            scale: 0.5 * resolution as f32 / radius,
            cx: 0.5 * resolution as f32,
            cy: 0.5 * resolution as f32,
            perspective: false,
            near: -f32::INFINITY,
        }
    }

    /// `(x_px, y_px, depth)`, or `None` behind the near plane.
    #[inline]
    pub(crate) fn project(&self, p: Vec3) -> Option<[f32; 3]> {
        let d = p - self.origin;
        let z = d.dot(&self.forward);
        if self.perspective {
            if z <= self.near {
                return None;
            }
            let s = self.scale / z;
            Some([self.cx + d.dot(&self.right) * s, self.cy - d.dot(&self.up) * s, z])
        } else {
            Some([
                self.cx + d.dot(&self.right) * self.scale,
                self.cy - d.dot(&self.up) * self.scale,
                z,
            ])
        }
    }

    /// Unit direction of the perspective ray through raster point `(x, y)`.
    pub(crate) fn ray_direction(&self, x: f32, y: f32) -> Vec3 {
        (self.forward * self.scale + self.right * (x - self.cx) - self.up * (y - self.cy)).normalize()
    }

    /// Pixels per world unit at `depth`.
    #[inline]
    pub(crate) fn pixels_per_unit(&self, depth: f32) -> f32 {
        if self.perspective {
            self.scale / depth
        } else {
            self.scale
        }
    }

    pub(crate) fn eye(&self) -> Vec3 {
        self.origin
    }

    pub(crate) fn forward(&self) -> Vec3 {
        self.forward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_puts_the_box_centre_mid_image_and_the_box_inside() {
        let b = Aabb::from_points(&[Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 2.0, 0.5)]);
        let cam = Camera::framing(&b, Vec3::z(), 640, 480);
        let proj = Projection::perspective(&cam, 640, 480, 1e-3);
        let c = proj.project(b.center()).unwrap();
        assert!((c[0] - 320.0).abs() < 1e-3 && (c[1] - 240.0).abs() < 1e-3);
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let q = proj.project(p).unwrap();
            assert!(q[0] > 0.0 && q[0] < 640.0 && q[1] > 0.0 && q[1] < 480.0, "{q:?}");
        }
        // And fills most of the image in at least one direction.
        let px: Vec<[f32; 3]> = (0..8)
            .map(|i| {
                let p = Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                );
                proj.project(p).unwrap()
            })
            .collect();
        let span = |k: usize| {
            px.iter().map(|q| q[k]).fold(f32::NEG_INFINITY, f32::max)
                - px.iter().map(|q| q[k]).fold(f32::INFINITY, f32::min)
        };
        assert!(
            span(0) > 0.8 * 640.0 || span(1) > 0.8 * 480.0,
            "{} x {}",
            span(0),
            span(1)
        );
        // Up in the world is up in the image.
        let top = proj.project(b.center() + Vec3::y() * 0.1).unwrap();
        assert!(top[1] < c[1]);
    }

    #[test]
    fn looking_straight_down_has_a_valid_basis() {
        let cam = Camera::look_at(Vec3::new(0.0, 5.0, 0.0), Vec3::zeros(), Vec3::y(), 40.0);
        let (r, u, f) = cam.basis();
        assert!(r.iter().chain(u.iter()).chain(f.iter()).all(|c| c.is_finite()));
        assert!(r.dot(&f).abs() < 1e-6 && u.dot(&f).abs() < 1e-6);
    }
}
