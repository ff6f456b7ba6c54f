//! Collisions of strand vertices with the colliders, after the solve.
//!
//! Each free vertex is tested in head-local coordinates at the end of the
//! step; a vertex closer than `thickness_m` to a collider is pushed out along
//! the collider normal and its velocity relative to the collider (moving
//! rigidly with the head, or, for a deforming mesh, at the surface velocity
//! interpolated at the closest point) loses its inward normal part `Δv_n`. Coulomb friction on the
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
//! ([`Collisions`] keeps it per vertex): a free vertex 50 µm along the strand
//! from a root lying on the skin cannot be 0.5 mm off it without stretching
//! that segment tenfold (Ratboy's mohawk has such strands), so its contact
//! distance is `min(thickness_m, reach)`.

use std::sync::{Mutex, PoisonError};

use rayon::prelude::*;
use serde::Deserialize;

use super::{
    ChunkProjection, Effect, EffectParams, EffectSetup, Needs, Phase, PlacedStrands, ProjectionCounts,
    StepContext, StrandProjection,
};
use crate::SimError;
use crate::collider::ColliderSet;
use crate::model::StrandModel;
use crate::scene::{Invalid, KeyPath};
use crate::simulation::SimState;
use crate::transform::V3;

/// Contact response against the scene's colliders, as a scene lists it
/// (`kind = "collisions"`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionsParams {
    /// Static friction coefficient μ_s (0.3).
    pub friction_static: f64,
    /// Kinetic friction coefficient μ_k, at most μ_s (0.2).
    pub friction_kinetic: f64,
    /// Contact distance (strand radius plus margin), metres (5e-4).
    pub thickness_m: f64,
    /// Speed at which vertices that start inside are pushed out, m/s (0.05).
    pub depenetration_speed_m_s: f64,
}

impl Default for CollisionsParams {
    fn default() -> Self {
        Self {
            friction_static: 0.3,
            friction_kinetic: 0.2,
            thickness_m: 5e-4,
            depenetration_speed_m_s: 0.05,
        }
    }
}

impl EffectParams for CollisionsParams {
    const KIND: &'static str = "collisions";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.non_negative("friction_static", self.friction_static)?;
        at.non_negative("friction_kinetic", self.friction_kinetic)?;
        at.ensure(
            self.friction_kinetic <= self.friction_static,
            "friction_kinetic",
            || {
                format!(
                    "must not exceed friction_static ({} > {})",
                    self.friction_kinetic, self.friction_static
                )
            },
        )?;
        at.non_negative("thickness_m", self.thickness_m)?;
        at.positive("depenetration_speed_m_s", self.depenetration_speed_m_s)
    }

    fn needs(&self) -> Needs {
        Needs {
            colliders: true,
            grid: None,
        }
    }

    fn build(&self, setup: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(Collisions::new(*self, setup)))
    }
}

/// Where a vertex was last queried against the colliders (head-local) and
/// how far it may move from there (`|Δp|₁`, metres) while it is certainly
/// not in contact ([`ColliderSet::query_with_clearance`]): the collision
/// effect skips the query of such a vertex. The skip gives exactly what the
/// query would, so a cleared, stale or missing cache changes no result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clearance {
    /// Head-local position at the query.
    pub at: V3,
    /// Clearance from there, metres (0: query every step).
    pub l1_m: f64,
    /// [`ColliderSet::swept_l1_m`] at the query: a deforming surface
    /// moves toward the vertex by at most the change of that value, which
    /// the skip takes off the clearance (always 0 for rigid colliders).
    pub swept_l1_m: f64,
    /// How far (`|Δp|₁`, with the surfaces' motion) the vertex is certainly
    /// outside every deforming collider: within it the next query of a
    /// deforming mesh is bounded ([`ColliderSet::contact_outside`]).
    pub outside_l1_m: f64,
}

/// The per-vertex contact state of one chunk of strands.
#[derive(Debug, Clone, Default)]
struct ChunkContacts {
    /// Penetration still tolerated while a vertex that started inside a
    /// collider is pushed out gently, metres (part of [`SimState`]).
    allowed_depth: Vec<f64>,
    /// The clearance cache (empty while caches are off).
    clearance: Vec<Clearance>,
}

/// The collision effect of a simulation: its parameters and its state.
///
/// The state is kept per chunk of strands, each behind its own lock, so
/// that [`Effect::project_chunk`] can take `&self` while the chunks run in
/// parallel: every chunk is corrected by one worker, so no lock is ever
/// waited for.
#[derive(Debug)]
pub struct Collisions {
    params: CollisionsParams,
    /// First global vertex of each chunk.
    chunk_start: Vec<usize>,
    /// Per-vertex reach, metres: the largest collider distance the vertex
    /// can be held at without stretching its strand (see [`contact_reach`]).
    reach_m: Vec<f64>,
    chunks: Vec<Mutex<ChunkContacts>>,
}

