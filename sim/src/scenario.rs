//! Scenario files: everything a run needs, in one TOML document.
//!
//! ```toml
//! name = "rest_to_rest"
//! duration_s = 20.0
//! control_period_s = 0.001
//! [params]        # Table 1 overrides (model::Params)
//! [plant]         # plant::PlantConfig
//! [estimator]     # estimator::EstimatorConfig
//! [controller]    # controller::ControllerConfig, or exec = [...] / fmu = "c.fmu": an external one
//! [planner]       # planner::PlannerConfig; without it the reference holds the start pose
//! [timing]        # deadlines and the policy on a miss
//! [[events]]      # scheduled controller swaps (to a law, an exec controller or an FMU)
//! ```

pub use crate::controller_section::ControllerSection;
use controller::config::SafetyConfig;
use controller::safety::TiltFilter;
use controller::{ControlError, Controller, ControllerConfig, Law};
use estimator::{Estimator, EstimatorConfig};
use model::Params;
pub use plant::FmuConfig;
use plant::PlantConfig;
use plant::fmu_config::deserialize_fmu;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A whole run: robot, components, timing and scheduled events.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name used for output files and logs.
    pub name: String,
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Control period: one lockstep step \[s\].
    #[serde(default = "default_period")]
    pub control_period_s: f64,
    /// Robot parameters (Table 1 unless overridden).
    #[serde(default)]
    pub params: Params,
    /// Plant settings.
    #[serde(default)]
    pub plant: PlantConfig,
    /// Estimator settings.
    #[serde(default)]
    pub estimator: EstimatorConfig,
    /// Controller settings, and the run's first controller.
    #[serde(default)]
    pub controller: ControllerSection,
    /// Planning problem; `None` holds the start pose as the reference.
    #[serde(default)]
    pub planner: Option<planner::PlannerConfig>,
    /// The safety filter of every controller's commands (`[safety] filter`).
    #[serde(default)]
    pub safety: SafetyConfig,
    /// Deadlines and what to do on a miss.
    #[serde(default)]
    pub timing: TimingConfig,
    /// Scheduled controller swaps.
    #[serde(default)]
    pub events: Vec<ScheduledSwap>,
    /// Faults injected into the built-in controller (tests of the lockstep's fault handling).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<crate::faults::InjectedFault>,
}

/// How a controller process is made.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSpec {
    /// A built-in law (`ballbot node controller --law ...`).
    Law(Law),
    /// An external program.
    Exec(ExecSpec),
    /// A controller FMU (`ballbot node controller --fmu ...`, see [`crate::fmu_controller`]).
    Fmu(FmuConfig),
}

impl ControllerSpec {
    /// `hsmc-eso`, or the command line.
    pub fn describe(&self) -> String {
        match self {
            ControllerSpec::Law(law) => law.name().to_owned(),
            ControllerSpec::Exec(exec) => exec.argv.join(" "),
            ControllerSpec::Fmu(fmu) => format!("fmu {}", fmu.path.display()),
        }
    }

    /// The built-in law, if this is one.
    pub fn law(&self) -> Option<Law> {
        match self {
            ControllerSpec::Law(law) => Some(*law),
            ControllerSpec::Exec(_) | ControllerSpec::Fmu(_) => None,
        }
    }
}

/// An external controller's command line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecSpec {
    /// Program and arguments (the program is looked up in `PATH` unless it has a slash).
    pub argv: Vec<String>,
    /// Its working directory; the supervisor's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cwd: Option<PathBuf>,
}

fn default_period() -> f64 {
    0.001
}

/// What the supervisor does when a stage misses its deadline or a command is refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MissPolicy {
    /// Stop the run with an error.
    Abort,
    /// Apply the last accepted command again.
    Hold,
    /// Let the supervisor's own fallback controller command the step.
    #[default]
    Fallback,
}

/// Deadlines (wall time) of each step and the policy on a miss.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimingConfig {
    /// Wall-time budget from a step's tick to its command \[ms\].
    pub step_deadline_ms: f64,
    /// Wall-time budget for a component to start and join the run \[ms\].
    pub startup_deadline_ms: f64,
    /// What to do on a miss.
    pub policy: MissPolicy,
    /// The law of the supervisor's fallback controller.
    pub fallback_law: Law,
    /// Restarts of a dying component before the run gives up.
    pub max_restarts: u32,
    /// In process, count a controller step that took longer than `step_deadline_ms` of wall
    /// time as late, and make the slow faults sleep. Off by default: in process a step is late
    /// when its injected slow faults add up to more than the deadline, in simulated terms, so
    /// that a run repeats bit for bit on a loaded machine.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub in_process_wall_deadline: bool,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            step_deadline_ms: 100.0,
            startup_deadline_ms: 10_000.0,
            policy: MissPolicy::Fallback,
            fallback_law: Law::Lqr3d,
            max_restarts: 3,
            in_process_wall_deadline: false,
        }
    }
}

