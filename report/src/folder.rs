//! The report folder: `table.md`, `table.csv`, `<controller>/summary.json` (`<controller>` a
//! law's name, with the barrier form's when forms are compared: `hsmc-eso-paper`) and every
//! figure as SVG and PNG.

use super::figures::{self, Context};
use super::map::MapDrawing;
use super::metrics::RunMetrics;
use super::plot::PlotError;
use super::table::{self, Entry};
use super::trace::RunTrace;
use controller::Law;
use controller::config::BarrierForm;
use serde::Serialize;
use sim::Scenario;
use sim::metrics::Summary;
use sim::reference::ReferenceSource;
use std::path::{Path, PathBuf};

/// What a report's run is of: a controller law, and the tilt-barrier form it ran with when the
/// report runs a law once per form (`ballbot compare --ecbf-forms`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant {
    /// The controller law.
    pub law: Law,
    /// The tilt barrier's form of this run (`[controller.ecbf] form`); `None` when the report
    /// runs each law once, with the scenario's form.
    pub barrier: Option<BarrierForm>,
}

impl Variant {
    /// The law run once, with the scenario's barrier form.
    pub fn of(law: Law) -> Self {
        Self { law, barrier: None }
    }

    /// The run's label in tables and legends: `HSMC-ESO`, or `HSMC-ESO (paper cone)` for a
    /// run of one barrier form.
    pub fn label(&self) -> String {
        match self.barrier {
            None => self.law.label().to_owned(),
            Some(form) => format!("{} ({})", self.law.label(), form.label()),
        }
    }

    /// The run's folder in the report: `hsmc-eso`, or `hsmc-eso-paper` for a run of one
    /// barrier form.
    pub fn name(&self) -> String {
        match self.barrier {
            None => self.law.name().to_owned(),
            Some(form) => format!("{}-{}", self.law.name(), form.name()),
        }
    }
}

/// One controller's run: what it is of, the runner's summary and the trace the report
/// collected.
#[derive(Clone, Debug)]
pub struct ControllerRun {
    /// The law and barrier form.
    pub variant: Variant,
    /// What the runner reported.
    pub summary: Summary,
    /// Every sample of the run.
    pub trace: RunTrace,
}

/// What `<controller>/summary.json` holds: the runner's summary (the keys of `ballbot run`'s
/// `summary.json`) and the tilt bound's record recomputed from the trace.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerSummary<'a> {
    /// The runner's summary.
    #[serde(flatten)]
    pub run: &'a Summary,
    /// The controller's command-line name (`hsmc-eso`, ...).
    pub law: String,
    /// The tilt barrier's form (`polygon`, `paper`) when the report compares forms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ecbf_form: Option<&'static str>,
    /// Commands whose hard QP was infeasible (flagged `QP_FALLBACK`).
    pub qp_fallbacks: usize,
    /// The tilt bound \[rad\].
    pub tilt_bound_rad: f64,
    /// Simulated time inside the bound \[s\].
    pub time_inside_bound_s: f64,
    /// Fraction of steps inside the bound.
    pub fraction_inside_bound: f64,
}

/// The report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or folder could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The scenario's obstacles are invalid.
    #[error("scenario obstacles: {0}")]
    Map(#[from] planner::ConfigError),
    /// A figure failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// JSON serialisation failed.
    #[error("summary JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The folder.
    pub dir: PathBuf,
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
    /// The metrics recomputed from each run's trace, in run order.
    pub metrics: Vec<RunMetrics>,
    /// `table.md`'s text.
    pub markdown: String,
}

fn write(path: PathBuf, text: &str, files: &mut Vec<PathBuf>) -> Result<(), ReportError> {
    std::fs::write(&path, text).map_err(|source| ReportError::Io { path: path.clone(), source })?;
    files.push(path);
    Ok(())
}

/// Writes the report of `runs` of `scenario` (whose reference came from `source`) into `dir`.
pub fn write_report(
    dir: &Path,
    scenario: &Scenario,
    source: &ReferenceSource,
    runs: &[ControllerRun],
) -> Result<Report, ReportError> {
    let mkdir = |path: &Path| {
        std::fs::create_dir_all(path)
            .map_err(|source| ReportError::Io { path: path.to_path_buf(), source })
    };
    mkdir(dir)?;
    let theta_max = scenario.controller.config.theta_max;
    let metrics: Vec<RunMetrics> = runs
        .iter()
        .map(|r| RunMetrics::of(&r.trace, scenario.control_period_s, source.goal(), theta_max))
        .collect();
    let labels: Vec<String> = runs.iter().map(|r| r.variant.label()).collect();
    let entries: Vec<Entry> = labels
        .iter()
        .zip(&metrics)
        .map(|(label, m)| Entry { controller: label, metrics: m })
        .collect();
    let mut files = Vec::new();
    let title = format!(
        "Scenario {}: {} s simulated at {} s per step",
        scenario.name, scenario.duration_s, scenario.control_period_s
    );
    let markdown = table::markdown(&title, &entries);
    write(dir.join("table.md"), &markdown, &mut files)?;
    write(dir.join("table.csv"), &table::csv(&entries), &mut files)?;
    for (run, m) in runs.iter().zip(&metrics) {
        let sub = dir.join(run.variant.name());
        mkdir(&sub)?;
        let summary = ControllerSummary {
            run: &run.summary,
            law: run.variant.law.name().to_owned(),
            ecbf_form: run.variant.barrier.map(BarrierForm::name),
            qp_fallbacks: m.qp_fallbacks,
            tilt_bound_rad: m.tilt_bound_rad,
            time_inside_bound_s: m.time_inside_bound_s,
            fraction_inside_bound: m.fraction_inside_bound,
        };
        let json = serde_json::to_string_pretty(&summary)? + "\n";
        write(sub.join("summary.json"), &json, &mut files)?;
    }
    let plan = source.planned();
    let map = match &scenario.planner {
        Some(config) => MapDrawing::new(config, plan)?,
        None => MapDrawing::default(),
    };
    let ctx = Context { scenario, source, map: &map };
    for (stem, figure) in figures::all(&ctx, runs) {
        files.extend(figure.write(dir, stem)?);
    }
    Ok(Report { dir: dir.to_path_buf(), files, metrics, markdown })
}
