//! The exponential control barrier functions on the tilt (paper Section 3.3, Eq. 58-60) and
//! the robust margin of Theorem 3 (Eq. 61-78).
//!
//! Two forms ([`crate::config::BarrierForm`]): [`polygon`], linear barriers on a polygon
//! inscribed in the tilt cone with a braking term (the default: its input term never vanishes,
//! so the hard QP stays feasible at upright), and [`cone`], the paper's quadratic barrier on the
//! cone (Eq. 58). Each gives rows `a . tau_v >= c` ([`BarrierRow`]) in the three virtual
//! torques, evaluated at the ESO's estimate (drift `f_hat`, input gain `g` of the planar model
//! at the estimated tilt), for the safety filter's QP ([`crate::qp`]).
//!
//! Robust margin (switchable). Theorem 3 tightens the condition by the observer error: with
//! the ESO error `delta = [(q1_hat - q1)/eps^2, (q2_hat - q2)/eps, f_hat - f]` of Eq. 25 and
//! Theorem 1's ultimate bound `|delta| <= E = 2 eps |P| fdot_max / lambda_min(Q)` (Eq. 34 as
//! `t -> infinity`, `Lambda^T P + P Lambda = -Q`, `Q = I`), the true value of the condition's
//! left side `psi` differs from its estimate by at most the Lipschitz bound of Eq. 64-65,
//! `sum_j |d psi / d z_j| bound_j` over `z = (phi, phi', f)` of both planes, with
//! `bound = (eps^2 E, eps E, E)`. The constraint becomes `psi(q_hat, u) >= margin`. The
//! gradient is evaluated at the estimate and the nominal command (the terms that depend on `u`
//! scale with the tilt error bound `eps^2 E`, of order 1e-5 rad, so this is immaterial). This
//! is our readable form of Eq. 66-78, whose printed terms the PDF dump garbles; it keeps the
//! theorem's idea (enforce the barrier for every state the observer error allows) and its
//! inputs (`eps`, `gamma`, `P`, `fdot_max`).

pub mod cone;
pub mod obstacle;
pub mod polygon;

use crate::ControlError;
use crate::config::{BarrierForm, EcbfConfig};
use crate::io::Estimate;
use crate::torque::TorqueMap;
use model::Params;
use model::planar::{PlanarModel, Plane};
use nalgebra::{DMatrix, DVector, Matrix3};
use polygon::Polygon;

/// The ESO's ultimate error bounds per coordinate (Theorem 1, Eq. 34).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorBound {
    /// Bound on `|phi_hat - phi|` \[rad\] (`eps^2 E`).
    pub tilt: f64,
    /// Bound on `|phi_hat' - phi'|` \[rad/s\] (`eps E`).
    pub rate: f64,
    /// Bound on `|f_hat - f|` \[rad/s^2\] (`E`).
    pub disturbance: f64,
}

impl ErrorBound {
    /// `E = 2 eps |P|_2 fdot_max` with `P` from `Lambda^T P + P Lambda = -I`,
    /// `Lambda = [[-g1, 1, 0], [-g2, 0, 1], [-g3, 0, 0]]` (Eq. 26-27).
    pub fn new(gamma: [f64; 3], eps: f64, fdot_max: f64) -> Result<Self, ControlError> {
        let lambda = Matrix3::new(-gamma[0], 1.0, 0.0, -gamma[1], 0.0, 1.0, -gamma[2], 0.0, 0.0);
        let lt = DMatrix::from_column_slice(3, 3, lambda.transpose().as_slice());
        let identity = DMatrix::<f64>::identity(3, 3);
        // vec(L^T P + P L) = (I kron L^T + L^T kron I) vec(P) for column-major vec.
        let kron = identity.kronecker(&lt) + lt.kronecker(&identity);
        let rhs = -DVector::from_column_slice(identity.as_slice());
        let p = kron.lu().solve(&rhs).ok_or(ControlError::InvalidConfig {
            field: "ecbf.observer_gamma[0]",
            value: gamma[0],
            rule: "the observer's Lyapunov equation has no solution",
        })?;
        let p = DMatrix::from_column_slice(3, 3, p.as_slice());
        let norm = p.symmetric_eigenvalues().amax();
        let e = 2.0 * eps * norm * fdot_max;
        Ok(Self { tilt: eps * eps * e, rate: eps * e, disturbance: e })
    }
}

/// The barrier condition as `a . tau_v >= c`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BarrierRow {
    /// Coefficients of `[tau_x, tau_y, tau_z]`.
    pub a: [f64; 3],
    /// Right-hand side (includes the robust margin when on).
    pub c: f64,
}

impl BarrierRow {
    /// Whether `tau_v` satisfies the condition.
    pub fn holds(&self, tau_v: &[f64; 3]) -> bool {
        self.a.iter().zip(tau_v).map(|(a, t)| a * t).sum::<f64>() >= self.c
    }
}

/// The barrier's shape.
#[derive(Clone, Debug, PartialEq)]
enum Shape {
    Cone,
    Polygon(Polygon),
}

