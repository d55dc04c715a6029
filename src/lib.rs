//! # vibrobox
//!
//! Event-driven molecular dynamics of inelastic hard disks in a vibrated box (McNamara &
//! Falcon, *Simulations of dense granular gases without gravity with impact-velocity-dependent
//! restitution coefficient*), with observers that turn the event stream into the paper's
//! quantities.
//!
//! ## Units
//! SI throughout: metres, seconds, kilograms; energies in joules; pressures in N/m (force per
//! unit length of wall, since the system is 2-D); rates in 1/s.
//!
//! ## Shape
//! ```text
//! Scene ─► Engine::run ─► Collision / Sample ─► Sink (Observer, recorder, viewer, …)
//! ```
//! The engine does no I/O. Everything downstream of the event stream is shared by a live run
//! and a replay.

// `!(a < b)` is deliberate throughout: it is true for NaN, where `a >= b` is false, and the
// physics code relies on which way NaN goes (a rejected pair, a failed check).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod engine;
pub mod hash;
pub mod math;
pub mod model;
pub mod observe;
pub mod record;
pub mod sink;
pub mod study;

pub use engine::{Engine, EngineError, RunEnd};
pub use model::event::{Collision, CollisionKind, Sample};
pub use model::scene::{Scene, SceneError};
pub use sink::{Flow, Sink};
