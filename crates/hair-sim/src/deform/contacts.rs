//! The collider set's side of a deforming character: moving its deforming
//! shapes to a step, bounding how far their surfaces can have moved between
//! two steps (for the contact cache), and contacts that carry the surface
//! velocity friction is measured against.

use crate::collider::{ColliderSet, ColliderShape};
use crate::transform::V3;

/// A contact found by [`ColliderSet::contact_with_clearance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Signed distance, negative inside, metres.
    pub distance: f64,
    /// Outward unit normal.
    pub normal: V3,
    /// Velocity of the surface at the closest point, when the collider
    /// deforms (`None`: it moves rigidly with the head).
    pub velocity: Option<V3>,
}

/// Deforming shapes: stepping them, the bound on their motion, and
/// contacts with their surface velocity.
impl ColliderSet {
    /// Moves every deforming shape to the end of the step `t0 -> t1`.
    pub fn set_step(&mut self, t0: f64, t1: f64) {
        for s in &mut self.shapes {
            if let ColliderShape::Deforming(c) = s {
                c.set_step(t0, t1);
            }
        }
    }

    /// Whether some shape deforms.
    pub fn deforms(&self) -> bool {
        self.shapes
            .iter()
            .any(|s| matches!(s, ColliderShape::Deforming(_)))
    }

    /// Sum of the deforming shapes' `S(t)` at the end of the current step
    /// (0 without one): between two steps no collider surface point has
    /// moved farther (`|Δp|₁`) than the difference of their values, so a
    /// clearance found at one step still holds, less that difference, at
    /// another.
    pub fn swept_l1_m(&self) -> f64 {
        self.shapes
            .iter()
            .map(|s| match s {
                ColliderShape::Deforming(c) => c.swept_l1_m(),
                _ => 0.0,
            })
            .sum()
    }

    /// Where a point is certainly outside every deforming shape, they are
    /// queried only this far ([`crate::deform::DeformingCollider::contact_outside`]).
    pub const OUTSIDE_QUERY_M: f64 = 0.01;

    /// [`ColliderSet::contact_with_clearance`], and how far (`|Δp|₁`, with
    /// the surfaces' motion) `p` is certainly outside every deforming shape
    /// (0: not known). With `outside` (the caller knows `p` is outside
    /// them), the deforming shapes are queried only to
    /// [`ColliderSet::OUTSIDE_QUERY_M`]: what is farther is no contact,
    /// the same answer as the unbounded query's for an outside point.
    pub fn contact_outside(&self, p: &V3, band: f64, outside: bool) -> (Option<Contact>, f64, f64) {
        let mut best: Option<Contact> = None;
        let mut clearance = f64::INFINITY;
        let mut outside_l1 = f64::INFINITY;
        let mut nan = false;
        for s in &self.shapes {
            let (q, c) = match s {
                ColliderShape::Deforming(d) => {
                    let r = if outside {
                        d.contact_outside(p, band, Self::OUTSIDE_QUERY_M)
                    } else {
                        Some(d.contact(p, band))
                    };
                    let Some((q, c)) = r else {
                        clearance = clearance.min(Self::OUTSIDE_QUERY_M - band);
                        outside_l1 = outside_l1.min(Self::OUTSIDE_QUERY_M);
                        continue;
                    };
                    outside_l1 = outside_l1.min(q.map_or(0.0, |(d, _, _)| d.max(0.0)));
                    let q = q.map(|(distance, normal, v)| Contact {
                        distance,
                        normal,
                        velocity: Some(v),
                    });
                    (q, c)
                }
                _ => s.contact_with_clearance(p, band),
            };
            nan |= c.is_nan();
            clearance = clearance.min(c);
            if let Some(q) = q
                && best.is_none_or(|b| q.distance < b.distance)
            {
                best = Some(q);
            }
        }
        if self.shapes.is_empty() || nan {
            return (best, 0.0, 0.0);
        }
        let margin = Self::CLEARANCE_MARGIN_M;
        (
            best,
            (clearance - margin).max(0.0),
            (outside_l1 - margin).max(0.0),
        )
    }

    /// [`ColliderSet::query_with_clearance`] with the contact's surface
    /// velocity where the deepest collider deforms.
    pub fn contact_with_clearance(&self, p: &V3, band: f64) -> (Option<Contact>, f64) {
        let mut best: Option<Contact> = None;
        let mut clearance = f64::INFINITY;
        let mut nan = false;
        for s in &self.shapes {
            let (q, c) = s.contact_with_clearance(p, band);
            nan |= c.is_nan();
            clearance = clearance.min(c);
            if let Some(q) = q
                && best.is_none_or(|b| q.distance < b.distance)
            {
                best = Some(q);
            }
        }
        let clearance = if self.shapes.is_empty() || nan {
            0.0
        } else {
            (clearance - Self::CLEARANCE_MARGIN_M).max(0.0)
        };
        (best, clearance)
    }
}
