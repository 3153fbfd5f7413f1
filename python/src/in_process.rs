//! `ballbot.simulate`: a run in this process with a Python controller, the in-process runner
//! of `ballbot run --in-process` (the `sim` crate's lockstep and stages) with the controller's
//! `step` in place of the scenario's `[controller]`, and its samples back as NumPy arrays.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use bus::samples::{AnySample, Command, Estimate, Header, InstanceId, Reference};
use protocol::{Controller, Session};
use recording::{ChunkCompression, Recorder, RecorderConfig};
use sim::Scenario;
use sim::lockstep::{Hosted, RunError, SampleSink, run_hosting};
use sim::reference::ReferenceSource;
use sim::stages::{HostedController, StageError};

use crate::PyController;

/// The Python controller in the in-process lockstep: each step's input and command are made
/// by the same [`Session`] as in its own process under `protocol::serve`.
struct InProcess<'py> {
    py: Python<'py>,
    controller: PyController,
    session: Session,
}

impl HostedController for InProcess<'_> {
    fn instance(&self) -> InstanceId {
        InstanceId::FIRST_CONTROLLER
    }

    fn take_over(&mut self, _: &Estimate, _: &Reference, _: &[f64; 3]) -> Result<(), StageError> {
        self.session.take_over();
        Ok(())
    }

    fn command(
        &mut self,
        e: &Estimate,
        r: &Reference,
        applied: &[f64; 3],
    ) -> Result<Command, StageError> {
        let hosted = |e: PyErr| StageError::Hosted(Box::new(e));
        // Ctrl-C in a notebook ends the run at the next step.
        self.py.check_signals().map_err(hosted)?;
        let input = self.session.input(*e, *r, *applied);
        let output = self.controller.step(&input).map_err(hosted)?;
        let mut command = self.session.command(&input, &output);
        command.header = Header { sender: self.instance(), ..e.header };
        Ok(command)
    }
}

/// One row per step (step 0 included) of what the run's samples carry.
#[derive(Default)]
struct Rows {
    t: Vec<f64>,
    q: Vec<[f64; 5]>,
    dq: Vec<[f64; 5]>,
    tau: Vec<[f64; 3]>,
    energy: Vec<f64>,
    tau_v: Vec<[f64; 3]>,
    q_hat: Vec<[f64; 5]>,
    dq_hat: Vec<[f64; 5]>,
    disturbance: Vec<[f64; 4]>,
    q_ref: Vec<[f64; 5]>,
    dq_ref: Vec<[f64; 5]>,
    ddq_ref: Vec<[f64; 5]>,
    tau_ff: Vec<[f64; 3]>,
}

/// Collects [`Rows`] and, when asked, records every sample as `ballbot run` does.
struct Collect {
    rows: Rows,
    recorder: Option<Recorder>,
    error: Option<String>,
}

impl SampleSink for Collect {
    fn record<T: bus::Sample>(&mut self, sample: &T) {
        let sample = sample.to_any();
        let r = &mut self.rows;
        match &sample {
            AnySample::Truth(s) => {
                r.t.push(s.header.sim_time);
                r.q.push(s.q);
                r.dq.push(s.dq);
                r.tau.push(s.tau);
                r.energy.push(s.energy);
            }
            AnySample::Measurement(s) => r.tau_v.push(s.applied_tau_v),
            AnySample::Estimate(s) => {
                r.q_hat.push(s.q);
                r.dq_hat.push(s.dq);
                r.disturbance.push(s.disturbance);
            }
            AnySample::Reference(s) => {
                r.q_ref.push(s.q);
                r.dq_ref.push(s.dq);
                r.ddq_ref.push(s.ddq);
                r.tau_ff.push(s.tau_ff);
            }
            _ => {}
        }
        if let Some(recorder) = self.recorder.as_mut().filter(|_| self.error.is_none())
            && let Err(e) = recorder.log(sample)
        {
            self.error = Some(e.to_string());
        }
    }
}

fn table<'py, const N: usize>(py: Python<'py>, rows: &[[f64; N]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), N]).expect("rows of N values")
}

