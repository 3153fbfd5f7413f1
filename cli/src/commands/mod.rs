//! The subcommands of the `ballbot` CLI, one module each.

pub mod compare;
pub mod model;
pub mod plan;
pub mod replay;
pub mod results;
pub mod run;
pub mod swap;
pub mod sweep;
