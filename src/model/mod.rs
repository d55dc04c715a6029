//! The physics model: what a scene is and the laws the engine and every replay obey.
//!
//! - [`scene`]: the TOML scene, validated into a typed [`Scene`](scene::Scene);
//! - [`drive`]: the two-parabola piston waveform;
//! - [`restitution`]: restitution laws r(v);
//! - [`state`]: particle state with local times and the one flight law;
//! - [`event`]: the public event stream ([`Collision`](event::Collision), [`Sample`](event::Sample));
//! - [`resolve`]: the collision rules, shared by the engine and the replay of a recording.

pub mod drive;
pub mod event;
pub mod resolve;
pub mod restitution;
pub mod scene;
pub mod state;
