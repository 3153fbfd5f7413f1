//! `ballbot._ballbot`: the extension module behind the `ballbot` Python package.
//!
//! It runs a Python object with a `step(inp)` method as a controller of a ballbot lockstep,
//! through the `protocol` crate's [`serve`]: the serve loop runs detached from the
//! interpreter (other Python threads keep running) and attaches to it only for each step's
//! call of `step`. Each step's [`protocol::Input`] is handed over as an [`Input`] whose NumPy
//! arrays are made when read, and the answer is a [`Output`] or any 3 floats. [`simulate`]
//! runs the same controller in this process; [`model`] is the robot's model.

mod arrays;
mod in_process;
mod io;
mod model;

use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};
use pyo3::{create_exception, intern};

use io::{Input, Output};
use protocol::{Join, ServeError, serve};

create_exception!(
    ballbot,
    JoinError,
    PyRuntimeError,
    "The controller could not join a run: no run to join (neither `--run <run-id>` nor the \
     supervisor's environment), no live supervisor, no answer, or the supervisor refused it \
     (the message says why, e.g. both protocol versions)."
);

create_exception!(
    ballbot,
    BusError,
    PyRuntimeError,
    "The bus (iceoryx2 shared memory) failed while the controller served a run, or the run's \
     safety filter could not be built from the admission; the message says what."
);

create_exception!(
    ballbot,
    ProtocolError,
    PyTypeError,
    "step() answered something that is not a command: the message says what came back and \
     what was expected (3 floats or a ballbot.Output)."
);

create_exception!(
    ballbot,
    RunError,
    PyRuntimeError,
    "ballbot.simulate() could not complete the run (not the controller's own exception, which \
     propagates as it is): the message says at which step and why."
);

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
/// Anything else is a `ProtocolError` (a TypeError) that says what came back and what was wanted, in that
/// order and briefly, as the supervisor's event text (and so the terminal's fault line) keeps
/// only the first [`bus::samples::TEXT_LEN`] bytes of the report.
fn output_of(answer: &Bound<'_, PyAny>) -> PyResult<protocol::Output> {
    if let Ok(output) = answer.cast::<Output>() {
        return Ok(output.get().0);
    }
    if let Ok(tau_v) = arrays::floats::<3>(answer, "tau_v") {
        return Ok(protocol::Output::torques(tau_v));
    }
    let not_a_command = "not 3 floats or a ballbot.Output";
    if answer.is_none() {
        return Err(ProtocolError::new_err(format!(
            "step() returned None, {not_a_command}: does it end without `return`?"
        )));
    }
    let mut shown = answer.repr()?.to_string();
    if shown.chars().count() > 80 {
        shown = shown.chars().take(77).chain("...".chars()).collect();
    }
    Err(ProtocolError::new_err(format!(
        "step() returned {}, {not_a_command}: {shown}",
        what_is(answer)?
    )))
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
/// standby), else the run on another host listening at `connect` (a zenoh locator such as
/// `tcp/10.0.0.1:7447`, printed by `ballbot run --listen`) with run key `key` (hex; else
/// `BALLBOT_RUN_KEY`), else `--run <run-id>` or `--connect <locator>` in `sys.argv`, else the
/// supervisor's environment.
/// `protocol_version` is the version announced when joining; `describe` (for `ballbot ps`)
/// defaults to the command line. Returns None when the supervisor stops this controller, is
/// gone, or the process gets SIGINT/SIGTERM. Raises `JoinError` if it cannot join, the
/// exception `step` raised (with a note naming the step), `ProtocolError` if `step` returned
/// something else than a command, or `BusError` if the bus fails.
#[pyfunction]
#[pyo3(
    signature = (
        controller, *, run = None, connect = None, key = None,
        protocol_version = protocol::PROTOCOL_VERSION, describe = None
    ),
    text_signature = "(controller, *, run=None, connect=None, key=None, protocol_version=PROTOCOL_VERSION, describe=None)"
)]
fn run(
    py: Python<'_>,
    controller: &Bound<'_, PyAny>,
    run: Option<&str>,
    connect: Option<&str>,
    key: Option<&str>,
    protocol_version: u64,
    describe: Option<String>,
) -> PyResult<()> {
    let step = step_of(controller, "run")?;
    let argv: Vec<String> =
        py.import(intern!(py, "sys"))?.getattr(intern!(py, "argv"))?.extract()?;
    let describe = describe.unwrap_or_else(|| format!("python: {}", argv.join(" ")));
    let join = match (run, connect) {
        (_, Some(locator)) => Join::connect(locator, key, &describe),
        (Some(run), None) => Join::attach(run, &describe),
        (None, None) => Join::from_args_or_env(argv.into_iter().skip(1), &describe),
    };
    let mut join = join.map_err(|e| JoinError::new_err(e.to_string()))?;
    join.protocol_version = protocol_version;
    // NumPy (up to ~150 ms to import) loads now, not in the first step's first array.
    py.import(intern!(py, "numpy"))?;
    let mut controller = PyController { step: step.unbind() };
    match py.detach(|| serve(&mut controller, &join)) {
        Ok(_) => Ok(()),
        Err(ServeError::Join(e)) => Err(JoinError::new_err(e.to_string())),
        Err(ServeError::Bus(e)) => Err(BusError::new_err(e.to_string())),
        Err(ServeError::Safety(e)) => Err(BusError::new_err(e.to_string())),
        Err(ServeError::Link(e)) => Err(JoinError::new_err(e)),
        Err(ServeError::Step { step, source }) => {
            source.add_note(py, format!("ballbot: the controller failed at step {step}"))?;
            Err(source)
        }
    }
}