/// The tilt barrier of a controller: its form, `K_l` and the robust margin.
#[derive(Clone, Debug, PartialEq)]
pub struct Ecbf {
    params: Params,
    theta_max: f64,
    k: [f64; 2],
    bound: Option<ErrorBound>,
    shape: Shape,
}

/// The paper's `h = theta_max^2 - phi_x^2 - phi_y^2` at the estimate (Eq. 58), the value the
/// command reports whatever the form.
pub fn barrier(theta_max: f64, est: &Estimate) -> f64 {
    cone::barrier(theta_max, [est.q[2], est.q[3]])
}

/// One tilt's share of a condition: `(phi, phi', f_phi, g_phi)` and the torque index.
struct Tilt {
    phi: f64,
    dphi: f64,
    f: f64,
    g: f64,
    torque: usize,
}

impl Ecbf {
    /// The barrier for cone half-angle `theta_max` with `config` (validated by the caller) on
    /// the robot `params` with the torque map `torque` (the polygon's braking deceleration).
    pub fn new(
        params: &Params,
        theta_max: f64,
        config: &EcbfConfig,
        torque: &TorqueMap,
    ) -> Result<Self, ControlError> {
        let bound = if config.robust_margin {
            Some(ErrorBound::new(config.observer_gamma, config.observer_eps, config.fdot_max)?)
        } else {
            None
        };
        let shape = match config.form {
            BarrierForm::Paper => Shape::Cone,
            BarrierForm::Polygon => {
                let a = polygon::braking_deceleration(params, theta_max, torque)?;
                let polygon = Polygon::new(theta_max, config.sides as usize, a);
                if let Some(b) = &bound {
                    let margin = polygon.largest_margin(config.k, b);
                    if margin >= config.k[0] * polygon.offset() {
                        return Err(ControlError::InvalidConfig {
                            field: "ecbf.robust_margin",
                            value: margin,
                            rule: "the observer's error margin is at least the polygon's slack \
                                   l1 c at rest, so no torque meets opposite sides at once: \
                                   raise ecbf.k[0] or use form = \"paper\"",
                        });
                    }
                }
                Shape::Polygon(polygon)
            }
        };
        Ok(Self { params: *params, theta_max, k: config.k, bound, shape })
    }

    /// The robust margin's error bounds, when it is on.
    pub fn error_bound(&self) -> Option<&ErrorBound> {
        self.bound.as_ref()
    }

    /// The polygon, for the default form.
    pub fn polygon(&self) -> Option<&Polygon> {
        match &self.shape {
            Shape::Polygon(p) => Some(p),
            Shape::Cone => None,
        }
    }

    /// How many rows [`Ecbf::rows`] writes: 1 for the cone, `K` for the polygon.
    pub fn row_count(&self) -> usize {
        self.polygon().map_or(1, Polygon::sides)
    }

    fn tilts(&self, est: &Estimate) -> [Tilt; 2] {
        let tilt = |plane, i: usize, fi: usize, torque| {
            let (phi, dphi) = (est.q[i], est.dq[i]);
            let g = PlanarModel::at(&self.params, plane, phi, dphi).input_gain()[1];
            Tilt { phi, dphi, f: est.disturbance[fi], g, torque }
        };
        [tilt(Plane::Yz, 2, 3, 0), tilt(Plane::Xz, 3, 1, 1)]
    }

    /// The barrier conditions at the estimate as rows in `tau_v`, written into
    /// `out[..row_count()]`; the nominal command only enters the cone's robust margin.
    pub fn rows(&self, est: &Estimate, nominal: &[f64; 3], out: &mut [BarrierRow]) {
        let tilts = self.tilts(est);
        let bound = self.bound.as_ref();
        match &self.shape {
            Shape::Cone => out[0] = cone::row(self.theta_max, &tilts, self.k, bound, nominal),
            Shape::Polygon(p) => p.rows(&tilts, self.k, bound, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_bound_uses_the_lyapunov_solution() {
        // P = int_0^inf e^{L^T t} e^{L t} dt solves L^T P + P L = -I; integrate it directly.
        let l = Matrix3::new(-3.0, 1.0, 0.0, -3.0, 0.0, 1.0, -1.0, 0.0, 0.0);
        let h = 1e-3;
        let step = (l * h).exp();
        let mut e = Matrix3::<f64>::identity();
        let mut p = Matrix3::<f64>::zeros();
        for _ in 0..60_000 {
            let next = step * e;
            // Trapezoid on e^T e.
            p += (e.transpose() * e + next.transpose() * next) * (h / 2.0);
            e = next;
        }
        let norm: f64 = p.symmetric_eigenvalues().amax();
        let bound = ErrorBound::new([3.0, 3.0, 1.0], 0.01, 10.0).unwrap();
        let expected = 2.0 * 0.01 * norm * 10.0;
        assert!((bound.disturbance - expected).abs() < 1e-6 * expected, "{bound:?} vs {expected}");
        assert!((bound.rate - 0.01 * expected).abs() < 1e-8 * expected);
        assert!((bound.tilt - 1e-4 * expected).abs() < 1e-10 * expected);
    }
}
