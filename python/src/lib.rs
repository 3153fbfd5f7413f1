//! `ballbot._ballbot`: the extension module behind the `ballbot` Python package.
//!
//! It runs a Python object with a `step(inp)` method as a controller of a ballbot lockstep,
//! through the `protocol` crate's [`serve`]: the serve loop runs detached from the
//! interpreter (other Python threads keep running) and attaches to it only for each step's
//! call of `step`. Each step's [`protocol::Input`] is handed over as an [`Input`] whose NumPy
//! arrays are made when read, and the answer is a [`Output`] or any sequence of 3 floats.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};
use pyo3::{create_exception, intern};

use protocol::{Join, ServeError, serve};

create_exception!(
    ballbot,
    JoinError,
    PyRuntimeError,
    "The controller could not join a run: no run to join (neither `--run <run-id>` nor the \
     supervisor's environment), no live supervisor, no answer, or the supervisor refused it \
     (the message says why, e.g. both protocol versions)."
);

/// What the controller receives at one step: the estimate, the reference, the torque applied
/// over the last interval, and the run's period and limits. Read-only; every array attribute
/// is a new `float64` NumPy array on each access.
#[pyclass(frozen, module = "ballbot", name = "Input")]
pub struct Input(protocol::Input);

#[pymethods]
impl Input {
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
pub struct Output(protocol::Output);

#[pymethods]
impl Output {
    #[new]
    #[pyo3(signature = (tau_v, flags = 0, nominal_tau_v = None, barrier = None))]
    fn new(
        tau_v: [f64; 3],
        flags: u64,
        nominal_tau_v: Option<[f64; 3]>,
        barrier: Option<f64>,
    ) -> PyResult<Self> {
        if flags & bus::samples::command_flags::IDLE != 0 {
            return Err(PyValueError::new_err("Output flags: bit 63 is reserved"));
        }
        Ok(Self(protocol::Output { tau_v, tau: None, nominal_tau_v, barrier, flags }))
    }

    /// Commanded virtual torques `(tau_x, tau_y, tau_z)` [N m].
    #[getter]
    fn tau_v(&self) -> [f64; 3] {
        self.0.tau_v
    }

    /// The controller's flags.
    #[getter]
    fn flags(&self) -> u64 {
        self.0.flags
    }

