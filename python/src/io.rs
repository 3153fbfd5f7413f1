//! `ballbot.Input` and `ballbot.Output`: what a controller's `step` receives and answers.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::{floats, floats_or, vector};
use crate::model::Params;
use protocol::Limits;

/// What the controller receives at one step: the estimate, the reference, the torque applied
/// over the last interval, and the run's period, limits and robot. Read-only; every array
/// attribute is a new `float64` NumPy array on each access.
///
/// A run makes them; for a unit test of a `step`, make one with keyword arguments (every one
/// optional: zeros, step 0, `time = step * period`, the paper's period 1 ms, `theta_max` 0.1
/// rad, `tau_max` 10 N m, the robot `Params()` and its `Omega`).
#[pyclass(frozen, module = "ballbot", name = "Input")]
pub struct Input(pub protocol::Input);

#[pymethods]
impl Input {
    #[new]
    #[pyo3(signature = (
        *, step = 0, time = None, q_hat = None, dq_hat = None, disturbance = None, q_ref = None,
        dq_ref = None, ddq_ref = None, tau_ff = None, applied_tau_v = None, period = 1e-3,
        theta_max = 0.1, tau_max = 10.0, params = None, taking_over = false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        step: u64,
        time: Option<f64>,
        q_hat: Option<&Bound<'_, PyAny>>,
        dq_hat: Option<&Bound<'_, PyAny>>,
        disturbance: Option<&Bound<'_, PyAny>>,
        q_ref: Option<&Bound<'_, PyAny>>,
        dq_ref: Option<&Bound<'_, PyAny>>,
        ddq_ref: Option<&Bound<'_, PyAny>>,
        tau_ff: Option<&Bound<'_, PyAny>>,
        applied_tau_v: Option<&Bound<'_, PyAny>>,
        period: f64,
        theta_max: f64,
        tau_max: f64,
        params: Option<Params>,
        taking_over: bool,
    ) -> PyResult<Self> {
        if !(period.is_finite() && period > 0.0) {
            return Err(PyValueError::new_err(format!(
                "Input: period must be > 0 s, got {period}"
            )));
        }
        let params = params.map_or_else(model::Params::default, |p| p.0);
        let omega = model::omega::omega(&params);
        let time = time.unwrap_or(step as f64 * period);
        let header = bus::samples::Header { step, sim_time: time, ..Default::default() };
        Ok(Self(protocol::Input {
            step,
            time,
            estimate: bus::samples::Estimate {
                header,
                q: floats_or(q_hat, "q_hat", [0.0; 5])?,
                dq: floats_or(dq_hat, "dq_hat", [0.0; 5])?,
                disturbance: floats_or(disturbance, "disturbance", [0.0; 4])?,
            },
            reference: bus::samples::Reference {
                header,
                q: floats_or(q_ref, "q_ref", [0.0; 5])?,
                dq: floats_or(dq_ref, "dq_ref", [0.0; 5])?,
                ddq: floats_or(ddq_ref, "ddq_ref", [0.0; 5])?,
                tau_ff: floats_or(tau_ff, "tau_ff", [0.0; 3])?,
                // No obstacles near: a constructed input tests a law, not the room.
                ..Default::default()
            },
            applied_tau_v: floats_or(applied_tau_v, "applied_tau_v", [0.0; 3])?,
            limits: Limits {
                period,
                theta_max,
                tau_max,
                omega: std::array::from_fn(|i| omega[(i / 3, i % 3)]),
                params,
            },
            taking_over,
        }))
    }

    /// The lockstep step `k`.
    #[getter]
    fn step(&self) -> u64 {
        self.0.step
    }

    /// Simulated time `t_k = k T` [s].
    #[getter]
    fn time(&self) -> f64 {
        self.0.time
    }

    /// Control period `T` [s].
    #[getter]
    fn period(&self) -> f64 {
        self.0.limits.period
    }

    /// Tilt bound `theta_max` of the cone `phi_x^2 + phi_y^2 <= theta_max^2` [rad].
    #[getter]
    fn theta_max(&self) -> f64 {
        self.0.limits.theta_max
    }

    /// Wheel torque limit `|tau_i| <= tau_max` [N m]: a command over it is refused.
    #[getter]
    fn tau_max(&self) -> f64 {
        self.0.limits.tau_max
    }

    /// True at the first step of a controller that replaces another one (a swap or a
    /// restart): start internal states from this step's values so the take-over does not jump.
    #[getter]
    fn taking_over(&self) -> bool {
        self.0.taking_over
    }

    /// Estimated `q = [x, y, phi_x, phi_y, phi_z]` [m, rad], shape (5,).
    #[getter]
    fn q_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.estimate.q)
    }

    /// Estimated `q'` [m/s, rad/s], shape (5,).
    #[getter]
    fn dq_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.estimate.dq)
    }

    /// The ESO's total disturbances `[f_x, f_phi_y, f_y, f_phi_x]` [m/s^2, rad/s^2], shape (4,).
    #[getter]
    fn disturbance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.estimate.disturbance)
    }

    /// Reference `q_r`, shape (5,).
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.reference.q)
    }

    /// Reference `q_r'`, shape (5,).
    #[getter]
    fn dq_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.reference.dq)
    }

    /// Reference `q_r''`, shape (5,).
    #[getter]
    fn ddq_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.reference.ddq)
    }

    /// Feedforward virtual torques `[tau_x, tau_y, tau_z]` of the reference [N m], shape (3,).
    #[getter]
    fn tau_ff<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.reference.tau_ff)
    }

    /// Virtual torques the plant applied over the last interval [N m] (zero at step 0),
    /// shape (3,).
    #[getter]
    fn applied_tau_v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.applied_tau_v)
    }

    /// The run's robot: Table 1 with the scenario's `[params]` (a `ballbot.model.Params`), to
    /// design gains on the robot actually controlled.
    #[getter]
    fn params(&self) -> Params {
        Params(self.0.limits.params)
    }

    /// `Omega`, shape (3, 3): wheel torques `tau = omega @ tau_v`.
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_slice(py, &self.0.limits.omega).reshape([3, 3])
    }

    fn __repr__(&self) -> String {
        let i = &self.0;
        format!(
            "Input(step={}, time={}, taking_over={}, q_hat={:?}, q_ref={:?})",
            i.step,
            i.time,
            if i.taking_over { "True" } else { "False" },
            i.estimate.q,
            i.reference.q,
        )
    }
}

