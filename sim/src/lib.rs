//! What a run is, independent of how its components are hosted.
//!
//! - [`scenario`]: the scenario file (TOML), validated before anything starts;
//! - [`stages`]: each component wrapped as a function from its input samples to its output
//!   samples (no IPC), the single definition that both the in-process runner and the processes
//!   of the co-simulation execute;
//! - [`gate`]: the check of every command and the supervisor's fallback controller;
//! - [`arbiter`]: what the plant applies each step (a command or the supervisor's decision);
//! - [`lockstep`]: the in-process runner of the lockstep schedule;
//! - [`metrics`]: ISE, ITSE, IAE, ITAE and the run summary;
//! - [`startup`]: where the time to a run's first step goes;
//! - [`obstacles`]: the nearest obstacles as half-planes on the reference's flat output;
//! - [`plan_handover`]: the supervisor's plan handed to the planner process.

pub mod arbiter;
pub mod controller_section;
pub mod decision;
pub mod faults;
pub mod fmu_controller;
pub mod gate;
pub mod lockstep;
pub mod metrics;
pub mod obstacles;
pub mod plan_handover;
pub mod reference;
pub mod scenario;
pub mod stages;
pub mod startup;

pub use samples::InstanceId;
pub use scenario::{Scenario, ScenarioError};
