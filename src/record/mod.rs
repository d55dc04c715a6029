//! MCAP recordings: every collision in columnar batches, every sample as a snapshot, per-cycle
//! statistics as JSON, and the provenance to rerun it. See `schemas/` for the layouts.

pub mod schema;
