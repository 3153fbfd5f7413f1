//! The subcommands of the `ballbot` CLI, one module each.

pub mod model;
