//! The stepper: owns the state, builds what the effects need, runs the
//! solver and the projection effects, checks for blow-ups and reports stats.

mod state;
mod stats;
mod step;

pub use state::SimState;
pub use stats::{FrameStats, Stage, StageTimes};

use hair_core::{AnimatedMesh, Groom, TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::collider::{ColliderSet, ColliderShape};
use crate::deform::{DeformingCollider, DeformingState, ScalpBinding};
use crate::effects::{Effect, EffectSetup, Needs, PlacedStrands, StepNeeds};
use crate::scene::{ColliderSpec, EventSpec, Limits, Scene};
use crate::solver::{Chunk, Solver, SolverKind, chunks, make_solver};
use crate::transform::{HeadMotion, RigidTransform, V3};
use crate::volume::{GridCounters, Volume};
use crate::{SimError, StrandModel};

/// A running simulation. State is kept in `f64` (the solve needs it: a
/// stiff `h² K` next to a tiny mass loses everything in `f32`); positions
/// and velocities are mirrored to `f32` after every frame for output.
#[derive(Debug)]
pub struct Simulation {
    model: StrandModel,
    effects: Vec<Box<dyn Effect>>,
    colliders: Option<ColliderSet>,
    solver: Box<dyn Solver>,
    motion: HeadMotion,
    head_offset: RigidTransform,
    chunks: Vec<Chunk>,
    x: Vec<V3>,
    v: Vec<V3>,
    x32: Vec<Vec3>,
    v32: Vec<Vec3>,
    /// The rollback point of the frame being stepped (kept for its buffers).
    backup: SimState,
    kinematic_target: Vec<V3>,
    frame_dt_s: f64,
    /// `[solver] energy_guard`.
    energy_guard: bool,
    substeps: u32,
    frame: u64,
    time_s: f64,
    limits: Limits,
    needs: StepNeeds,
    events: Vec<EventSpec>,
    volume: Option<Volume>,
    /// The deforming scalp and the roots bound to it (a deforming
    /// character); `None`: the kinematic vertices follow the rigid head.
    scalp: Option<(DeformingState, ScalpBinding)>,
}

impl Simulation {
    /// Builds a simulation from a validated scene, the loaded groom, and one
    /// mesh per mesh collider of the scene (in [`Scene::mesh_paths`] order).
    pub fn new(scene: &Scene, groom: &Groom, meshes: &[TriangleMesh]) -> Result<Self, SimError> {
        Self::with_animated(scene, groom, meshes, &[])
    }

    /// [`Simulation::new`] for a scene with a deforming character: `meshes`
    /// are the rigid mesh colliders ([`Scene::mesh_paths`]), `animated` the
    /// animated meshes in [`Scene::animated_mesh_sources`] order. The roots
    /// are bound to the scalp at time 0.
    pub fn with_animated(
        scene: &Scene,
        groom: &Groom,
        meshes: &[TriangleMesh],
        animated: &[AnimatedMesh],
    ) -> Result<Self, SimError> {
        scene.validate()?;
        let sources = scene.animated_mesh_sources();
        if animated.len() != sources.len() {
            return Err(SimError::Parameter {
                key: "colliders".into(),
                reason: format!(
                    "the scene names {} animated mesh(es) but {} were supplied",
                    sources.len(),
                    animated.len()
                ),
            });
        }
        let model = StrandModel::new(groom, &scene.strand_params())?;
        let effect_needs: Vec<Needs> = scene.effects.iter().map(|e| e.needs()).collect();
        let needs = StepNeeds::of(&effect_needs);
        // Grids only when an effect needs them.
        let grid_uses: Vec<_> = effect_needs.iter().filter_map(|n| n.grid).collect();
        let volume = if grid_uses.is_empty() {
            None
        } else {
            Volume::new(&grid_uses)?
        };
        let colliders = if needs.collider_sdf {
            Some(build_colliders(&scene.colliders, meshes, animated)?)
        } else {
            check_mesh_count(&scene.colliders, meshes)?;
            None
        };
        let scalp = bind_scalp(scene, &model, animated)?;
        let solver = make_solver(scene.solver.kind(), &model)?;
        let chunks = chunks(&model.offsets);
        let setup = EffectSetup {
            model: &model,
            colliders: colliders.as_ref(),
            chunks: &chunks,
        };
        let effects = scene
            .effects
            .iter()
            .map(|e| e.build(&setup))
            .collect::<Result<Vec<_>, _>>()?;
        let n = model.vertex_count();
        let mut sim = Self {
            model,
            effects,
            colliders,
            solver,
            motion: scene.head_motion(),
            head_offset: RigidTransform::IDENTITY,
            chunks,
            x: vec![V3::zeros(); n],
            v: vec![V3::zeros(); n],
            x32: vec![Vec3::zeros(); n],
            v32: vec![Vec3::zeros(); n],
            backup: SimState::default(),
            kinematic_target: vec![V3::zeros(); n],
            frame_dt_s: scene.solver.dt_s,
            substeps: scene.solver.substeps,
            energy_guard: scene.solver.energy_guard,
            frame: 0,
            time_s: 0.0,
            limits: scene.limits,
            needs,
            events: scene.events.clone(),
            volume,
            scalp,
        };
        sim.reset();
        if let Some(v) = sim.volume.as_mut() {
            v.check_fits(&sim.x)?;
        }
        Ok(sim)
    }

    /// The head transform at time `t` (keyframes, then the teleport offset).
    pub fn head_at(&self, time_s: f64) -> RigidTransform {
        self.head_offset.compose(&self.motion.at(time_s))
    }

    /// Positions after the last frame, `f32`, strand after strand.
    pub fn positions(&self) -> &[Vec3] {
        &self.x32
    }

    /// Velocities after the last frame, `f32`.
    pub fn velocities(&self) -> &[Vec3] {
        &self.v32
    }

    /// Positions in full precision.
    pub fn positions_f64(&self) -> &[V3] {
        &self.x
    }

    /// Velocities in full precision.
    pub fn velocities_f64(&self) -> &[V3] {
        &self.v
    }

    /// The strand model (masses, rest lengths, kinematic flags).
    pub fn model(&self) -> &StrandModel {
        &self.model
    }

    /// Frames completed.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Step length, seconds.
    pub fn step_s(&self) -> f64 {
        self.frame_dt_s / f64::from(self.substeps)
    }

    /// The solver in use.
    pub fn solver_kind(&self) -> SolverKind {
        self.solver.kind()
    }

    /// Names of the effects, in scene order.
    pub fn effect_names(&self) -> Vec<&'static str> {
        self.effects.iter().map(|e| e.name()).collect()
    }

    /// What the effects asked the stepper to build.
    pub fn needs(&self) -> StepNeeds {
        self.needs
    }

    /// Whether the collider set was built.
    pub fn has_colliders(&self) -> bool {
        self.colliders.is_some()
    }

    /// Turns the effects' caches (the collisions' per-vertex clearances,
    /// [`crate::effects::Clearance`]) on (the default) or off. Results are
    /// the same either way, bit for bit; off, every free vertex is queried
    /// against the colliders every step (for tests and timings).
    pub fn set_contact_cache(&mut self, on: bool) {
        for e in &mut self.effects {
            e.set_caches(on);
        }
    }

    /// The colliders, when built.
    pub fn colliders(&self) -> Option<&ColliderSet> {
        self.colliders.as_ref()
    }

    /// Sets the target point set of the scene's `density_target` effect
    /// (world coordinates, metres): the vertices of another groom, or the
    /// positions of frame N of an earlier run. The scene only names the
    /// source; the caller loads it (hair-io) and hands the points here before
    /// the first step. Errors when the scene has no density target or a
    /// point is not finite.
    pub fn set_density_target(&mut self, points: &[Vec3]) -> Result<(), SimError> {
        match self.volume.as_mut() {
            Some(v) => v.set_target(points),
            None => Err(SimError::Parameter {
                key: "effects".into(),
                reason: "the scene lists no `density_target` effect".into(),
            }),
        }
    }

    /// Whether the scene has a density target (whose points the caller must set).
    pub fn has_density_target(&self) -> bool {
        self.volume.as_ref().is_some_and(Volume::has_target)
    }

    /// `E` of the current positions on the finest target grid (`None`
    /// without a density target or before the target is set).
    pub fn density_target_energy(&mut self) -> Result<Option<f64>, SimError> {
        match self.volume.as_mut() {
            Some(v) => v.finest_energy(&self.x),
            None => Ok(None),
        }
    }

    /// How often grids were built so far (all zero when no effect uses a grid).
    pub fn grid_counters(&self) -> GridCounters {
        self.volume.as_ref().map(Volume::counters).unwrap_or_default()
    }

    /// Moves the head to `head` at once. Every strand keeps its shape relative
    /// to the head, velocities are zeroed (no bounce), and the keyframed
    /// motion continues relative to the new pose.
    pub fn teleport(&mut self, head: RigidTransform) {
        let keys = self.motion.at(self.time_s);
        let map = head.compose(&self.head_at(self.time_s).inverse());
        self.head_offset = head.compose(&keys.inverse());
        self.x.par_iter_mut().for_each(|x| *x = map.apply(x));
        self.v.fill(V3::zeros());
        self.mirror();
    }

    /// Puts every strand back in its rest shape on the head (at its current
    /// pose), at rest. Time and the frame count go on.
    pub fn reset(&mut self) {
        let head = self.head_at(self.time_s);
        let rest = &self.model.rest;
        self.x
            .par_iter_mut()
            .zip(rest.par_iter())
            .for_each(|(x, r)| *x = head.apply(r));
        self.v.fill(V3::zeros());
        let placed = PlacedStrands {
            model: &self.model,
            colliders: self.colliders.as_ref(),
            head,
            x: &self.x,
        };
        for e in &mut self.effects {
            e.place(&placed);
        }
        self.mirror();
    }

    fn mirror(&mut self) {
        let (x, v) = (&self.x, &self.v);
        self.x32
            .par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(o, p)| *o = p.cast());
        self.v32
            .par_iter_mut()
            .zip(v.par_iter())
            .for_each(|(o, p)| *o = p.cast());
    }
}

