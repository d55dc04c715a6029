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

pub mod analyze;
pub mod bench;
pub mod drive;
pub mod engine;
pub mod event;
pub mod fit;
pub mod math;
pub mod observe;
pub mod plot;
pub mod record;
pub mod reproduce;
pub mod resolve;
pub mod restitution;
pub mod scene;
pub mod sink;
pub mod state;
pub mod sweep;

pub use engine::{Engine, EngineError, RunEnd};
pub use event::{Collision, CollisionKind, Sample};
pub use scene::{Scene, SceneError};
pub use sink::{Flow, Sink};
