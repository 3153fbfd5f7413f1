//! The tilt safety filter as one component: a command in, the safe command out, for any law
//! (the built-in ones, and through `[safety] filter`, a user's controller); with
//! `filter = "tilt+obstacles"` the obstacle rows of [`crate::ecbf::obstacle`] join the tilt
//! rows in the same QP.

use crate::ControlError;
use crate::config::{ControllerConfig, EcbfConfig, SafetyConfig, SafetyMode};
use crate::ecbf::obstacle::ObstacleBarrier;
use crate::ecbf::{BarrierRow, Ecbf};
use crate::io::{Disc, Estimate, HalfPlane, OBSTACLE_ROWS, Reference, flags};
use crate::qp::{FilterOutcome, SafetyFilter};
use crate::torque::TorqueMap;
use model::Params;

/// The barrier's rows and the QP that projects a command onto them: the tilt rows, then (with
/// the obstacle barrier) [`OBSTACLE_ROWS`] obstacle rows.
#[derive(Clone, Debug)]
pub struct TiltFilter {
    ecbf: Ecbf,
    obstacles: Option<ObstacleBarrier>,
    qp: SafetyFilter,
    rows: Vec<BarrierRow>,
}

/// Which barrier rows bound the filter's answer, for the record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActiveRows {
    /// Bit `k` set: tilt row `k` had a positive multiplier; bit `32 + i`: obstacle row `i`.
    pub mask: u64,
    /// The obstacle rows' multipliers (0 when inactive or not solved).
    pub obstacle_multiplier: [f64; OBSTACLE_ROWS],
    /// `h = d - n . p_F` of each obstacle row at the estimate \[m\] (0 for an unused row).
    pub obstacle_margin: [f64; OBSTACLE_ROWS],
}

/// The bit of [`ActiveRows::mask`] of the first obstacle row.
pub const FIRST_OBSTACLE_BIT: u32 = 32;

/// A command after the run's `[safety]` filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeCommand {
    /// The virtual torques to send \[N m\].
    pub tau_v: [f64; 3],
    /// Their wheel torques `Omega tau_v` (Eq. 13) \[N m\].
    pub tau: [f64; 3],
    /// [`flags::SAFETY_FILTERED`] when the filter changed the command, [`flags::QP_FALLBACK`]
    /// when its QP was infeasible (the command is then passed on as it was),
    /// [`flags::OBSTACLE_RELAXED`] when the obstacle rows were relaxed.
    pub flags: u64,
    /// The rows that bound it.
    pub rows: ActiveRows,
}