/// The scene's scalp and its roots' binding, for a deforming character:
/// the scene's `[scalp]`, else its first deforming collider.
fn bind_scalp(
    scene: &Scene,
    model: &StrandModel,
    animated: &[AnimatedMesh],
) -> Result<Option<(DeformingState, ScalpBinding)>, SimError> {
    let deforming = scene.deforming_colliders();
    let (mesh, tolerance, key) = match &scene.scalp {
        Some(s) => {
            let k = match s.collider {
                Some(c) => deforming.iter().position(|&d| d == c),
                None => Some(animated.len() - 1),
            };
            (k.and_then(|k| animated.get(k)), s.tolerance_m, "scalp")
        }
        None if !deforming.is_empty() => (animated.first(), 5e-3, "colliders"),
        None => return Ok(None),
    };
    let mesh = mesh.ok_or_else(|| SimError::Parameter {
        key: key.into(),
        reason: "no animated mesh was supplied for the scalp".into(),
    })?;
    let state = DeformingState::new(mesh.clone(), 0.0);
    let binding = ScalpBinding::bind(model, &state, tolerance).map_err(|reason| SimError::Parameter {
        key: format!("{key} (root binding)"),
        reason,
    })?;
    Ok(Some((state, binding)))
}

/// The scene's rigid mesh colliders must come with one loaded mesh each.
fn check_mesh_count(specs: &[ColliderSpec], meshes: &[TriangleMesh]) -> Result<(), SimError> {
    let expected = specs
        .iter()
        .filter(|c| matches!(c, ColliderSpec::Mesh { animation: None, .. }))
        .count();
    if meshes.len() == expected {
        Ok(())
    } else {
        Err(SimError::MeshCount {
            expected,
            got: meshes.len(),
        })
    }
}

