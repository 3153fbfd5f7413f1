//! The full 3D Euler-Lagrange model `M(q) q'' + N(q, q') = J(q)^T tau` (paper Eq. 4-9).
//!
//! `M`, `N` and `J` are derived symbolically from the Lagrangian of paper Section 2.2 by
//! `model/derive/derive_eom.py` (sympy), which writes `generated`; nothing is linearised or
//! dropped. The conventions are those of the crate root: `q = [x, y, phi_x, phi_y, phi_z]`,
//! `R = Rz(phi_z) Ry(phi_y) Rx(phi_x)`, body CoM at ball centre `+ R [0, 0, l]`, ball angular
//! velocity `[-y'/r_b, x'/r_b, 0]`, wheel speeds `xi' = J(q) q'` with
//! `xi_i' = (r_b / r_w) n_i . (R^T w_ball - w_body)`. `N = M'(q) q' - dT/dq + dV/dq` holds the
//! Coriolis, centrifugal and gravity terms; `tau` are the real wheel torques (the motor acts
//! between wheel and body, so its power is `tau . xi'` and the generalised force is `J^T tau`).

mod generated;

use crate::Params;
use nalgebra::{Matrix3x5, Matrix5, Vector3, Vector5};

/// The parameter combinations the generated code reads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coefficients {
    m_a: f64,
    m_b: f64,
    j_b: f64,
    j_ax: f64,
    j_ay: f64,
    j_az: f64,
    j_w: f64,
    r_b: f64,
    r_w: f64,
    l: f64,
    g: f64,
    ca: f64,
    sa: f64,
    cb: [f64; 3],
    sb: [f64; 3],
}

impl Coefficients {
    fn new(p: &Params) -> Self {
        let (sa, ca) = p.alpha().sin_cos();
        let angle = |i: usize| (i as f64 * p.beta()).sin_cos();
        Self {
            m_a: p.m_a,
            m_b: p.m_b,
            j_b: p.j_b,
            j_ax: p.j_ax,
            j_ay: p.j_ay,
            j_az: p.j_az,
            j_w: p.j_w,
            r_b: p.r_b,
            r_w: p.r_w,
            l: p.l,
            g: p.g,
            ca,
            sa,
            cb: [angle(0).1, angle(1).1, angle(2).1],
            sb: [angle(0).0, angle(1).0, angle(2).0],
        }
    }
}

/// Outputs of [`generated::dynamics`] (row-major arrays; `m` upper triangle only).
#[derive(Default)]
pub(crate) struct OutDynamics {
    m: [[f64; 5]; 5],
    n: [f64; 5],
    j: [[f64; 5]; 3],
}

/// Outputs of [`generated::kinematics`].
#[derive(Default)]
pub(crate) struct OutKinematics {
    jw: [[f64; 5]; 3],
    jr: [[f64; 5]; 3],
}

/// Outputs of [`generated::energy`].
#[derive(Default)]
pub(crate) struct OutEnergy {
    kinetic: f64,
    potential: f64,
}

/// Generalised coordinates and velocities of the robot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// `q = [x, y, phi_x, phi_y, phi_z]` \[m, m, rad, rad, rad\].
    pub q: Vector5<f64>,
    /// `q'`.
    pub dq: Vector5<f64>,
}

/// `M`, `N` and `J` at one state (Eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Terms {
    /// Mass matrix `M(q)` (symmetric positive definite).
    pub m: Matrix5<f64>,
    /// Bias `N(q, q')`: Coriolis, centrifugal and gravity terms.
    pub n: Vector5<f64>,
    /// Wheel Jacobian `J(q) = d xi' / d q'` (Eq. 8).
    pub j: Matrix3x5<f64>,
}

impl Terms {
    /// Generalised accelerations `q'' = M^-1 (J^T tau + f_ext - N)` (Eq. 9) at the state these
    /// terms were evaluated at, for wheel torques `tau` and extra generalised forces `f_ext`:
    /// [`Dynamics::acceleration`] without evaluating `M`, `N` and `J` again.
    pub fn acceleration(&self, tau: &Vector3<f64>, f_ext: &Vector5<f64>) -> Vector5<f64> {
        let rhs = self.j.transpose() * tau + f_ext - self.n;
        solve_spd(&self.m, &rhs)
    }
}