/// What the filter made of a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// The safe virtual torques (before the torque map's saturation).
    pub tau_v: [f64; 3],
    /// [`flags::QP_ACTIVE`], [`flags::QP_FALLBACK`] and [`flags::OBSTACLE_RELAXED`] as they
    /// apply.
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
        Self::with_obstacles(params, theta_max, config, torque, None)
    }

    fn with_obstacles(
        params: &Params,
        theta_max: f64,
        config: &EcbfConfig,
        torque: &TorqueMap,
        obstacles: Option<ObstacleBarrier>,
    ) -> Result<Self, ControlError> {
        let ecbf = Ecbf::new(params, theta_max, config, torque)?;
        let soft = if obstacles.is_some() { OBSTACLE_ROWS } else { 0 };
        let rows = vec![BarrierRow::default(); ecbf.row_count() + soft];
        let qp = SafetyFilter::new(*torque, config.relaxation_weight, rows.len(), soft)?;
        Ok(Self { ecbf, obstacles, qp, rows })
    }

    /// The filter of the run's `[safety]` table `safety` for a controller configured as
    /// `config` (its `theta_max`, `tau_max` and `[controller.ecbf]`); `None` when it is off.
    pub fn of_run(
        params: &Params,
        config: &ControllerConfig,
        safety: &SafetyConfig,
    ) -> Result<Option<Self>, ControlError> {
        safety.validate()?;
        let torque = TorqueMap::new(params, config.tau_max);
        let obstacles = match safety.filter {
            SafetyMode::Off => return Ok(None),
            SafetyMode::Tilt => None,
            SafetyMode::TiltObstacles => Some(ObstacleBarrier::new(params, safety.obstacle_rate)),
        };
        Self::with_obstacles(params, config.theta_max, &config.ecbf, &torque, obstacles).map(Some)
    }

    /// The obstacle barrier, when the filter keeps the obstacles.
    pub fn obstacle_barrier(&self) -> Option<&ObstacleBarrier> {
        self.obstacles.as_ref()
    }

    /// [`TiltFilter::filter_command`] against the obstacles of `reference` at the estimate
    /// `est`: a mover's row on the distance to its disc (`crate::ecbf::obstacle`), its
    /// margin that of the half-plane taken again at the estimate's flat output
    /// ([`Reference::obstacles_at`]), the rest as they came.
    pub fn filter_reference_command(
        &mut self,
        est: &Estimate,
        reference: &Reference,
        tau_v: &[f64; 3],
    ) -> SafeCommand {
        let (obstacles, count) = match &self.obstacles {
            Some(barrier) => reference.obstacles_at(barrier.flat_output(est)),
            None => (reference.obstacles, reference.obstacles().len()),
        };
        self.filter_rows(est, &obstacles[..count], &reference.discs[..count], tau_v)
    }

    /// The run's `[safety]` filter applied to a controller's command `tau_v` at the estimate
    /// the command was computed from and the (static) obstacle half-planes of its reference.
    pub fn filter_command(
        &mut self,
        est: &Estimate,
        obstacles: &[HalfPlane],
        tau_v: &[f64; 3],
    ) -> SafeCommand {
        self.filter_rows(est, obstacles, &[], tau_v)
    }

    /// [`TiltFilter::filter_command`] with the movers' discs `discs` beside their rows.
    fn filter_rows(
        &mut self,
        est: &Estimate,
        obstacles: &[HalfPlane],
        discs: &[Option<Disc>],
        tau_v: &[f64; 3],
    ) -> SafeCommand {
        let projected = self.project_with(est, obstacles, discs, tau_v);
        let mut bits = projected.flags & (flags::QP_FALLBACK | flags::OBSTACLE_RELAXED);
        if projected.flags & flags::QP_ACTIVE != 0 {
            bits |= flags::SAFETY_FILTERED;
        }
        let tau = self.qp.torque().wheel(&projected.tau_v).into();
        let rows = self.active_rows(est, obstacles, projected.flags & flags::QP_ACTIVE != 0);
        SafeCommand { tau_v: projected.tau_v, tau, flags: bits, rows }
    }

    /// The rows of the last projection with a positive multiplier (`solved`: it solved the
    /// QP) and the obstacle rows' margins at `est`.
    fn active_rows(&self, est: &Estimate, obstacles: &[HalfPlane], solved: bool) -> ActiveRows {
        let mut rows = ActiveRows::default();
        let tilt = self.ecbf.row_count();
        if let Some(barrier) = &self.obstacles {
            let p = barrier.flat_output(est);
            for (margin, o) in rows.obstacle_margin.iter_mut().zip(obstacles) {
                *margin = o.margin(p);
            }
        }
        if !solved {
            return rows;
        }
        // A multiplier above the solver's accuracy marks an active row (at most 32 tilt rows,
        // `polygon::MAX_SIDES`).
        let z = self.qp.multipliers();
        for (k, _) in z[..tilt].iter().enumerate().filter(|(_, z)| **z > 1e-9) {
            rows.mask |= 1 << k;
        }
        let obstacle = &z[tilt..self.rows.len()];
        for (i, (&zi, out)) in obstacle.iter().zip(&mut rows.obstacle_multiplier).enumerate() {
            *out = zi;
            if zi > 1e-9 {
                rows.mask |= 1 << (FIRST_OBSTACLE_BIT as usize + i);
            }
        }
        rows
    }

    /// The safe command closest to `nominal` at the estimate `est` (the tilt rows only: a
    /// law's own filter).
    pub fn project(&mut self, est: &Estimate, nominal: &[f64; 3]) -> Projected {
        self.project_with(est, &[], &[], nominal)
    }

    /// The safe command closest to `nominal` at the estimate `est` with the obstacle rows of
    /// `obstacles` and the movers' discs `discs` beside them (ignored without the obstacle
    /// barrier).
    fn project_with(
        &mut self,
        est: &Estimate,
        obstacles: &[HalfPlane],
        discs: &[Option<Disc>],
        nominal: &[f64; 3],
    ) -> Projected {
        let tilt_rows = self.ecbf.row_count();
        let (tilt, obstacle) = self.rows.split_at_mut(tilt_rows);
        self.ecbf.rows(est, nominal, tilt);
        if let Some(barrier) = &self.obstacles {
            barrier.rows(est, obstacles, discs, obstacle);
        }
        let filtered = self.qp.filter(nominal, &self.rows);
        let mut bits = 0;
        if filtered.relaxed_obstacles() {
            bits |= flags::OBSTACLE_RELAXED;
        }
        if matches!(filtered.outcome, FilterOutcome::Solved { .. }) {
            bits |= flags::QP_ACTIVE;
        }
        if filtered.gave_up() {
            bits |= flags::QP_FALLBACK;
        }
        Projected { tau_v: filtered.tau_v, flags: bits }
    }
}
