//! vibrobox: event-driven simulation of vibrated granular gases.
pub mod drive;
pub mod math;
pub mod restitution;
pub mod scene;
