//! The four component roles of a run and the law names of the scenario files.

use anyhow::{Context, Result};
use controller::Law;

/// The four component roles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// The plant: integrates the 3D model.
    Plant,
    /// The estimator: ESO per plane and the yaw Kalman filter.
    Estimator,
    /// The planner: plans at start-up, then publishes the reference of each step.
    Planner,
    /// A controller instance.
    Controller,
}

impl Role {
    /// The bus role name of the process.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Estimator => "estimator",
            Role::Planner => "planner",
            Role::Controller => "controller",
        }
    }

    /// Parses a bus role name.
    pub fn from_name(name: &str) -> Option<Role> {
        [Role::Plant, Role::Estimator, Role::Planner, Role::Controller]
            .into_iter()
            .find(|r| r.name() == name)
    }
}

/// Parses a law name as written in scenario files (`hsmc-eso`, `pd-eso`, `lqr-3d`).
pub fn parse_law(name: &str) -> Result<Law> {
    Law::from_name(name)
        .with_context(|| format!("unknown controller law `{name}` (hsmc-eso, pd-eso, lqr-3d)"))
}