/// Runs `scenario` (a scenario file) in this process with `controller` as its controller:
/// the in-process runner of `ballbot run --in-process`, the controller's `step` called at
/// every step with the same input it gets in its own process. `duration` [s] replaces the
/// scenario's; `mcap` (a path) also records the run there. Returns a dict of NumPy arrays, one
/// row per step from step 0 (`t`, `q`, `dq`, `tau`, `energy`, `tau_v`, `q_ref`, `dq_ref`,
/// `ddq_ref`, `tau_ff`, `q_hat`, `dq_hat`, `disturbance`) and the run's `summary` (a dict).
/// The exception `step` raises propagates (with a note naming the step); a run that cannot
/// complete raises `RunError`.
#[pyfunction]
#[pyo3(signature = (controller, scenario, duration = None, *, mcap = None, describe = None))]
fn simulate<'py>(
    py: Python<'py>,
    controller: &Bound<'py, PyAny>,
    scenario: std::path::PathBuf,
    duration: Option<f64>,
    mcap: Option<std::path::PathBuf>,
    describe: Option<String>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let step = step_of(controller, "simulate")?;
    let describe = match describe {
        Some(d) => d,
        None => format!("python: {}", controller.get_type().fully_qualified_name()?),
    };
    in_process::simulate(py, step.unbind(), describe, scenario, duration, mcap)
}

/// The bound `step` method of `controller`; else a TypeError naming `function`.
fn step_of<'py>(controller: &Bound<'py, PyAny>, function: &str) -> PyResult<Bound<'py, PyAny>> {
    match controller.getattr(intern!(controller.py(), "step")) {
        Ok(step) if step.is_callable() => Ok(step),
        _ => {
            let kind = controller.get_type().fully_qualified_name()?;
            Err(PyTypeError::new_err(format!(
                "ballbot.{function}() needs an object with a step(inp) method, got {kind}"
            )))
        }
    }
}

/// The extension module `ballbot._ballbot` (the `ballbot` package re-exports it).
#[pymodule]
fn _ballbot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Input>()?;
    m.add_class::<Output>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_submodule(&model::module(m.py())?)?;
    m.add("JoinError", m.py().get_type::<JoinError>())?;
    m.add("BusError", m.py().get_type::<BusError>())?;
    m.add("ProtocolError", m.py().get_type::<ProtocolError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("PROTOCOL_VERSION", protocol::PROTOCOL_VERSION)?;
    Ok(())
}
