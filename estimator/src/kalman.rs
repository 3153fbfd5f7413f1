//! Steady-state Kalman filter of the yaw plane (paper Section 3.4, Eq. 20 and Eq. 80).
//!
//! Model: `phi_z'' = b tau_z` with `b = gain / inertia` of [`model::planar::YawModel`] (the
//! coupling `d_xy` is the process noise), state `x = [phi_z, phi_z']`, measurement `phi_z`.
//! The paper designs the LQG in continuous time, so `N_x` and `N_y` are read as continuous
//! intensities and sampled for the period `T`:
//! `Q_d = int_0^T e^{A s} N_x e^{A^T s} ds = [[n1 T + n2 T^3/3, n2 T^2/2], [n2 T^2/2, n2 T]]`,
//! `R_d = N_y / T`. The filter's bandwidth then does not depend on the period chosen. The
//! steady-state gain comes from the discrete Riccati equation, solved by the doubling algorithm
//! (each iteration doubles the horizon of the Riccati recursion; it converges quadratically).

use model::Params;
use model::planar::YawModel;
use nalgebra::{Matrix2, Vector2};

/// The yaw plane sampled with a zero-order hold on `tau_z`: `x_k = A_d x_{k-1} + B_d tau_z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledYaw {
    /// `A_d = [[1, T], [0, 1]]`.
    pub ad: Matrix2<f64>,
    /// `B_d = b [T^2 / 2, T]`.
    pub bd: Vector2<f64>,
}

impl SampledYaw {
    /// The yaw model of `params` sampled with period `period`.
    pub fn new(params: &Params, period: f64) -> Self {
        let yaw = YawModel::new(params);
        let b = yaw.gain / yaw.inertia;
        Self {
            ad: Matrix2::new(1.0, period, 0.0, 1.0),
            bd: Vector2::new(0.5 * b * period * period, b * period),
        }
    }
}

/// Stabilising solution `P` of `P = A P A^T - A P c (c^T P c + r)^-1 c^T P A^T + Q` for a
/// scalar measurement `y = c^T x`: the steady-state prior covariance of the Kalman filter.
pub fn steady_state_prior_covariance(
    a: &Matrix2<f64>,
    q: &Matrix2<f64>,
    c: &Vector2<f64>,
    r: f64,
) -> Matrix2<f64> {
    // Structure-preserving doubling on the dual (control) form: A0 = A^T, G0 = c r^-1 c^T, H0 = Q.
    let mut ak = a.transpose();
    let mut gk = c * c.transpose() / r;
    let mut hk = *q;
    for _ in 0..64 {
        let Some(w) = (Matrix2::identity() + gk * hk).try_inverse() else { break };
        let next_h = hk + ak.transpose() * hk * w * ak;
        let next_g = gk + ak * w * gk * ak.transpose();
        ak = ak * w * ak;
        let change = (next_h - hk).norm();
        hk = (next_h + next_h.transpose()) * 0.5;
        gk = (next_g + next_g.transpose()) * 0.5;
        if change <= 1e-15 * hk.norm() {
            break;
        }
    }
    hk
}

/// Steady-state Kalman filter for `[phi_z, phi_z']`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawKalman {
    model: SampledYaw,
    gain: Vector2<f64>,
    x: Option<Vector2<f64>>,
}

impl YawKalman {
    /// The filter for noise intensities `process_noise = [n1, n2]` and `measurement_noise`
    /// (positive, validated by the caller) at control period `period`.
    pub fn new(
        params: &Params,
        process_noise: [f64; 2],
        measurement_noise: f64,
        period: f64,
    ) -> Self {
        let model = SampledYaw::new(params, period);
        let [n1, n2] = process_noise;
        let t = period;
        let qd =
            Matrix2::new(n1 * t + n2 * t * t * t / 3.0, 0.5 * n2 * t * t, 0.5 * n2 * t * t, n2 * t);
        let rd = measurement_noise / period;
        let c = Vector2::new(1.0, 0.0);
        let p = steady_state_prior_covariance(&model.ad, &qd, &c, rd);
        let gain = p * c / (c.dot(&(p * c)) + rd);
        Self { model, gain, x: None }
    }

    /// The steady-state gain `K` of the correction `x = x_prior + K (y - phi_z_prior)`.
    pub fn gain(&self) -> Vector2<f64> {
        self.gain
    }

    /// Forgets the state: the next [`YawKalman::step`] starts afresh.
    pub fn reset(&mut self) {
        self.x = None;
    }

    /// Predicts over the last period with the yaw torque `tau_z` held over it, then corrects
    /// with the measured yaw `y`. The first call starts at `[y, 0]` and ignores `tau_z`.
    pub fn step(&mut self, y: f64, tau_z: f64) -> Vector2<f64> {
        let x = match self.x {
            None => Vector2::new(y, 0.0),
            Some(x) => {
                let prior = self.model.ad * x + self.model.bd * tau_z;
                prior + self.gain * (y - prior[0])
            }
        };
        self.x = Some(x);
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubling_solves_the_riccati_equation() {
        let params = Params::default();
        for period in [1e-4, 1e-3, 1e-2] {
            let model = SampledYaw::new(&params, period);
            let q = Matrix2::new(4.0 * period, 0.0, 0.0, 4.0 * period);
            let c = Vector2::new(1.0, 0.0);
            let r = 0.007 / period;
            let p = steady_state_prior_covariance(&model.ad, &q, &c, r);
            let a = model.ad;
            let apc = a * p * c;
            let rhs = a * p * a.transpose() - apc * apc.transpose() / (c.dot(&(p * c)) + r) + q;
            let residual = (rhs - p).norm() / p.norm();
            assert!(residual < 1e-10, "period {period}: relative residual {residual:e}");
            assert!(p.symmetric_eigenvalues().min() > 0.0);
        }
    }

    #[test]
    fn filter_error_dynamics_are_stable_and_period_independent() {
        // Error dynamics of the predict-correct filter: e_k = (I - K c^T) A_d e_{k-1}. Its
        // eigenvalues mapped back to continuous time (ln(z) / T) must agree across periods,
        // because N_x, N_y are continuous intensities.
        let params = Params::default();
        let poles = |period: f64| {
            let f = YawKalman::new(&params, [4.0, 4.0], 0.007, period);
            let m =
                (Matrix2::identity() - f.gain() * Vector2::new(1.0, 0.0).transpose()) * f.model.ad;
            let ev = m.complex_eigenvalues();
            assert!(ev.iter().all(|z| z.norm() < 1.0), "period {period}: {ev:?}");
            let mut s: Vec<f64> = ev.iter().map(|z| z.ln().re / period).collect();
            s.sort_by(f64::total_cmp);
            s
        };
        let fine = poles(1e-4);
        let coarse = poles(2e-3);
        for (a, b) in fine.iter().zip(&coarse) {
            assert!((a - b).abs() < 0.05 * a.abs(), "{fine:?} vs {coarse:?}");
        }
    }
}
