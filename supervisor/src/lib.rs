//! The `ballbot` supervisor: scenario files, process launch, the lockstep clock, deadlines,
//! hot-swap, faults, MCAP recording, Rerun visualisation, metrics and replay.

pub use bus::affinity;
pub mod catch_up;
pub mod commands;
pub mod cosim;
pub mod recording;
pub mod report;
pub mod roles;
pub mod viz;
