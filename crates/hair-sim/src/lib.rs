//! # hair-sim: keyhair dynamics
//!
//! Keyhairs (guide strands) as point masses joined by springs (Petrovic,
//! Henne and Anderson, section 5), stepped implicitly, colliding with the
//! head, driven by a scene.
//!
//! **Strand model** ([`StrandModel`]): edge `(i, i+1)`, bending `(i, i+2)` and
//! torsion `(i, i+3)` springs with rest lengths from the rest pose (Selle,
//! Lentine and Fedkiw 2008), stiffness `k = S / L` per spring so the response
//! does not depend on the sampling; damping along each spring; vertex masses
//! from density and thickness; the root and first segment kinematic,
//! following the head's keyframed rigid motion ([`HeadMotion`]).
//!
//! **Backward Euler** (Baraff and Witkin), one linearised solve per step:
//!
//! ```text
//! (M + h C + h² K) Δv = h (f(x, v) - h K v),   v⁺ = v + Δv,   x⁺ = x + h v⁺
//! K = -∂f/∂x (spring Hessians projected to PSD),  C = -∂f/∂v
//! ```
//!
//! solved per strand with a banded Cholesky (half-bandwidth 11; the default,
//! fastest) or as one faer sparse Cholesky with the symbolic factorisation
//! done once ([`SolverKind`]); explicit symplectic Euler is the baseline.
//! **Effects** ([`effects`]) are everything acting on the strands, one file
//! each: its parameters as a scene lists them ([`EffectParams`], looked up
//! by `kind` in [`effects::EFFECTS`]), their checks, what the step must
//! build for it ([`Needs`]) and the effect. Forces: gravity, springs, drag,
//! wind with seeded turbulence; projections: the strain limit and
//! **collisions** with spheres,
//! capsules and meshes (a signed distance field baked once with parry3d, or
//! exact parry queries) with static and kinetic friction, and gentle
//! push-out of vertices that start inside. **Deforming characters**
//! ([`deform`]): a mesh collider may deform over time (an animated mesh,
//! linear in time between its frames), queried exactly at each step with
//! friction relative to its surface velocity, and the strands' kinematic
//! vertices are then bound to a scalp surface they ride on instead of
//! following the rigid head. **Volumetric effects**
//! ([`volume`]; paper 5.1, 5.2): velocity smoothing (implicit drag toward
//! the momentum-conserving smoothed grid velocity, `f = m r (U - v)`) and
//! density targets (`F = m k (-dE/dP)`, `E = 1/2 sum (Ds - Dt)^2`, optional
//! coarse-to-fine), their grids splatted once per step only when listed;
//! the target points come from the caller ([`Simulation::set_density_target`]).
//! Every step is checked: a
//! non-finite state, a speed or a strain past the [`Limits`] aborts with a
//! [`SimError::BlowUp`] naming frame, step, strand and vertex.
//!
//! The state is `f64`; positions and velocities are also mirrored to `f32`
//! ([`hair_core::Vec3`]) for output. Results are bit-identical for any number
//! of rayon threads (strands are independent; reductions run in a fixed order).
//!
//! ```
//! use hair_sim::{Scene, Simulation};
//! let text = r#"
//!     frames = 2
//!     [groom.generator]          # hair-core's generator
//!     strand_count = 20
//!     vertices_per_strand = 8
//!     [[colliders]]
//!     kind = "sphere"
//!     center = [0.0, 0.0, 0.0]
//!     radius_m = 0.085
//! "#;
//! let scene = Scene::from_toml_str(text, "demo.toml").unwrap();
//! let groom = scene.generate_groom().unwrap().unwrap();
//! let mut sim = Simulation::new(&scene, &groom, &[]).unwrap();
//! let stats = sim.step_frame().unwrap();
//! assert_eq!(stats.steps, 8);
//! assert!(sim.positions().iter().all(|p| p.iter().all(|c| c.is_finite())));
//! ```

pub mod checkpoint;
pub mod collider;
pub mod deform;
pub mod effects;
mod error;
pub mod interpenetration;
mod model;
pub mod packed;
mod parry_glam;
pub mod scene;
mod simulation;
pub mod solver;
pub mod system;
mod transform;
pub mod volume;

pub use effects::{Effect, EffectParams, EffectSpec, Needs, StepNeeds};
pub use error::{BlowUpQuantity, SceneError, SimError};
pub use model::{MAX_SPRING_REACH, StrandModel, StrandParams};
pub use scene::{Limits, Scene};
pub use simulation::{FrameStats, SimState, Simulation, Stage, StageTimes};
pub use solver::SolverKind;
pub use transform::{HeadMotion, Keyframe, RigidTransform, V3};
