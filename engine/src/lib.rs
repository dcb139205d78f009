//! granalign's DEM engine: spheres and rigid clumps of overlapping spheres, Hertz-Mindlin type
//! contacts with viscous damping and Coulomb friction, velocity Verlet integration, periodic
//! boxes and rough walls.
//!
//! Module map (see ARCHITECTURE.md): `state` (structure-of-arrays), `domain` (box, minimum image),
//! `contact` (law parts and the force kernel), `neighbor` (cell and Verlet lists), `integrate`
//! (translation and rotation), `lanes` (f64 lanes for integrating several bodies at once), `wall`, `timestep`, `simulation` (state and assembly), `step`
//! (one time step), `observe` (orientation tensor and other observables), `order` (spatial storage order), `shape` (clump
//! templates and union mass properties).
pub mod contact;
pub mod domain;
pub mod integrate;
pub mod lanes;
pub mod neighbor;
pub mod observe;
pub mod order;
pub mod shape;
pub mod simulation;
pub mod state;
pub mod step;
pub mod team;
pub mod timestep;
pub mod wall;

pub use glam;
pub use simulation::{BodyShape, MemberSphere, Particle, Simulation};