/// Solves `M x = b` for the symmetric positive definite 5 x 5 mass matrix by an unrolled
/// Cholesky factorisation (a fixed-size loop the compiler flattens; this is the integrator's
/// inner loop).
fn solve_spd(m: &Matrix5<f64>, b: &Vector5<f64>) -> Vector5<f64> {
    let mut l = [[0.0f64; 5]; 5];
    for j in 0..5 {
        let mut d = m[(j, j)];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        debug_assert!(d > 0.0, "M(q) must be positive definite");
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..5 {
            let mut v = m[(i, j)];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v / d;
        }
    }
    let mut y = [0.0f64; 5];
    for i in 0..5 {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i][k] * y[k];
        }
        y[i] = v / l[i][i];
    }
    let mut x = Vector5::zeros();
    for i in (0..5).rev() {
        let mut v = y[i];
        for k in i + 1..5 {
            v -= l[k][i] * x[k];
        }
        x[i] = v / l[i][i];
    }
    x
}

/// Velocity Jacobians of the body at one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyJacobians {
    /// `d w_body / d q'`: body angular velocity in body axes.
    pub angular: Matrix3x5<f64>,
    /// `d (R' e_z) / d q'`: velocity, relative to the ball centre, of the body point at unit
    /// height on the body's axis (a point at height h moves with `v_ball + h * angular_point`).
    pub axis_point: Matrix3x5<f64>,
}

/// The 3D model of one robot: evaluates `M`, `N`, `J`, energy and accelerations.
#[derive(Clone, Copy, Debug)]
pub struct Dynamics {
    params: Params,
    coefficients: Coefficients,
}

impl Dynamics {
    /// The model of a robot with these (validated) parameters.
    pub fn new(params: &Params) -> Self {
        Self { params: *params, coefficients: Coefficients::new(params) }
    }

    /// The robot's parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// `M(q)`, `N(q, q')` and `J(q)` (Eq. 9).
    pub fn terms(&self, state: &State) -> Terms {
        let mut out = OutDynamics::default();
        generated::dynamics(&self.coefficients, &state.q.into(), &state.dq.into(), &mut out);
        let mut m = Matrix5::from_fn(|i, j| out.m[i.min(j)][i.max(j)]);
        m.fill_lower_triangle_with_upper_triangle();
        Terms { m, n: out.n.into(), j: Matrix3x5::from_fn(|i, k| out.j[i][k]) }
    }

    /// Generalised accelerations `q'' = M^-1 (J^T tau + f_ext - N)` for wheel torques `tau` and
    /// extra generalised forces `f_ext` (pushes, friction).
    pub fn acceleration(
        &self,
        state: &State,
        tau: &Vector3<f64>,
        f_ext: &Vector5<f64>,
    ) -> Vector5<f64> {
        self.terms(state).acceleration(tau, f_ext)
    }

    /// Body velocity Jacobians at `q`, for applying pushes and body friction.
    pub fn body_jacobians(&self, q: &Vector5<f64>) -> BodyJacobians {
        let mut out = OutKinematics::default();
        generated::kinematics(&self.coefficients, &(*q).into(), &mut out);
        BodyJacobians {
            angular: Matrix3x5::from_fn(|i, k| out.jw[i][k]),
            axis_point: Matrix3x5::from_fn(|i, k| out.jr[i][k]),
        }
    }

    /// Kinetic and potential energy `(T, V)` (Eq. 5-7; `V = 0` with the body upright at rest
    /// is `m_a g l`, the potential of the CoM above the ball centre).
    pub fn energies(&self, state: &State) -> (f64, f64) {
        let mut out = OutEnergy::default();
        generated::energy(&self.coefficients, &state.q.into(), &state.dq.into(), &mut out);
        (out.kinetic, out.potential)
    }

    /// Total mechanical energy `T + V`.
    pub fn energy(&self, state: &State) -> f64 {
        let (t, v) = self.energies(state);
        t + v
    }
}
