//! # drape-sim: mass-spring cloth physics
//!
//! Particles joined by spring-dampers (structural, shear, bending) with triangles for
//! aerodynamic drag and shading, under gravity, wind and air damping, colliding with a ground
//! plane and a sphere, advanced by one of five integrators behind one trait.
//!
//! **Units and axes**: SI throughout (kg, m, s, N); y is up; gravity defaults to
//! (0, −9.81, 0) m/s². State is `f32`; reductions and solver scalars use `f64`.
//!
//! **Data layout** (after NVIDIA Warp/Newton): [`Model`] holds what does not change while
//! stepping (masses, connectivity, materials, environment), [`State`] what a step changes
//! (positions, velocities as struct-of-arrays), [`Control`] what the user steers (wind, pin
//! targets, the grab). Springs and triangles refer to particles by index. Forces are computed
//! per element and gathered per particle, so no step allocates or adds into shared sums with
//! atomics, and results are bit-identical whatever the thread count. (The phase scheduler in
//! [`parallel`] does use atomics, for its tickets and stamps: which part runs when, never what
//! it computes.)
//!
//! **Reading the code**: the loop every integrator follows — compute forces, integrate,
//! collide, apply constraints — is written plainly once per method in [`mod@reference`]; the
//! fast paths in [`integrators`] are tested against it.
//!
//! ```
//! use drape_sim::{GridSpec, IntegratorKind, PinSpec, Simulation};
//! let cloth = GridSpec::default().build().unwrap();
//! let mut sim = Simulation::new(cloth, &PinSpec::UpperEdge, glam::Vec3::ZERO, IntegratorKind::BackwardEuler).unwrap();
//! for _ in 0..10 {
//!     sim.step(1.0 / 240.0).unwrap();
//! }
//! assert!(sim.diagnostics().max_stretch < 0.1);
//! ```

pub mod accuracy;
pub mod alloc_count;
pub mod build;
pub mod ccd;
pub mod colliders;
pub mod colouring;
pub mod contact;
mod contact_planes;
pub mod contact_step;
pub mod control;
pub mod diagnostics;
pub mod environment;
pub mod error;
pub mod fabric;
pub mod forces;
pub mod grid_families;
pub mod incidence;
pub mod integrators;
pub mod model;
pub mod normals;
pub mod parallel;
pub mod pick;
pub mod reference;
pub mod safety;
pub mod self_collision;
pub mod sharp_contact;
pub mod simd;
pub mod simulation;
pub mod soa;
pub mod solver;
pub mod spring;
pub mod state;
pub mod tethers;

pub use build::{Blueprint, BuildError, GridSpec, MeshSpec, PinSpec, Plane, RopeSpec};
pub use colliders::{Collider, ColliderShape, MeshCollider, MeshError};
pub use control::{Control, Grab, Pin, Wind};
pub use diagnostics::Diagnostics;
pub use environment::{Air, Collision, ContactMaterial, DEFAULT_THICKNESS, Environment, Ground, Sphere};
pub use error::SimError;
pub use fabric::{FABRICS, Fabric};
pub use glam;
pub use integrators::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
pub use model::{Model, Topology};
pub use pick::{Pick, Ray};
pub use safety::{Fault, SafetyLimits};
pub use simulation::{GrabSettings, Simulation};
pub use spring::{Material, Materials, Spring, SpringKind};
pub use state::State;
