//! The extended state observer of one tilt plane (paper Sections 3.1-3.2, Eq. 22-38).
//!
//! The plane `q1' = q2, q2' = f + g u` (Eq. 23) with `q1 = [pos, phi]` measured, `g = M^-1 J`
//! (Eq. 22) and `f` the total disturbance. The ESO (Eq. 36-38) has identity gain blocks, so it
//! is two independent 3-state chains, one per measured coordinate, each driven by its component
//! of `g u`. `g` is evaluated by [`model::planar::PlanarModel`] at the current estimate of the
//! tilt (at the start of each period); the difference to the truth's `g` ends up in `f`.

use crate::hold::{EsoTransition, MeasurementHold};
use model::Params;
use model::planar::{PlanarModel, Plane};
use nalgebra::{Vector2, Vector3};

/// One coordinate's chain `[q1_hat, q2_hat, q3_hat]` and its last two measurements.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Chain {
    z: Vector3<f64>,
    /// `y_{k-1}` and, once it exists, `y_{k-2}`.
    last: f64,
    before_last: Option<f64>,
}

impl Chain {
    fn start(y: f64, f0: f64) -> Self {
        Self { z: Vector3::new(y, 0.0, f0), last: y, before_last: None }
    }

    fn advance(&mut self, transition: &EsoTransition, y: f64, w: f64, period: f64) {
        let hold = match self.before_last {
            Some(y2) => MeasurementHold::quadratic(y2, self.last, y, period),
            None => MeasurementHold::linear(self.last, y, period),
        };
        self.z = transition.advance(&self.z, &hold, w);
        self.before_last = Some(self.last);
        self.last = y;
    }
}

/// The estimates of one plane: `[pos, phi]`, their rates, and the total disturbance `f`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlaneEstimate {
    /// Estimated `q1 = [pos, phi]` (Eq. 36).
    pub q1: Vector2<f64>,
    /// Estimated `q2 = q1'` (Eq. 37).
    pub q2: Vector2<f64>,
    /// Estimated total disturbance `f` (Eq. 38).
    pub f: Vector2<f64>,
}

/// The ESO of one plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneEso {
    plane: Plane,
    params: Params,
    transition: EsoTransition,
    period: f64,
    chains: Option<[Chain; 2]>,
}

impl PlaneEso {
    /// An observer for `plane` with gains `gamma`, time scale `eps` and control period `period`
    /// (validated by the caller). It starts on its first measurement.
    pub fn new(params: &Params, plane: Plane, gamma: [f64; 3], eps: f64, period: f64) -> Self {
        Self {
            plane,
            params: *params,
            transition: EsoTransition::new(gamma, eps, period),
            period,
            chains: None,
        }
    }

    /// Forgets the state: the next [`PlaneEso::step`] starts afresh.
    pub fn reset(&mut self) {
        self.chains = None;
    }

    /// Advances over the last period to the measurement `y = [pos, phi]` at its end, with `u`
    /// the plane's virtual torque held over that period.
    ///
    /// The first call starts the observer at `q1_hat = y`, `q2_hat = 0` and `f_hat` the model's
    /// drift `-M^-1 N` at the measured tilt at rest (gravity), and ignores `u`.
    pub fn step(&mut self, y: Vector2<f64>, u: f64) -> PlaneEstimate {
        let chains = match self.chains {
            None => {
                let f0 = PlanarModel::at(&self.params, self.plane, y[1], 0.0).drift();
                [Chain::start(y[0], f0[0]), Chain::start(y[1], f0[1])]
            }
            Some(mut chains) => {
                let (phi, dphi) = (chains[1].z[0], chains[1].z[1]);
                let g = PlanarModel::at(&self.params, self.plane, phi, dphi).input_gain();
                for (i, chain) in chains.iter_mut().enumerate() {
                    chain.advance(&self.transition, y[i], g[i] * u, self.period);
                }
                chains
            }
        };
        self.chains = Some(chains);
        let [p, t] = chains;
        PlaneEstimate {
            q1: Vector2::new(p.z[0], t.z[0]),
            q2: Vector2::new(p.z[1], t.z[1]),
            f: Vector2::new(p.z[2], t.z[2]),
        }
    }
}
