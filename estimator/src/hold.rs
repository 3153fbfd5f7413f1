//! Exact discretisation of one ESO coordinate (Eq. 36-38) over a control period.
//!
//! One coordinate of the ESO (a position or a tilt angle) is the linear system
//!
//! ```text
//! z' = A z + L y + e2 w,   A = [[-g1/eps, 1, 0], [-g2/eps^2, 0, 1], [-g3/eps^3, 0, 0]],
//!                          L = [g1/eps, g2/eps^2, g3/eps^3]
//! ```
//!
//! with `z = [q1_hat, q2_hat, q3_hat]`, `y` the measured coordinate and `w = g u` the known input.
//! Over one period `[t_{k-1}, t_k]` the input is constant (the plant holds the torque) and the
//! measurement is taken as the quadratic through the last three samples
//! ([`MeasurementHold`]). The augmented system `[z, y, y', y'', w]` with `y''' = 0`, `w' = 0` is
//! linear and time invariant, so one period of it is exactly `exp(M T)`, computed once, in the
//! scaled coordinates `diag(1, eps, eps^2) z` where `M` has entries of order `1/eps` (nalgebra's
//! Padé scaling and squaring is accurate there; the unscaled `1/eps^3` entries are not needed).
//!
//! Properties, and the limit of the method:
//! - stable for every period: the transition's eigenvalues are `exp(T r_i / eps)` with `r_i` the
//!   (negative real part) roots of `s^3 + g1 s^2 + g2 s + g3`, e.g. all `exp(-T/eps)` for the
//!   paper's `(3, 3, 1)`; there is no step-size limit as with an explicit integration of the
//!   stiff observer (forward Euler would need `T < ~eps`);
//! - exact, at any period, when the measured coordinate is quadratic over the last two periods
//!   and the input constant: a constant total disturbance is then estimated without bias;
//! - the limit is the sampling of the plant, not the observer: motion the samples cannot resolve
//!   (jerk within two periods, frequencies near `pi / T`) is what remains; once `T` is well above
//!   `eps` the estimate is in effect a finite-difference one that lags the truth by about a period.

use nalgebra::{Matrix3, SMatrix, Vector3};

/// The measurement over one period, `y(t_{k-1} + s) = y0 + v s + a s^2 / 2` for `s` in `[0, T]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementHold {
    /// Value at the start of the period.
    pub y0: f64,
    /// Slope at the start of the period.
    pub v: f64,
    /// Curvature (constant over the period).
    pub a: f64,
}

impl MeasurementHold {
    /// The line through `y(t_{k-1}) = y_prev` and `y(t_k) = y` (when only two samples exist).
    pub fn linear(y_prev: f64, y: f64, period: f64) -> Self {
        Self { y0: y_prev, v: (y - y_prev) / period, a: 0.0 }
    }

    /// The parabola through the samples at `t_{k-2}`, `t_{k-1}` and `t_k`.
    pub fn quadratic(y_prev2: f64, y_prev: f64, y: f64, period: f64) -> Self {
        Self {
            y0: y_prev,
            v: (y - y_prev2) / (2.0 * period),
            a: (y - 2.0 * y_prev + y_prev2) / (period * period),
        }
    }
}

/// One period of one ESO coordinate: `z_k = Phi z_{k-1} + G_y y0 + G_v v + G_a a + G_w w`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoTransition {
    phi: Matrix3<f64>,
    from_y: Vector3<f64>,
    from_v: Vector3<f64>,
    from_a: Vector3<f64>,
    from_w: Vector3<f64>,
}

