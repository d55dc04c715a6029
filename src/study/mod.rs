//! Studies: the applications built on the library (model, engine, record, observe), as the
//! `vibrobox` command runs them. They are users of the public API, not part of the model:
//!
//! - [`sweep`]: grids of runs over scene keys, resumable and splittable;
//! - [`slurm`]: sweeps and the reproduction as Slurm job arrays, packed into balanced tasks;
//! - [`reproduce`]: the paper's protocol, its claims checked from recordings, figures, report;
//! - [`accuracy`]: speed against accuracy, where methods fail, the guard's defaults;
//! - [`bench`](mod@bench): standard benchmark workloads (timings live here, never in tests);
//! - [`figures`]: the figures `analyze --plots` and `reproduce` share, defined once;
//! - [`plot`]: SVG/PNG figures with the bundled font;
//! - [`simulate`](mod@simulate): one run of a scene, as `vibrobox simulate` and Python make it;
//! - [`verify`]: a recording run again with this build and compared, message for message;
//! - [`start`]: a run's starting configuration read from a CSV table or a recording;
//! - [`par`]: the one parallel map the studies and the CLI share;
//! - [`args`]: the scene and run arguments that `vibrobox` and `vibrobox-view` share.

pub mod accuracy;
pub mod args;
pub mod bench;
pub mod figures;
pub mod par;
pub mod peer;
pub mod plot;
pub mod reproduce;
pub mod simulate;
pub mod slurm;
pub mod start;
pub mod sweep;
pub mod verify;
