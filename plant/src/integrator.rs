//! Classic fixed-step fourth-order Runge-Kutta for the 3D model.

use model::eom::{Dynamics, State, Terms};
use nalgebra::{Vector3, Vector5};

/// One RK4 step of length `h` with constant wheel torques `tau` and extra generalised forces
/// `f_ext(state, t_offset)` (evaluated at each stage, `t_offset` in `[0, h]`).
pub fn rk4_step(
    dynamics: &Dynamics,
    state: &State,
    tau: &Vector3<f64>,
    h: f64,
    f_ext: impl Fn(&State, f64) -> Vector5<f64>,
) -> State {
    rk4_step_from(dynamics, state, &dynamics.terms(state), tau, h, f_ext)
}

/// [`rk4_step`] from a state whose `M`, `N` and `J` are known (`start`, as
/// [`Dynamics::terms`] gives them): the first stage does not evaluate them again.
pub fn rk4_step_from(
    dynamics: &Dynamics,
    state: &State,
    start: &Terms,
    tau: &Vector3<f64>,
    h: f64,
    f_ext: impl Fn(&State, f64) -> Vector5<f64>,
) -> State {
    let deriv = |s: &State, t: f64| (s.dq, dynamics.acceleration(s, tau, &f_ext(s, t)));
    let shift = |k: &(Vector5<f64>, Vector5<f64>), a: f64| State {
        q: state.q + k.0 * a,
        dq: state.dq + k.1 * a,
    };
    let k1 = (state.dq, start.acceleration(tau, &f_ext(state, 0.0)));
    let k2 = deriv(&shift(&k1, h / 2.0), h / 2.0);
    let k3 = deriv(&shift(&k2, h / 2.0), h / 2.0);
    let k4 = deriv(&shift(&k3, h), h);
    State {
        q: state.q + (k1.0 + (k2.0 + k3.0) * 2.0 + k4.0) * (h / 6.0),
        dq: state.dq + (k1.1 + (k2.1 + k3.1) * 2.0 + k4.1) * (h / 6.0),
    }
}