    /// The torques before any safety filter, or None (then `tau_v`).
    #[getter]
    fn nominal_tau_v(&self) -> Option<[f64; 3]> {
        self.0.nominal_tau_v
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

/// The Python controller: its bound `step` method, called once per step.
struct PyController {
    step: Py<PyAny>,
}

impl protocol::Controller for PyController {
    type Error = PyErr;

    fn step(&mut self, input: &protocol::Input) -> PyResult<protocol::Output> {
        Python::attach(|py| {
            let answer = self.step.bind(py).call1((Input(*input),))?;
            output_of(&answer)
        })
    }
}

/// The [`protocol::Output`] of what `step` returned: an [`Output`], or 3 floats (`tau_v`).
/// Anything else is a TypeError that says what came back and what was expected, in that
/// order and briefly, as the supervisor's event text (and so the terminal's fault line) keeps
/// only the first [`bus::samples::TEXT_LEN`] bytes of the report.
fn output_of(answer: &Bound<'_, PyAny>) -> PyResult<protocol::Output> {
    if let Ok(output) = answer.cast::<Output>() {
        return Ok(output.get().0);
    }
    if let Ok(tau_v) = answer.extract::<[f64; 3]>() {
        return Ok(protocol::Output::torques(tau_v));
    }
    let expected = "expected 3 floats or a ballbot.Output";
    if answer.is_none() {
        return Err(PyTypeError::new_err(format!(
            "step() returned None, {expected}: does it end without `return`?"
        )));
    }
    let mut shown = answer.repr()?.to_string();
    if shown.chars().count() > 80 {
        shown = shown.chars().take(77).chain("...".chars()).collect();
    }
    Err(PyTypeError::new_err(format!("step() returned {}, {expected}: {shown}", what_is(answer)?)))
}

/// What a wrong answer of `step` is: its type, and for a sequence of another length than 3 that
/// length (`list of 2`), for one of 3 its first item that is not a float (`tuple whose item 1
/// is str`).
fn what_is(answer: &Bound<'_, PyAny>) -> PyResult<String> {
    let kind = answer.get_type().fully_qualified_name()?.to_string();
    if answer.is_instance_of::<PyString>() || answer.is_instance_of::<PyBytes>() {
        return Ok(kind);
    }
    let Ok(len) = answer.len() else { return Ok(kind) };
    if len != 3 {
        return Ok(format!("{kind} of {len}"));
    }
    for i in 0..3 {
        let Ok(item) = answer.get_item(i) else { return Ok(kind) };
        if item.extract::<f64>().is_err() {
            let item_kind = item.get_type().fully_qualified_name()?;
            return Ok(format!("{kind} whose item {i} is {item_kind}"));
        }
    }
    Ok(kind)
}

/// Runs `controller` as a controller of a ballbot run until the supervisor stops it.
///
/// `controller` is any object with a `step(inp)` method that takes a `ballbot.Input` and
/// returns a `ballbot.Output` or 3 floats (`tau_v`). The run is `run` if given (attach as a
/// standby), else `--run <run-id>` in `sys.argv`, else the supervisor's environment.
/// `protocol_version` is the version announced when joining; `describe` (for `ballbot ps`)
/// defaults to the command line. Returns None when the supervisor stops this controller, is
/// gone, or the process gets SIGINT/SIGTERM. Raises `JoinError` if it cannot join, the
/// exception `step` raised (with a note naming the step), or RuntimeError if the bus fails.
#[pyfunction]
#[pyo3(
    signature = (
        controller, *, run = None, protocol_version = protocol::PROTOCOL_VERSION, describe = None
    ),
    text_signature = "(controller, *, run=None, protocol_version=PROTOCOL_VERSION, describe=None)"
)]
fn run(
    py: Python<'_>,
    controller: &Bound<'_, PyAny>,
    run: Option<&str>,
    protocol_version: u64,
    describe: Option<String>,
) -> PyResult<()> {
    let step = match controller.getattr(intern!(py, "step")) {
        Ok(step) if step.is_callable() => step,
        _ => {
            let kind = controller.get_type().fully_qualified_name()?;
            return Err(PyTypeError::new_err(format!(
                "ballbot.run() needs an object with a step(inp) method, got {kind}"
            )));
        }
    };
    let argv: Vec<String> =
        py.import(intern!(py, "sys"))?.getattr(intern!(py, "argv"))?.extract()?;
    let describe = describe.unwrap_or_else(|| format!("python: {}", argv.join(" ")));
    let join = match run {
        Some(run) => Join::attach(run, &describe),
        None => Join::from_args_or_env(argv.into_iter().skip(1), &describe),
    };
    let mut join = join.map_err(|e| JoinError::new_err(e.to_string()))?;
    join.protocol_version = protocol_version;
    // NumPy (up to ~150 ms to import) loads now, not in the first step's first array.
    py.import(intern!(py, "numpy"))?;
    let mut controller = PyController { step: step.unbind() };
    match py.detach(|| serve(&mut controller, &join)) {
        Ok(_) => Ok(()),
        Err(ServeError::Join(e)) => Err(JoinError::new_err(e.to_string())),
        Err(ServeError::Bus(e)) => Err(PyRuntimeError::new_err(e.to_string())),
        Err(ServeError::Safety(e)) => Err(PyRuntimeError::new_err(e.to_string())),
        Err(ServeError::Step { step, source }) => {
            source.add_note(py, format!("ballbot: the controller failed at step {step}"))?;
            Err(source)
        }
    }
}

/// The extension module `ballbot._ballbot` (the `ballbot` package re-exports it).
#[pymodule]
fn _ballbot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Input>()?;
    m.add_class::<Output>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add("JoinError", m.py().get_type::<JoinError>())?;
    m.add("PROTOCOL_VERSION", protocol::PROTOCOL_VERSION)?;
    Ok(())
}
