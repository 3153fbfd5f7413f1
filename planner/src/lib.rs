//! Certified time-optimal flat trajectories for the ballbot (paper Section 3.5, Eq. 82-94;
//! Algorithms 1 and 2), with obstacles, RRT* and a joint corridor trajectory.
//!
//! Entry point: [`plan()`] turns a [`PlannerConfig`] (a scenario's `[planner]` table) into a
//! [`Plan`]: a dense [`Trajectory`] sampled with [`Trajectory::sample`], its arrival time and a
//! [`Certificate`] that no trajectory on the same grid (and, with obstacles, in the same
//! corridor) arrives `tolerance` sooner. [`plot::write_svg`] draws a plan.

pub mod algorithm2;
mod assembly;
pub mod config;
pub mod corridor;
pub mod flat_chain;
pub mod geometry;
pub mod lp;
pub mod movers;
pub mod plan;
pub mod plot;
pub mod point_grid;
pub mod replan;
pub mod reroute;
pub mod rrt;
pub mod search;
pub mod sides;
pub mod trajectory;

pub use config::{ConfigError, MapBounds, ObstacleSpec, PlanMode, PlannerConfig, RrtConfig};
pub use plan::{Candidate, Plan, PlanError, PlanSummary, plan};
pub use search::Certificate;
pub use trajectory::{Trajectory, TrajectorySample};