impl Collisions {
    /// The effect for the strands and colliders of `setup`, with no vertex
    /// being pushed out and the clearance cache on.
    pub fn new(params: CollisionsParams, setup: &EffectSetup<'_>) -> Self {
        let reach_m = match setup.colliders {
            Some(c) => contact_reach(setup.model, c, params.thickness_m),
            None => vec![f64::INFINITY; setup.model.vertex_count()],
        };
        let chunks = setup
            .chunks
            .iter()
            .map(|c| {
                let n = c.vertices.len();
                Mutex::new(ChunkContacts {
                    allowed_depth: vec![0.0; n],
                    clearance: vec![Clearance::default(); n],
                })
            })
            .collect();
        Self {
            params,
            chunk_start: setup.chunks.iter().map(|c| c.vertices.start).collect(),
            reach_m,
            chunks,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &CollisionsParams {
        &self.params
    }

    /// Pushes one strand out of the colliders and applies friction.
    /// `depth`, `reach_m` and `cache` are the strand's entries of the
    /// per-vertex state.
    fn project_strand(
        &self,
        ctx: &StepContext<'_>,
        colliders: &ColliderSet,
        s: &mut StrandProjection<'_>,
        depth: &mut [f64],
        reach_m: &[f64],
        mut cache: Option<&mut [Clearance]>,
    ) -> ProjectionCounts {
        let mut counts = ProjectionCounts::default();
        let to_local = ctx.head_end.inverse();
        let head_start = ctx.head_start;
        let head_end = ctx.head_end;
        let shrink = self.params.depenetration_speed_m_s * ctx.dt_s;
        let deforms = colliders.deforms();
        let swept = colliders.swept_l1_m();
        for i in 0..s.x.len() {
            if s.pinned[i] {
                continue;
            }
            depth[i] = (depth[i] - shrink).max(0.0);
            let p_local = to_local.apply(&s.x[i]);
            let query = if let Some(c) = cache.as_deref_mut().map(|c| &mut c[i]) {
                let moved = p_local - c.at;
                let surface = if deforms {
                    (swept - c.swept_l1_m).abs()
                } else {
                    0.0
                };
                let moved = moved.x.abs() + moved.y.abs() + moved.z.abs() + surface;
                if moved < c.l1_m {
                    // Certainly out of contact: what the query would give.
                    depth[i] = 0.0;
                    continue;
                }
                let (q, clearance, outside_l1_m) = if deforms {
                    let outside = moved < c.outside_l1_m;
                    let (q, c, o) = colliders.contact_outside(&p_local, self.params.thickness_m, outside);
                    (q.map(|q| (q.distance, q.normal, q.velocity)), c, o)
                } else {
                    let (q, c) = self.query(colliders, false, &p_local, true);
                    (q, c, 0.0)
                };
                *c = Clearance {
                    at: p_local,
                    l1_m: clearance,
                    swept_l1_m: swept,
                    outside_l1_m,
                };
                q
            } else {
                self.query(colliders, deforms, &p_local, false).0
            };
            // No collider within the band, or one at least `thickness_m` away
            // (then the penetration below is not positive): no contact.
            let Some((d, n_local, v_surface)) = query else {
                depth[i] = 0.0;
                continue;
            };
            let penetration = self.params.thickness_m.min(reach_m[i]) - d;
            if penetration <= 0.0 {
                depth[i] = 0.0;
                continue;
            }
            counts.contacts += 1;
            let n = head_end.apply_vector(&n_local);
            let push = penetration - depth[i];
            if push > 0.0 {
                s.x[i] += n * push;
            }
            let left = penetration - push.max(0.0);
            depth[i] = depth[i].min(left);
            if depth[i] > 0.0 {
                counts.depenetrating += 1;
            }
            counts.max_penetration_m = counts.max_penetration_m.max(left.max(0.0));
            // Collider velocity at the contact point: the deforming surface's
            // own, or the rigid head motion's over the step.
            let v_collider = match v_surface {
                Some(v) => v,
                None => (head_end.apply(&p_local) - head_start.apply(&p_local)) / ctx.dt_s,
            };
            let v_rel = s.v[i] - v_collider;
            let vn = v_rel.dot(&n);
            if vn >= 0.0 {
                continue;
            }
            let dvn = -vn;
            let vt = v_rel - n * vn;
            let vt_len = vt.norm();
            let vt_new = if vt_len <= self.params.friction_static * dvn {
                vt * 0.0
            } else {
                vt * (1.0 - self.params.friction_kinetic * dvn / vt_len).max(0.0)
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

impl Collisions {
    /// The deepest contact at `p_local` (distance, normal, the surface
    /// velocity of a deforming collider) and, when `clearance`, the
    /// clearance. Rigid sets take the queries they always took.
    #[inline]
    fn query(
        &self,
        colliders: &ColliderSet,
        deforms: bool,
        p_local: &V3,
        clearance: bool,
    ) -> (Option<(f64, V3, Option<V3>)>, f64) {
        let band = self.params.thickness_m;
        if deforms {
            let (q, c) = colliders.contact_with_clearance(p_local, band);
            return (q.map(|q| (q.distance, q.normal, q.velocity)), c);
        }
        let (q, c) = if clearance {
            colliders.query_with_clearance(p_local, band)
        } else {
            (colliders.query(p_local, band), 0.0)
        };
        (q.map(|(d, n)| (d, n, None)), c)
    }
}

fn lock(m: &Mutex<ChunkContacts>) -> std::sync::MutexGuard<'_, ChunkContacts> {
    // A panic in another worker already fails the step; the state is plain data.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Effect for Collisions {
    fn name(&self) -> &'static str {
        CollisionsParams::KIND
    }

    fn phase(&self) -> Phase {
        Phase::Projection
    }

    fn project_chunk(&self, ctx: &StepContext<'_>, chunk: &mut ChunkProjection<'_>) -> ProjectionCounts {
        let mut counts = ProjectionCounts::default();
        let Some(colliders) = ctx.colliders else {
            return counts;
        };
        let index = self
            .chunk_start
            .partition_point(|&v| v < chunk.chunk.vertices.start);
        let mut state = lock(&self.chunks[index]);
        let ChunkContacts {
            allowed_depth,
            clearance,
        } = &mut *state;
        let base = chunk.chunk.vertices.start;
        chunk.for_each_strand(ctx.model, |s, local| {
            let reach = &self.reach_m[base + local.start..base + local.end];
            let cache = (!clearance.is_empty()).then(|| &mut clearance[local.clone()]);
            let c = self.project_strand(ctx, colliders, s, &mut allowed_depth[local], reach, cache);
            counts = counts.merge(c);
        });
        counts
    }

    fn place(&mut self, p: &PlacedStrands<'_>) {
        let thickness = self.params.thickness_m;
        let to_local = p.head.inverse();
        let (reach_m, pinned) = (&self.reach_m, &p.model.pinned);
        self.chunks
            .par_iter_mut()
            .zip(self.chunk_start.par_iter())
            .for_each(|(chunk, &start)| {
                let depth = &mut chunk
                    .get_mut()
                    .unwrap_or_else(PoisonError::into_inner)
                    .allowed_depth;
                for (k, a) in depth.iter_mut().enumerate() {
                    let i = start + k;
                    *a = 0.0;
                    if let Some(colliders) = p.colliders
                        && !pinned[i]
                        && let Some((d, _)) = colliders.query(&to_local.apply(&p.x[i]), thickness)
                    {
                        *a = (thickness.min(reach_m[i]) - d).max(0.0);
                    }
                }
            });
    }

    fn save_state(&self, state: &mut SimState) {
        for (chunk, &start) in self.chunks.iter().zip(&self.chunk_start) {
            let c = lock(chunk);
            state.allowed_depth[start..start + c.allowed_depth.len()].copy_from_slice(&c.allowed_depth);
        }
    }

    fn restore_state(&mut self, state: &SimState) {
        for (chunk, &start) in self.chunks.iter_mut().zip(&self.chunk_start) {
            let c = chunk.get_mut().unwrap_or_else(PoisonError::into_inner);
            let n = c.allowed_depth.len();
            c.allowed_depth
                .copy_from_slice(&state.allowed_depth[start..start + n]);
        }
    }

    fn set_caches(&mut self, on: bool) {
        for chunk in &mut self.chunks {
            let c = chunk.get_mut().unwrap_or_else(PoisonError::into_inner);
            c.clearance.clear();
            if on {
                c.clearance.resize(c.allowed_depth.len(), Clearance::default());
            }
        }
    }
}

/// Per-vertex reach: the largest collider distance a vertex can be held at
/// without stretching its strand, `min_k (d_k + s_ik)` over the strand's
/// kinematic vertices `k` (`d_k` their head-local collider distance, fixed
/// since both move with the head; `s_ik` the rest arc length between them;
/// the distance field is 1-Lipschitz). A contact shell thicker than this (a
/// 50 µm segment next to a root on the skin under a 0.5 mm shell) cannot be
/// reached: collisions push such a vertex only to its reach. One forward
/// and one backward sweep along each strand. Kinematic vertices and vertices of strands without one get
/// infinity; so do kinematic vertices farther than `band` from every collider.
fn contact_reach(model: &StrandModel, colliders: &ColliderSet, band: f64) -> Vec<f64> {
    let n = model.vertex_count();
    let distance = |i: usize| {
        colliders
            .query(&model.rest[i], band)
            .map_or(f64::INFINITY, |(d, _)| d)
    };
    let mut reach = vec![f64::INFINITY; n];
    let d: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            if model.pinned[i] {
                distance(i)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    for s in 0..model.strand_count() {
        let r = model.range(s);
        let mut cur = f64::INFINITY;
        for i in r.clone() {
            if model.pinned[i] {
                cur = d[i];
            } else if i > r.start {
                cur += model.rest_length[i - 1][0];
                reach[i] = cur;
            }
        }
        cur = f64::INFINITY;
        for i in r.clone().rev() {
            if model.pinned[i] {
                cur = d[i];
            } else {
                cur += model.rest_length[i][0];
                reach[i] = reach[i].min(cur);
            }
        }
    }
    reach
}