/// A controller swap at a scheduled time: to a built-in law (`controller`), an external
/// controller (`exec`) or a controller FMU (`fmu`), exactly one of them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduledSwap {
    /// Simulated time of the switch \[s\].
    pub at: f64,
    /// The law of the new controller (other settings as in `[controller]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<Law>,
    /// The command line of an external controller (as `[controller] exec`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exec: Option<Vec<String>>,
    /// A controller FMU (as `[controller] fmu`: a path or a table).
    #[serde(
        default,
        deserialize_with = "deserialize_fmu",
        skip_serializing_if = "Option::is_none"
    )]
    pub fmu: Option<FmuConfig>,
}

impl ScheduledSwap {
    /// The controller it swaps to (validated: exactly one of `controller`, `exec`, `fmu`).
    pub fn spec(&self) -> ControllerSpec {
        match (&self.controller, &self.exec, &self.fmu) {
            (_, Some(argv), _) => ControllerSpec::Exec(ExecSpec { argv: argv.clone(), cwd: None }),
            (_, None, Some(fmu)) => ControllerSpec::Fmu(fmu.clone()),
            (Some(law), None, None) => ControllerSpec::Law(*law),
            (None, None, None) => ControllerSpec::Law(Law::default()),
        }
    }
}

/// A scenario file that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error, with line and column.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A value is out of its physical or logical range.
    #[error("{path}: invalid value: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        message: String,
    },
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scenario text; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column) =
                e.span().map(|span| line_column(text, span.start)).unwrap_or((1, 1));
            ScenarioError::Syntax {
                path: path.to_path_buf(),
                line,
                column,
                message: e.message().to_string(),
            }
        })?;
        scenario
            .validate()
            .map_err(|message| ScenarioError::Invalid { path: path.to_path_buf(), message })?;
        Ok(scenario)
    }

    /// Checks every section, naming the offending field, and builds the estimator and each
    /// built-in controller of the run once (a period a law cannot be discretised at is refused).
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(format!("{name} = {v} must be > 0")) }
        };
        positive("duration_s", self.duration_s)?;
        positive("control_period_s", self.control_period_s)?;
        if self.control_period_s > self.duration_s {
            return Err(format!(
                "control_period_s = {} must be <= duration_s = {}",
                self.control_period_s, self.duration_s
            ));
        }
        if self.steps() > MAX_STEPS {
            return Err(format!(
                "duration_s = {} at control_period_s = {} is {} steps, more than {MAX_STEPS}",
                self.duration_s,
                self.control_period_s,
                self.steps()
            ));
        }
        within_an_hour("timing.step_deadline_ms", self.timing.step_deadline_ms)?;
        within_an_hour("timing.startup_deadline_ms", self.timing.startup_deadline_ms)?;
        self.params.validate().map_err(|e| format!("params: {e}"))?;
        self.plant.validate(self.control_period_s).map_err(|e| e.to_string())?;
        self.estimator.validate().map_err(|e| format!("estimator: {e}"))?;
        self.controller.config.validate().map_err(|e| format!("controller: {e}"))?;
        self.safety.validate().map_err(|e| e.to_string())?;
        validate_exec("controller.exec", self.controller.exec.as_deref())?;
        if let Some(fmu) = &self.controller.fmu {
            if self.controller.exec.is_some() {
                return Err("controller: set one of `exec` and `fmu`, not both".into());
            }
            crate::fmu_controller::validate("controller.fmu", fmu)?;
        }
        if self.controller.remote
            && (self.controller.exec.is_some() || self.controller.fmu.is_some())
        {
            return Err("controller: `remote = true` makes the remote controller the first one; \
                        set it or `exec`/`fmu`, not both"
                .into());
        }
        if let Some(planner) = &self.planner {
            planner.validate().map_err(|e| format!("planner: {e}"))?;
            let cycle = self.control_period_s * planner.replan_rate_hz;
            if planner.replan && ((1.0 / cycle).round() - 1.0 / cycle).abs() > 1e-9 / cycle {
                return Err(format!(
                    "planner.replan_rate_hz = {} Hz is not a whole number of control periods \
                     of {} s",
                    planner.replan_rate_hz, self.control_period_s
                ));
            }
        }
        for (i, swap) in self.events.iter().enumerate() {
            if !(swap.at.is_finite() && swap.at >= 0.0 && swap.at < self.duration_s) {
                return Err(format!("events[{i}].at = {} must lie in [0, duration_s)", swap.at));
            }
            let set = [swap.controller.is_some(), swap.exec.is_some(), swap.fmu.is_some()];
            if set.iter().filter(|&&s| s).count() != 1 {
                return Err(format!(
                    "events[{i}] needs exactly one of `controller`, `exec` and `fmu`"
                ));
            }
            validate_exec(&format!("events[{i}].exec"), swap.exec.as_deref())?;
            if let Some(fmu) = &swap.fmu {
                crate::fmu_controller::validate(&format!("events[{i}].fmu"), fmu)?;
            }
        }
        for (i, fault) in self.faults.iter().enumerate() {
            fault.validate(i)?;
        }
        self.check_buildable()
    }

    /// Builds the estimator and every built-in controller the run may start (its first, the
    /// scheduled swaps', the supervisor's fallback) once, so that a control period at which
    /// one of them cannot be discretised is refused before any process starts.
    fn check_buildable(&self) -> Result<(), String> {
        let period = self.control_period_s;
        TiltFilter::of_run(&self.params, &self.controller.config, &self.safety)
            .map_err(|e| format!("safety.filter = \"{}\": {e}", self.safety.filter.name()))?;
        Estimator::new(&self.params, &self.estimator, period)
            .map_err(|e| format!("control_period_s = {period}: estimator: {e}"))?;
        let mut laws = Vec::new();
        if self.controller.first().law().is_some() {
            laws.push(("controller.law".to_owned(), self.controller.config.law));
        }
        for (i, swap) in self.events.iter().enumerate() {
            if let Some(law) = swap.controller {
                laws.push((format!("events[{i}].controller"), law));
            }
        }
        laws.push(("timing.fallback_law".to_owned(), self.timing.fallback_law));
        let mut built = Vec::new();
        for (field, law) in laws {
            if built.contains(&law) {
                continue;
            }
            let config = ControllerConfig { law, ..self.controller.config };
            Controller::new(&self.params, &config, period).map_err(|e| match e {
                ControlError::PeriodTooLong { .. } => format!(
                    "control_period_s = {period} is too long for {field} = \"{}\": {e}",
                    law.name()
                ),
                _ => format!("{field} = \"{}\": {e}", law.name()),
            })?;
            built.push(law);
        }
        Ok(())
    }

    /// The first external controller of the scenario (`[controller] exec` or `fmu`, or an
    /// `[[events]]` swap's), if it has one: such a run needs separate processes.
    pub fn external_controller(&self) -> Option<String> {
        std::iter::once(self.controller.first())
            .chain(self.events.iter().map(ScheduledSwap::spec))
            .find(|spec| spec.law().is_none())
            .map(|spec| spec.describe())
    }

    /// Number of lockstep steps.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.control_period_s).round() as u64
    }
}

