//! The head's rigid motion: transforms, keyframes, interpolation (lerp of the
//! translation, slerp of the rotation).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A 3-vector of `f64`, the simulation's internal vector type.
pub type V3 = Vector3<f64>;

/// A rigid transform `p -> R p + t` (head-local to world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTransform {
    /// Rotation `R`.
    pub rotation: UnitQuaternion<f64>,
    /// Translation `t`, metres.
    pub translation: V3,
}

impl Default for RigidTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl RigidTransform {
    /// The identity.
    pub const IDENTITY: Self = Self {
        rotation: UnitQuaternion::new_unchecked(Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        translation: V3::new(0.0, 0.0, 0.0),
    };

    /// A pure translation.
    pub fn from_translation(t: V3) -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: t,
        }
    }

    /// Rotation `rotation` about the point `pivot`, then translation `t`:
    /// `p -> pivot + R (p - pivot) + t`.
    pub fn about_pivot(rotation: UnitQuaternion<f64>, t: V3, pivot: V3) -> Self {
        Self {
            rotation,
            translation: pivot + t - rotation * pivot,
        }
    }

    /// Maps a point.
    #[inline]
    pub fn apply(&self, p: &V3) -> V3 {
        self.rotation * p + self.translation
    }

    /// Maps a direction (rotation only).
    #[inline]
    pub fn apply_vector(&self, v: &V3) -> V3 {
        self.rotation * v
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// `self ∘ other` (apply `other` first).
    pub fn compose(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }
}

/// One keyframe of the head motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe {
    /// Time of the key, seconds.
    pub time_s: f64,
    /// Translation at the key, metres.
    pub translation: V3,
    /// Rotation at the key (about the motion's pivot).
    pub rotation: UnitQuaternion<f64>,
}

/// Keyframed rigid head motion. Between keys the translation is interpolated
/// linearly and the rotation by slerp; before the first and after the last
/// key the motion holds. No key means the head stays at the identity, where
/// the groom and colliders are given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeadMotion {
    /// Rotation centre, metres (the rest pose frame).
    pub pivot: V3,
    /// Keys in strictly increasing time.
    pub keys: Vec<Keyframe>,
}

impl HeadMotion {
    /// The head transform at `time_s`.
    pub fn at(&self, time_s: f64) -> RigidTransform {
        let (rotation, translation) = match self.keys.as_slice() {
            [] => return RigidTransform::IDENTITY,
            [k] => (k.rotation, k.translation),
            keys => {
                let i = keys.partition_point(|k| k.time_s <= time_s);
                if i == 0 {
                    (keys[0].rotation, keys[0].translation)
                } else if i == keys.len() {
                    let k = &keys[keys.len() - 1];
                    (k.rotation, k.translation)
                } else {
                    let (a, b) = (&keys[i - 1], &keys[i]);
                    let s = ((time_s - a.time_s) / (b.time_s - a.time_s)).clamp(0.0, 1.0);
                    let r = a.rotation.try_slerp(&b.rotation, s, 1e-12).unwrap_or(if s < 0.5 {
                        a.rotation
                    } else {
                        b.rotation
                    });
                    (r, a.translation.lerp(&b.translation, s))
                }
            }
        };
        RigidTransform::about_pivot(rotation, translation, self.pivot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframes_interpolate_with_lerp_and_slerp() {
        let quarter = UnitQuaternion::from_axis_angle(&V3::y_axis(), std::f64::consts::FRAC_PI_2);
        let m = HeadMotion {
            pivot: V3::new(0.0, 1.0, 0.0),
            keys: vec![
                Keyframe {
                    time_s: 0.0,
                    translation: V3::zeros(),
                    rotation: UnitQuaternion::identity(),
                },
                Keyframe {
                    time_s: 1.0,
                    translation: V3::new(2.0, 0.0, 0.0),
                    rotation: quarter,
                },
            ],
        };
        let half = m.at(0.5);
        assert!((half.rotation.angle() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // The pivot moves only by the translation.
        assert!((half.apply(&V3::new(0.0, 1.0, 0.0)) - V3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
        assert_eq!(m.at(-1.0), m.at(0.0));
        assert_eq!(m.at(5.0), m.at(1.0));
        let t = m.at(0.3);
        let p = V3::new(0.3, -0.2, 0.7);
        assert!((t.inverse().apply(&t.apply(&p)) - p).norm() < 1e-12);
        assert!((t.compose(&t.inverse()).apply(&p) - p).norm() < 1e-12);
    }
}
