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
//!
//! ## Layers, top-down
//! - [`model`]: the physics: scene, drive, restitution laws, state, events, collision rules;
//! - [`engine`]: the event-driven core (no I/O), producing the event stream into a [`Sink`];
//! - [`record`]: MCAP recordings: the writer (a sink), the reader and the replay;
//! - [`observe`]: what is computed from the stream: live observables, profiles, fits;
//! - [`study`]: the applications built on the four above (sweep, reproduce, bench, figures),
//!   as the `vibrobox` command runs them. They are users of the library's API, not part of
//!   the model, and may change with the command line.
//!
//! [`math`], [`hash`] and [`sink`] are the small shared pieces.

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

/// An error and its sources, joined by ": ", leaving out a source whose text the message
/// already holds (a typed error often names its source in its own message; an
/// `anyhow` context never does). What the command lines print after `error: `.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut next = e.source();
    while let Some(c) = next {
        let t = c.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        next = c.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use crate::error_chain;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Names(#[source] std::io::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Hides(#[source] std::io::Error);

    #[test]
    fn a_source_is_printed_once() {
        let io = || std::io::Error::other("disk full");
        assert_eq!(error_chain(&Names(io())), "outer: disk full");
        assert_eq!(error_chain(&Hides(io())), "outer: disk full");
    }
}