impl EsoTransition {
    /// The transition for gains `gamma`, time scale `eps` and period `period` (all > 0; the
    /// caller validates them).
    pub fn new(gamma: [f64; 3], eps: f64, period: f64) -> Self {
        // Scaled coordinates zeta = D z, D = diag(1, eps, eps^2):
        // zeta' = (Lambda zeta + gamma y) / eps + eps e2 w.
        let mut m = SMatrix::<f64, 7, 7>::zeros();
        for (i, g) in gamma.iter().enumerate() {
            m[(i, 0)] = -g / eps;
            m[(i, 3)] = g / eps;
        }
        m[(0, 1)] = 1.0 / eps;
        m[(1, 2)] = 1.0 / eps;
        m[(1, 6)] = eps;
        m[(3, 4)] = 1.0;
        m[(4, 5)] = 1.0;
        let e = (m * period).exp();
        let d = Vector3::new(1.0, eps, eps * eps);
        let unscale = |col: usize| e.fixed_view::<3, 1>(0, col).component_div(&d);
        let mut phi = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                phi[(i, j)] = e[(i, j)] * d[j] / d[i];
            }
        }
        Self { phi, from_y: unscale(3), from_v: unscale(4), from_a: unscale(5), from_w: unscale(6) }
    }

    /// The state `[q1_hat, q2_hat, q3_hat]` one period later.
    pub fn advance(&self, z: &Vector3<f64>, hold: &MeasurementHold, w: f64) -> Vector3<f64> {
        self.phi * z
            + self.from_y * hold.y0
            + self.from_v * hold.v
            + self.from_a * hold.a
            + self.from_w * w
    }

    /// The homogeneous part `Phi = exp(A T)` (its spectral radius is the per-period contraction).
    pub fn state_matrix(&self) -> &Matrix3<f64> {
        &self.phi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The continuous observer of Eq. 36-38, integrated by fine RK4 with the same held inputs.
    fn rk4_reference(gamma: [f64; 3], eps: f64, period: f64, z0: Vector3<f64>) -> Vector3<f64> {
        let hold = MeasurementHold { y0: 0.3, v: -2.0, a: 40.0 };
        let w = 1.7;
        let rhs = |s: f64, z: &Vector3<f64>| {
            let y = hold.y0 + hold.v * s + 0.5 * hold.a * s * s;
            let e = y - z[0];
            Vector3::new(
                z[1] + gamma[0] / eps * e,
                z[2] + gamma[1] / (eps * eps) * e + w,
                gamma[2] / (eps * eps * eps) * e,
            )
        };
        let n = 20_000;
        let h = period / n as f64;
        let mut z = z0;
        for i in 0..n {
            let s = i as f64 * h;
            let k1 = rhs(s, &z);
            let k2 = rhs(s + h / 2.0, &(z + k1 * (h / 2.0)));
            let k3 = rhs(s + h / 2.0, &(z + k2 * (h / 2.0)));
            let k4 = rhs(s + h, &(z + k3 * h));
            z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        z
    }

    #[test]
    fn matches_fine_integration_of_the_continuous_observer() {
        let gamma = [3.0, 3.0, 1.0];
        let z0 = Vector3::new(0.25, 1.0, -5.0);
        let hold = MeasurementHold { y0: 0.3, v: -2.0, a: 40.0 };
        for period in [1e-4, 1e-3, 4e-3, 2e-2] {
            let exact = EsoTransition::new(gamma, 0.01, period).advance(&z0, &hold, 1.7);
            let reference = rk4_reference(gamma, 0.01, period, z0);
            let scale = Vector3::new(1.0, 1e2, 1e4);
            let err = (exact - reference).component_div(&scale).abs().max();
            assert!(err < 1e-9, "period {period}: scaled error {err:e}");
        }
    }

    #[test]
    fn contraction_is_exp_of_minus_period_over_eps() {
        for period in [1e-4, 1e-3, 1e-2, 0.1, 1.0] {
            let t = EsoTransition::new([3.0, 3.0, 1.0], 0.01, period);
            // gamma = (3, 3, 1) puts a triple pole at -1/eps: Phi - e^{-T/eps} I is nilpotent.
            let shifted = t.state_matrix() - Matrix3::identity() * (-period / 0.01).exp();
            let cube = shifted * shifted * shifted;
            let scale = Matrix3::from_fn(|i, j| 10f64.powi(2 * (j as i32 - i as i32)));
            assert!(cube.component_mul(&scale).abs().max() < 1e-9, "period {period}");
        }
    }
}
