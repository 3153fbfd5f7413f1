//! Where the time from `ballbot run` to the run's first step goes (`summary.json`'s
//! `startup_s` and its parts under `startup`): the command's own start, planning the
//! reference, opening the recording and the viewer, starting the components and waiting for
//! them to join.

use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The start-up of a run in contiguous parts \[s\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Startup {
    /// From the command's start to planning: arguments, loading the scenario.
    pub launch_s: f64,
    /// Planning the reference (RRT*, Algorithm 1 or 2).
    pub planning_s: f64,
    /// Opening the MCAP recording and the Rerun viewer.
    pub outputs_s: f64,
    /// Starting the components: the shared-memory bus and the processes (multi-process), or
    /// building the plant, estimator and controller (in process).
    pub spawn_s: f64,
    /// From the components' start until every one has joined and the first step begins
    /// (multi-process; in process nothing joins).
    pub joins_s: f64,
}

/// `summary.json`'s start-up keys: the total `startup_s` and its parts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StartupReport {
    /// From the command's start to the first step: the sum of the parts \[s\].
    pub startup_s: f64,
    /// The parts.
    pub startup: Startup,
}

impl Startup {
    /// The runner's share: started at `entered`, components started at `spawned`, first step at
    /// `first_step` (the command's share is added by [`Startup::plus`]).
    pub fn of_runner(entered: Instant, spawned: Instant, first_step: Instant) -> Self {
        Self {
            spawn_s: spawned.duration_since(entered).as_secs_f64(),
            joins_s: first_step.duration_since(spawned).as_secs_f64(),
            ..Self::default()
        }
    }

    /// The parts of this share and `other`'s added (each part measured by one of the two, the
    /// command or the runner).
    pub fn plus(self, other: Self) -> Self {
        Self {
            launch_s: self.launch_s + other.launch_s,
            planning_s: self.planning_s + other.planning_s,
            outputs_s: self.outputs_s + other.outputs_s,
            spawn_s: self.spawn_s + other.spawn_s,
            joins_s: self.joins_s + other.joins_s,
        }
    }

    /// The parts with their sum.
    pub fn report(self) -> StartupReport {
        let startup_s =
            self.launch_s + self.planning_s + self.outputs_s + self.spawn_s + self.joins_s;
        StartupReport { startup_s, startup: self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn the_parts_add_up_to_the_start_up() {
        let entered = Instant::now();
        let spawned = entered + Duration::from_millis(30);
        let first = spawned + Duration::from_millis(50);
        let runner = Startup::of_runner(entered, spawned, first);
        assert!((runner.spawn_s - 0.030).abs() < 1e-9 && (runner.joins_s - 0.050).abs() < 1e-9);
        let command =
            Startup { launch_s: 0.002, planning_s: 0.020, outputs_s: 0.005, ..Startup::default() };
        let all = runner.plus(command).report();
        assert!((all.startup_s - 0.107).abs() < 1e-9, "{all:?}");
        assert_eq!((all.startup.spawn_s, all.startup.planning_s), (runner.spawn_s, 0.020));
    }
}
