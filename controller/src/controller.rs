//! The controller component: the configured law, the safety filter and the torque map behind
//! one `step`.

use crate::ControlError;
use crate::config::{ControllerConfig, Law};
use crate::ecbf::barrier;
use crate::hsmc::Hsmc;
use crate::io::{Command, Estimate, Reference, check_finite, flags};
use crate::lqr3d::Lqr3d;
use crate::pd::PdEso;
use crate::plane::{PLANES, PlaneErrors, PlaneIndex};
use crate::safety::TiltFilter;
use crate::torque::TorqueMap;
use crate::yaw::LqgYaw;
use model::Params;
use model::planar::Plane;

/// The tilt law (and, for LQR-3D, yaw too).
#[derive(Clone, Debug, PartialEq)]
enum TiltLaw {
    Hsmc(Hsmc),
    Pd(PdEso),
    Lqr(Box<Lqr3d>),
}

/// A controller built from a [`ControllerConfig`]: HSMC-ESO or PD-ESO with LQG yaw, or
/// LQR-3D; then the ECBF-QP safety filter when enabled; then the wheel torque limit.
#[derive(Clone, Debug)]
pub struct Controller {
    config: ControllerConfig,
    params: Params,
    tilt: TiltLaw,
    yaw: Option<LqgYaw>,
    filter: Option<TiltFilter>,
    torque: TorqueMap,
}

impl Controller {
    /// Builds the configured law for the robot `params` at control period `period` \[s\]:
    /// validates the config, designs the LQR gains and checks them sampled at `period`.
    pub fn new(
        params: &Params,
        config: &ControllerConfig,
        period: f64,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        config.validate()?;
        if !period.is_finite() || period <= 0.0 {
            return Err(ControlError::InvalidPeriod(period));
        }
        let tilt = match config.law {
            Law::HsmcEso => TiltLaw::Hsmc(Hsmc::new(params, &config.hsmc)?),
            Law::PdEso => TiltLaw::Pd(PdEso::new(&config.pd)),
            Law::Lqr3d => TiltLaw::Lqr(Box::new(Lqr3d::new(params, &config.lqr, period)?)),
        };
        let yaw = match config.law {
            Law::Lqr3d => None,
            Law::HsmcEso | Law::PdEso => Some(LqgYaw::new(params, &config.yaw, period)?),
        };
        let torque = TorqueMap::new(params, config.tau_max);
        let filter = if config.ecbf_enabled() {
            Some(TiltFilter::new(params, config.theta_max, &config.ecbf, &torque)?)
        } else {
            None
        };
        Ok(Self { config: *config, params: *params, tilt, yaw, filter, torque })
    }

    /// The configuration this controller was built from.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Whether a step changes what later steps command: the LQG yaw's integral (HSMC-ESO and
    /// PD-ESO). LQR-3D has no state, and the ECBF-QP filter's answer depends on that step's
    /// data alone ([`crate::qp`]), so an LQR-3D controller's command of a step is the same
    /// whichever steps it took before.
    pub fn carries_state(&self) -> bool {
        self.yaw.is_some()
    }

    /// The LQG yaw law, if this law uses it (not LQR-3D).
    pub fn yaw(&self) -> Option<&LqgYaw> {
        self.yaw.as_ref()
    }

    /// (Re)initialises the controller's state from the current estimate for a bumpless start
    /// (hot swap): the yaw integral is set so that the yaw law reproduces the `tau_z` of
    /// `applied_tau_v` at this estimate. The tilt laws have no state of their own (the ESO is
    /// in the estimator), so their torque is whatever the new law commands.
    pub fn reset(
        &mut self,
        est: &Estimate,
        reference: &Reference,
        applied_tau_v: &[f64; 3],
    ) -> Result<(), ControlError> {
        est.validate()?;
        reference.validate()?;
        check_finite("applied_tau_v", applied_tau_v)?;
        if let Some(yaw) = &mut self.yaw {
            yaw.reset(est, reference, applied_tau_v[2]);
        }
        Ok(())
    }

    /// Each plane's torque from `law`, in `tau_v` order (`tau_z` left at 0).
    fn per_plane(
        &self,
        est: &Estimate,
        reference: &Reference,
        law: impl Fn(Plane, &PlaneErrors) -> Result<f64, ControlError>,
    ) -> Result<[f64; 3], ControlError> {
        let mut tau = [0.0; 3];
        for plane in PLANES {
            let e = PlaneErrors::new(&self.params, plane, est, reference);
            tau[PlaneIndex::of(plane).torque] = law(plane, &e)?;
        }
        Ok(tau)
    }

    /// The law's virtual torques before the filter and the limit. The baselines' optional
    /// feedforward adds `tau_ff` to the torques the law computes (all three for LQR-3D, the
    /// tilt pair for PD-ESO, whose yaw is the LQG's).
    fn nominal(&mut self, est: &Estimate, reference: &Reference) -> Result<[f64; 3], ControlError> {
        let mut tau = match &self.tilt {
            TiltLaw::Lqr(lqr) => lqr.virtual_torques(est, reference).into(),
            TiltLaw::Hsmc(h) => self.per_plane(est, reference, |p, e| h.plane_torque(p, e))?,
            TiltLaw::Pd(pd) => self.per_plane(est, reference, |p, e| Ok(pd.plane_torque(p, e)))?,
        };
        if self.config.feedforward && !matches!(self.tilt, TiltLaw::Hsmc(_)) {
            let count = if self.yaw.is_some() { 2 } else { 3 };
            for (t, ff) in tau.iter_mut().zip(&reference.tau_ff).take(count) {
                *t += ff;
            }
        }
        if let Some(yaw) = &mut self.yaw {
            tau[2] = yaw.torque(est, reference);
        }
        Ok(tau)
    }

    /// One control step: the command for this estimate and reference.
    pub fn step(&mut self, est: &Estimate, reference: &Reference) -> Result<Command, ControlError> {
        est.validate()?;
        reference.validate()?;
        let nominal = self.nominal(est, reference)?;
        if nominal.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFiniteCommand("nominal"));
        }
        let (safe, mut bits) = match &mut self.filter {
            None => (nominal, 0),
            Some(filter) => {
                let projected = filter.project(est, &nominal);
                (projected.tau_v, projected.flags)
            }
        };
        let out = self.torque.saturate(&safe);
        if out.clipped {
            bits |= flags::SATURATED;
        }
        if out.tau_v.iter().chain(&out.tau).any(|v| !v.is_finite()) {
            return Err(ControlError::NonFiniteCommand("filtered"));
        }
        Ok(Command {
            tau_v: out.tau_v,
            tau: out.tau,
            nominal_tau_v: nominal,
            barrier: barrier(self.config.theta_max, est),
            flags: bits,
        })
    }
}
