//! The estimator component: two plane ESOs and the yaw Kalman filter behind one `step`.

use crate::error::check_finite;
use crate::eso::PlaneEso;
use crate::kalman::YawKalman;
use crate::{EstimatorConfig, EstimatorError};
use model::Params;
use model::planar::Plane;
use nalgebra::Vector2;

/// The estimate of one step; maps 1:1 onto `bus::samples::Estimate`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EstimateOut {
    /// Estimated `q = [x, y, phi_x, phi_y, phi_z]`.
    pub q: [f64; 5],
    /// Estimated `q'`.
    pub dq: [f64; 5],
    /// Estimated total disturbances `[f_x, f_phi_y, f_y, f_phi_x]` (the ESOs' third states,
    /// Eq. 38): the xz plane's `f` then the yz plane's.
    pub disturbance: [f64; 4],
}

/// ESO for the xz plane (`x`, `phi_y`, driven by `tau_y`), ESO for the yz plane (`y`, `phi_x`,
/// driven by `tau_x`), Kalman filter for yaw (`phi_z`, driven by `tau_z`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    xz: PlaneEso,
    yz: PlaneEso,
    yaw: YawKalman,
}

impl Estimator {
    /// An estimator for the robot `params`, tuned by `config`, running at `period` seconds.
    pub fn new(
        params: &Params,
        config: &EstimatorConfig,
        period: f64,
    ) -> Result<Self, EstimatorError> {
        params.validate()?;
        config.validate()?;
        if !period.is_finite() || period <= 0.0 {
            return Err(EstimatorError::InvalidPeriod(period));
        }
        let plane = |p| PlaneEso::new(params, p, config.gamma, config.eps, period);
        Ok(Self {
            xz: plane(Plane::Xz),
            yz: plane(Plane::Yz),
            yaw: YawKalman::new(
                params,
                config.yaw_process_noise,
                config.yaw_measurement_noise,
                period,
            ),
        })
    }

    /// Forgets all state; the next step starts the observers afresh from its measurement.
    pub fn reset(&mut self) {
        self.xz.reset();
        self.yz.reset();
        self.yaw.reset();
    }

    /// One control step: `measurement = [x, y, phi_x, phi_y, phi_z]` taken at the end of the
    /// last period, `applied_tau_v = [tau_x, tau_y, tau_z]` the virtual torques the plant held
    /// over it. The first step after construction or [`Estimator::reset`] starts the observers
    /// (see [`PlaneEso::step`], [`YawKalman::step`]) and ignores `applied_tau_v`.
    pub fn step(
        &mut self,
        measurement: &[f64; 5],
        applied_tau_v: &[f64; 3],
    ) -> Result<EstimateOut, EstimatorError> {
        check_finite("measurement", measurement)?;
        check_finite("applied_tau_v", applied_tau_v)?;
        let [x, y, phi_x, phi_y, phi_z] = *measurement;
        let [tau_x, tau_y, tau_z] = *applied_tau_v;
        let xz = self.xz.step(Vector2::new(x, phi_y), tau_y);
        let yz = self.yz.step(Vector2::new(y, phi_x), tau_x);
        let yaw = self.yaw.step(phi_z, tau_z);
        let out = EstimateOut {
            q: [xz.q1[0], yz.q1[0], yz.q1[1], xz.q1[1], yaw[0]],
            dq: [xz.q2[0], yz.q2[0], yz.q2[1], xz.q2[1], yaw[1]],
            disturbance: [xz.f[0], xz.f[1], yz.f[0], yz.f[1]],
        };
        let all = out.q.iter().chain(&out.dq).chain(&out.disturbance);
        if all.into_iter().any(|v| !v.is_finite()) {
            self.reset();
            return Err(EstimatorError::Diverged("the state"));
        }
        Ok(out)
    }
}
