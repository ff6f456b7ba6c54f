//! Collisions of strand vertices with the colliders, after the solve.
//!
//! Each free vertex is tested in head-local coordinates at the end of the
//! step; a vertex closer than `thickness_m` to a collider is pushed out along
//! the collider normal and its velocity relative to the (rigidly moving)
//! collider loses its inward normal part `Δv_n`. Coulomb friction on the
//! tangential part `v_t`: if `|v_t| <= μ_s Δv_n` it sticks (`v_t = 0`),
//! otherwise `v_t` shrinks by `μ_k Δv_n`; the tangential displacement of the
//! step is corrected to match, so a sticking vertex does not creep.
//!
//! A vertex that starts a run inside a collider (Sintel's roots do) is not
//! pushed out at once: the penetration it is allowed shrinks by
//! `depenetration_speed_m_s · dt` per step, and the push moves the position
//! only, adding no velocity, so the strand slides out over a few frames
//! instead of exploding.
//!
//! A vertex is pushed out only as far as its strand can reach
//! ([`StrandProjection::reach_m`]): a free vertex 50 µm along the strand
//! from a root lying on the skin cannot be 0.5 mm off it without stretching
//! that segment tenfold (Ratboy's mohawk has such strands), so its contact
//! distance is `min(thickness_m, reach)`.

use super::{Clearance, Effect, Phase, ProjectionCounts, StepContext, StepNeeds, StrandProjection};

/// Contact response against the scene's colliders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collisions {
    /// Static friction coefficient μ_s.
    pub friction_static: f64,
    /// Kinetic friction coefficient μ_k (at most μ_s).
    pub friction_kinetic: f64,
    /// Contact distance (strand radius plus margin), metres.
    pub thickness_m: f64,
    /// Speed at which vertices that start inside are pushed out, m/s.
    pub depenetration_speed_m_s: f64,
}

impl Default for Collisions {
    fn default() -> Self {
        Self {
            friction_static: 0.3,
            friction_kinetic: 0.2,
            thickness_m: 5e-4,
            depenetration_speed_m_s: 0.05,
        }
    }
}

impl Effect for Collisions {
    fn name(&self) -> &'static str {
        "collisions"
    }

    fn phase(&self) -> Phase {
        Phase::Projection
    }

    fn needs(&self) -> StepNeeds {
        StepNeeds {
            collider_sdf: true,
            ..StepNeeds::NONE
        }
    }

    fn contact_thickness_m(&self) -> Option<f64> {
        Some(self.thickness_m)
    }

    fn project(&self, ctx: &StepContext<'_>, s: &mut StrandProjection<'_>) -> ProjectionCounts {
        let mut counts = ProjectionCounts::default();
        let Some(colliders) = ctx.colliders else {
            return counts;
        };
        let to_local = ctx.head_end.inverse();
        let head_start = ctx.head_start;
        let head_end = ctx.head_end;
        let shrink = self.depenetration_speed_m_s * ctx.dt_s;
        // The clearances are for one contact band; another band queries.
        let mut cache = (s.clearance.len() == s.x.len() && s.clearance_band_m == self.thickness_m)
            .then_some(&mut *s.clearance);
        for i in 0..s.x.len() {
            if s.pinned[i] {
                continue;
            }
            s.allowed_depth[i] = (s.allowed_depth[i] - shrink).max(0.0);
            let p_local = to_local.apply(&s.x[i]);
            let query = if let Some(c) = cache.as_deref_mut().map(|c| &mut c[i]) {
                let moved = p_local - c.at;
                if moved.x.abs() + moved.y.abs() + moved.z.abs() < c.l1_m {
                    // Certainly out of contact: what the query would give.
                    s.allowed_depth[i] = 0.0;
                    continue;
                }
                let (q, clearance) = colliders.query_with_clearance(&p_local, self.thickness_m);
                *c = Clearance {
                    at: p_local,
                    l1_m: clearance,
                };
                q
            } else {
                colliders.query(&p_local, self.thickness_m)
            };
            // No collider within the band, or one at least `thickness_m` away
            // (then the penetration below is not positive): no contact.
            let Some((d, n_local)) = query else {
                s.allowed_depth[i] = 0.0;
                continue;
            };
            let penetration = self.thickness_m.min(s.reach_m[i]) - d;
            if penetration <= 0.0 {
                s.allowed_depth[i] = 0.0;
                continue;
            }
            counts.contacts += 1;
            let n = head_end.apply_vector(&n_local);
            let push = penetration - s.allowed_depth[i];
            if push > 0.0 {
                s.x[i] += n * push;
            }
            let left = penetration - push.max(0.0);
            s.allowed_depth[i] = s.allowed_depth[i].min(left);
            if s.allowed_depth[i] > 0.0 {
                counts.depenetrating += 1;
            }
            counts.max_penetration_m = counts.max_penetration_m.max(left.max(0.0));
            // Collider velocity at the contact point (rigid head motion over the step).
            let v_collider = (head_end.apply(&p_local) - head_start.apply(&p_local)) / ctx.dt_s;
            let v_rel = s.v[i] - v_collider;
            let vn = v_rel.dot(&n);
            if vn >= 0.0 {
                continue;
            }
            let dvn = -vn;
            let vt = v_rel - n * vn;
            let vt_len = vt.norm();
            let vt_new = if vt_len <= self.friction_static * dvn {
                vt * 0.0
            } else {
                vt * (1.0 - self.friction_kinetic * dvn / vt_len).max(0.0)
            };
            let v_new = v_collider + vt_new;
            // The solve already moved the vertex by h·v; friction takes back the
            // tangential part it removed (the normal part is the push above).
            let dv = v_new - s.v[i];
            s.x[i] += (dv - n * dv.dot(&n)) * ctx.dt_s;
            s.v[i] = v_new;
        }
        counts
    }
}
