//! Where the controller's reference comes from: a planned trajectory, or the start pose held.

use crate::scenario::Scenario;
use crate::stages::StageError;
use controller::Reference;
use planner::{Plan, Trajectory, TrajectorySample};

/// The reference of a run.
#[derive(Clone, Debug)]
pub enum ReferenceSource {
    /// No planner: hold the initial pose (balancing in place).
    Hold([f64; 5]),
    /// A planned trajectory (it holds the goal after its end).
    Planned(Box<Plan>),
    /// A trajectory another process of the run planned and handed over
    /// ([`crate::plan_handover`]): the planner process's copy of the supervisor's plan.
    HandedOver(Box<Trajectory>),
}

impl ReferenceSource {
    /// Plans the scenario's reference (or holds the start pose when it has no `[planner]`).
    pub fn plan(scenario: &Scenario) -> Result<Self, StageError> {
        match &scenario.planner {
            None => {
                let mut q = scenario.plant.initial_q;
                q[2] = 0.0;
                q[3] = 0.0;
                Ok(Self::Hold(q))
            }
            Some(config) => planner::plan(config, &scenario.params, scenario.control_period_s)
                .map(|plan| Self::Planned(Box::new(plan)))
                .map_err(|e| StageError::Planner(e.to_string())),
        }
    }

    /// The plan with its details (tree, waypoints, certificate), if it was planned here.
    pub fn planned(&self) -> Option<&Plan> {
        match self {
            Self::Planned(plan) => Some(plan),
            Self::Hold(_) | Self::HandedOver(_) => None,
        }
    }

    /// The planned trajectory, if there is one.
    pub fn trajectory(&self) -> Option<&Trajectory> {
        match self {
            Self::Hold(_) => None,
            Self::Planned(plan) => Some(&plan.trajectory),
            Self::HandedOver(trajectory) => Some(trajectory),
        }
    }

    /// The reference at time `t`, in the model's coordinates (the controllers' reference).
    pub fn at(&self, t: f64) -> Reference {
        match self {
            Self::Hold(q) => Reference::rest_at(*q),
            Self::Planned(plan) => of_sample(&plan.trajectory.sample(t)),
            Self::HandedOver(trajectory) => of_sample(&trajectory.sample(t)),
        }
    }

    /// The final position the reference comes to rest at, `[x, y]`.
    pub fn goal(&self) -> [f64; 2] {
        let end_of = |trajectory: &Trajectory| {
            let end = trajectory.sample(f64::INFINITY);
            [end.x, end.y]
        };
        match self {
            Self::Hold(q) => [q[0], q[1]],
            Self::Planned(plan) => end_of(&plan.trajectory),
            Self::HandedOver(trajectory) => end_of(trajectory),
        }
    }
}

/// The controllers' reference of a planned sample (yaw held at zero).
pub fn of_sample(s: &TrajectorySample) -> Reference {
    Reference {
        q: [s.x, s.y, s.phi_x, s.phi_y, 0.0],
        dq: [s.vx, s.vy, s.dphi_x, s.dphi_y, 0.0],
        ddq: [s.ax, s.ay, s.ddphi_x, s.ddphi_y, 0.0],
        tau_ff: [s.tau_x, s.tau_y, 0.0],
        ..Reference::default()
    }
}