/// The collider set of the scene, the mesh colliders taking `meshes` in order.
fn build_colliders(
    specs: &[ColliderSpec],
    meshes: &[TriangleMesh],
    animated: &[AnimatedMesh],
) -> Result<ColliderSet, SimError> {
    check_mesh_count(specs, meshes)?;
    let mut mesh_iter = meshes.iter();
    let mut animated_iter = animated.iter();
    let mut shapes = Vec::with_capacity(specs.len());
    for (i, c) in specs.iter().enumerate() {
        shapes.push(match c {
            ColliderSpec::Sphere { center, radius_m } => ColliderShape::Sphere {
                center: V3::from(*center),
                radius: *radius_m,
            },
            ColliderSpec::Capsule { a, b, radius_m } => ColliderShape::Capsule {
                a: V3::from(*a),
                b: V3::from(*b),
                radius: *radius_m,
            },
            ColliderSpec::Mesh {
                animation: Some(_), ..
            } => {
                let mesh = animated_iter.next().ok_or_else(|| SimError::Collider {
                    collider: i,
                    reason: "no animated mesh was supplied".into(),
                })?;
                let c = DeformingCollider::new(mesh.clone(), 0.0)
                    .map_err(|reason| SimError::Collider { collider: i, reason })?;
                ColliderShape::Deforming(Box::new(c))
            }
            ColliderSpec::Mesh {
                sdf_resolution,
                exact,
                ..
            } => {
                let mesh = mesh_iter.next().ok_or(SimError::MeshCount {
                    expected: i + 1,
                    got: meshes.len(),
                })?;
                ColliderShape::mesh(mesh, *sdf_resolution, *exact)
                    .map_err(|reason| SimError::Collider { collider: i, reason })?
            }
        });
    }
    Ok(ColliderSet { shapes })
}