/// What a run returned: its arrays by name and its summary (`summary.json`'s fields).
fn run_dict<'py>(py: Python<'py>, rows: &Rows, summary: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &rows.t))?;
    d.set_item("energy", PyArray1::from_slice(py, &rows.energy))?;
    for (name, value) in [("q", &rows.q), ("dq", &rows.dq), ("q_hat", &rows.q_hat)] {
        d.set_item(name, table(py, value))?;
    }
    for (name, value) in [("dq_hat", &rows.dq_hat), ("q_ref", &rows.q_ref)] {
        d.set_item(name, table(py, value))?;
    }
    d.set_item("dq_ref", table(py, &rows.dq_ref))?;
    d.set_item("ddq_ref", table(py, &rows.ddq_ref))?;
    for (name, value) in [("tau", &rows.tau), ("tau_v", &rows.tau_v), ("tau_ff", &rows.tau_ff)] {
        d.set_item(name, table(py, value))?;
    }
    d.set_item("disturbance", table(py, &rows.disturbance))?;
    let summary = py.import("json")?.call_method1("loads", (summary,))?;
    d.set_item("summary", summary)?;
    Ok(d)
}

/// The scenario file `path` with `duration` [s] instead of its own, validated.
fn load(path: &PathBuf, duration: Option<f64>) -> PyResult<(Scenario, String)> {
    let bad = |e: String| PyValueError::new_err(e);
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("cannot read scenario {}: {e}", path.display())))?;
    let mut scenario = Scenario::parse(&text, path).map_err(|e| bad(e.to_string()))?;
    if let Some(d) = duration {
        scenario.duration_s = d;
    }
    scenario
        .validate()
        .map_err(|m| bad(format!("{}{m}", if duration.is_some() { "duration: " } else { "" })))?;
    Ok((scenario, text))
}

/// Runs `scenario` in this process with `step` as its controller (see `ballbot.simulate`).
pub fn simulate<'py>(
    py: Python<'py>,
    step: Py<PyAny>,
    describe: String,
    path: PathBuf,
    duration: Option<f64>,
    mcap: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let (scenario, text) = load(&path, duration)?;
    let bad = |e: String| PyValueError::new_err(e);
    let admission = protocol::safety::run_admission(
        &scenario.params,
        &scenario.controller.config,
        &scenario.safety,
        scenario.control_period_s,
        scenario.timing.step_deadline_ms / 1e3,
    );
    let session =
        Session::of(&admission).map_err(|e| bad(format!("the run's safety filter: {e}")))?;
    let source = ReferenceSource::plan(&scenario).map_err(|e| bad(e.to_string()))?;
    let recorder = match &mcap {
        Some(file) => {
            let config = RecorderConfig {
                scenario_text: text,
                compression: ChunkCompression::None,
                ..Default::default()
            };
            Some(
                Recorder::create(file, config)
                    .map_err(|e| bad(format!("{}: {e}", file.display())))?,
            )
        }
        None => None,
    };
    py.import("numpy")?;
    let controller = PyController { step };
    let hosted = Hosted { controller: Box::new(InProcess { py, controller, session }), describe };
    let mut sink = Collect { rows: Rows::default(), recorder, error: None };
    let result = run_hosting(&scenario, source, Some(hosted), &mut sink);
    if let Some(recorder) = sink.recorder.take() {
        recorder.finish().map_err(|e| bad(format!("writing the MCAP file: {e}")))?;
    }
    if let Some(e) = sink.error {
        return Err(bad(format!("writing the MCAP file: {e}")));
    }
    let summary = match result {
        Ok(summary) => summary,
        Err(RunError::Ended { source, .. }) => return Err(run_error(py, *source)),
        Err(e) => return Err(run_error(py, e)),
    };
    let summary = serde_json::to_string(&summary).map_err(|e| bad(e.to_string()))?;
    run_dict(py, &sink.rows, &summary)
}

/// The Python exception of a run that ended: the controller's own exception (with a note
/// naming the step), else a `ballbot.RunError` with the runner's message.
fn run_error(py: Python<'_>, e: RunError) -> PyErr {
    if let RunError::Stage { step, source: StageError::Hosted(error) } = e {
        return match error.downcast::<PyErr>() {
            Ok(error) => {
                let note = format!("ballbot: the controller failed at step {step}");
                match error.add_note(py, note) {
                    Ok(()) => *error,
                    Err(failed) => failed,
                }
            }
            Err(other) => crate::RunError::new_err(other.to_string()),
        };
    }
    crate::RunError::new_err(e.to_string())
}