/// The most steps a run may have: the supervisor keeps every tick and measurement of a run
/// (to catch a restarted plant or estimator up), about 200 bytes a step, so 10^8 steps (28 h
/// at 1 kHz) is 20 GB.
pub const MAX_STEPS: u64 = 100_000_000;

/// The longest deadline or injected delay \[ms\]: one hour (a wall-time budget beyond it would
/// only hide a hang; it also keeps every `Duration` and `Instant` built from it in range).
pub const MAX_MS: f64 = 3_600_000.0;

/// A duration in milliseconds must lie in `(0, MAX_MS]`.
pub fn within_an_hour(field: &str, ms: f64) -> Result<(), String> {
    if ms.is_finite() && ms > 0.0 && ms <= MAX_MS {
        Ok(())
    } else {
        Err(format!("{field} = {} must be > 0 and at most {MAX_MS} (one hour)", number(ms)))
    }
}

/// `v` as a message shows it: in exponent notation when very large or very small (`1e300`,
/// not 301 digits).
pub fn number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-6..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The duration of `ms` milliseconds (validated scenarios have them within [`MAX_MS`]).
pub fn ms_duration(ms: f64) -> Result<std::time::Duration, std::time::TryFromFloatSecsError> {
    std::time::Duration::try_from_secs_f64(ms / 1e3)
}

/// An `exec` command line must name a program.
fn validate_exec(field: &str, argv: Option<&[String]>) -> Result<(), String> {
    match argv {
        Some(argv) if argv.first().is_none_or(|p| p.trim().is_empty()) => {
            Err(format!("{field} = {argv:?} must name a program first"))
        }
        _ => Ok(()),
    }
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
