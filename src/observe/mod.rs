//! Observation: everything computed from the event stream.
//!
//! - [`live`] (re-exported here): the live quantities of a run, as a [`Sink`](crate::Sink):
//!   pressures, wall collision rates, temperature, energy bookkeeping;
//! - [`cycle`] (re-exported from [`crate::record::cycle`], where the `/stats` format lives):
//!   per-cycle accumulators ([`CycleStats`]) and the record of a closed cycle
//!   ([`CycleRecord`], the `/stats` message of a recording);
//! - [`profiles`]: kinetic energy against phase and height, and its hydrodynamic/thermal split,
//!   from the exact state at chosen instants of a recording;
//! - [`fit`]: power laws across recordings (the paper's exponents);
//! - [`impacts`]: histograms of the impact speeds on the lid, the piston and between disks.

pub use crate::record::cycle;
pub mod episodes;
pub mod fit;
pub mod impacts;
pub mod live;
pub mod profiles;
pub mod stats;
pub mod table;

pub use cycle::{CycleRecord, CycleStats};
pub use live::*;
