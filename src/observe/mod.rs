//! Observation: everything computed from the event stream.
//!
//! - [`live`] (re-exported here): the live quantities of a run, as a [`Sink`](crate::Sink):
//!   pressures, wall collision rates, temperature, energy bookkeeping, per-cycle records;
//! - [`profiles`]: kinetic energy against phase and height, and its hydrodynamic/thermal split,
//!   from the exact state at chosen instants of a recording;
//! - [`fit`]: power laws across recordings (the paper's exponents).

pub mod fit;
pub mod live;
pub mod profiles;
pub mod table;

pub use live::*;
