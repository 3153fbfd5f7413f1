//! The `ballbot` command line: the subcommands that run, compare, sweep, plan, replay and
//! swap scenarios, each wiring the crates that do the work: `supervisor` (the multi-process
//! lockstep, processes, faults, swaps), `sim` (the in-process runner), `recording` (MCAP),
//! `viz` (Rerun) and `report` (tables, figures); and [`obstacle_push`], the push towards an
//! obstacle that `ballbot results` and the tests measure.

pub mod commands;
pub mod fmi_import;
pub mod obstacle_push;
