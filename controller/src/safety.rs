//! The tilt safety filter as one component: a command in, the safe command out, for any law
//! (the built-in ones, and through `[safety] filter`, a user's controller).

use crate::ControlError;
use crate::config::{ControllerConfig, EcbfConfig};
use crate::ecbf::{BarrierRow, Ecbf};
use crate::io::{Estimate, flags};
use crate::qp::{FilterOutcome, SafetyFilter};
use crate::torque::TorqueMap;
use model::Params;

/// The barrier's rows and the QP that projects a command onto them.
#[derive(Clone, Debug)]
pub struct TiltFilter {
    ecbf: Ecbf,
    qp: SafetyFilter,
    rows: Vec<BarrierRow>,
}

/// A command after the run's `[safety]` filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeCommand {
    /// The virtual torques to send \[N m\].
    pub tau_v: [f64; 3],
    /// Their wheel torques `Omega tau_v` (Eq. 13) \[N m\].
    pub tau: [f64; 3],
    /// [`flags::SAFETY_FILTERED`] when the filter changed the command, [`flags::QP_FALLBACK`]
    /// when its QP was infeasible (the command is then passed on as it was).
    pub flags: u64,
}

/// What the filter made of a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// The safe virtual torques (before the torque map's saturation).
    pub tau_v: [f64; 3],
    /// [`flags::QP_ACTIVE`] and [`flags::QP_FALLBACK`] as they apply.
    pub flags: u64,
}

impl TiltFilter {
    /// The filter of the cone `theta_max` with `config` for the robot `params` and the torque
    /// map `torque` (validated by the caller).
    pub fn new(
        params: &Params,
        theta_max: f64,
        config: &EcbfConfig,
        torque: &TorqueMap,
    ) -> Result<Self, ControlError> {
        let ecbf = Ecbf::new(params, theta_max, config, torque)?;
        let rows = vec![BarrierRow::default(); ecbf.row_count()];
        let qp = SafetyFilter::new(*torque, config.relaxation_weight, rows.len())?;
        Ok(Self { ecbf, qp, rows })
    }

    /// The filter of the run's `[safety]` table for a controller configured as `config` (its
    /// `theta_max`, `tau_max` and `[controller.ecbf]`).
    pub fn of_run(params: &Params, config: &ControllerConfig) -> Result<Self, ControlError> {
        let torque = TorqueMap::new(params, config.tau_max);
        Self::new(params, config.theta_max, &config.ecbf, &torque)
    }

    /// The run's `[safety]` filter applied to a controller's command `tau_v` at the estimate
    /// the command was computed from.
    pub fn filter_command(&mut self, est: &Estimate, tau_v: &[f64; 3]) -> SafeCommand {
        let projected = self.project(est, tau_v);
        let mut bits = projected.flags & flags::QP_FALLBACK;
        if projected.flags & flags::QP_ACTIVE != 0 {
            bits |= flags::SAFETY_FILTERED;
        }
        let tau = self.qp.torque().wheel(&projected.tau_v).into();
        SafeCommand { tau_v: projected.tau_v, tau, flags: bits }
    }

    /// The safe command closest to `nominal` at the estimate `est`.
    pub fn project(&mut self, est: &Estimate, nominal: &[f64; 3]) -> Projected {
        self.ecbf.rows(est, nominal, &mut self.rows);
        let filtered = self.qp.filter(nominal, &self.rows);
        let mut bits = 0;
        if matches!(filtered.outcome, FilterOutcome::Solved { .. }) {
            bits |= flags::QP_ACTIVE;
        }
        if filtered.gave_up() {
            bits |= flags::QP_FALLBACK;
        }
        Projected { tau_v: filtered.tau_v, flags: bits }
    }
}
