//! The `ballbot` supervisor and command line: process launch, the lockstep clock, deadlines,
//! hot-swap, faults, and the commands that run scenarios, compare, sweep and replay them. The
//! run log is crate `recording`, the viewer crate `viz`, the comparison report crate `report`.

pub use bus::affinity;
pub mod actuation;
pub mod catch_up;
pub mod commands;
pub mod cosim;
pub mod roles;