/// A controller's answer: the virtual torques `tau_v = [tau_x, tau_y, tau_z]` [N m], the
/// controller's own `flags` (bits below 63; bit 63 is reserved), and optional diagnostics for
/// the log: the torques before any safety filter (`nominal_tau_v`, default `tau_v`) and the
/// barrier value `h` (default: at the estimate).
#[pyclass(frozen, module = "ballbot", name = "Output")]
pub struct Output(pub protocol::Output);

#[pymethods]
impl Output {
    #[new]
    #[pyo3(signature = (tau_v, flags = 0, nominal_tau_v = None, barrier = None))]
    fn new(
        tau_v: &Bound<'_, PyAny>,
        flags: u64,
        nominal_tau_v: Option<&Bound<'_, PyAny>>,
        barrier: Option<f64>,
    ) -> PyResult<Self> {
        if flags & bus::samples::command_flags::IDLE != 0 {
            return Err(PyValueError::new_err("Output flags: bit 63 is reserved"));
        }
        let tau_v = floats(tau_v, "Output: tau_v")?;
        let nominal_tau_v =
            nominal_tau_v.map(|n| floats(n, "Output: nominal_tau_v")).transpose()?;
        Ok(Self(protocol::Output { tau_v, tau: None, nominal_tau_v, barrier, flags }))
    }

    /// Commanded virtual torques `[tau_x, tau_y, tau_z]` [N m], shape (3,).
    #[getter]
    fn tau_v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.tau_v)
    }

    /// The controller's flags.
    #[getter]
    fn flags(&self) -> u64 {
        self.0.flags
    }

    /// The torques before any safety filter, shape (3,), or None (then `tau_v`).
    #[getter]
    fn nominal_tau_v<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.0.nominal_tau_v.map(|n| vector(py, &n))
    }

    /// The barrier value `h`, or None (then at the estimate).
    #[getter]
    fn barrier(&self) -> Option<f64> {
        self.0.barrier
    }

    fn __repr__(&self) -> String {
        let o = &self.0;
        let none = |v: Option<String>| v.unwrap_or_else(|| "None".to_owned());
        format!(
            "Output(tau_v={:?}, flags={}, nominal_tau_v={}, barrier={})",
            o.tau_v,
            o.flags,
            none(o.nominal_tau_v.map(|t| format!("{t:?}"))),
            none(o.barrier.map(|b| format!("{b:?}"))),
        )
    }
}
