//! `ballbot compare <scenario>`: runs the scenario once per controller (as separate processes
//! by default, `--in-process` for speed) with a progress bar, then writes the report folder of
//! [`report`]: Table 2 (Markdown, CSV), one `summary.json` per controller and the
//! paper's figures (SVG, PNG). With `--ecbf-forms polygon,paper` every controller whose commands
//! pass the tilt barrier (HSMC-ESO's own ECBF, or any law under `[safety] filter`) runs once per
//! barrier form, each a controller of its own in the table, the folders and the figures.

use crate::commands::run::{RunSinks, scene_of, viewable_recorder};
use anyhow::{Context, Result, bail};
use bus::Sample;
use bus::samples::Tick;
use controller::Law;
use controller::config::{BarrierForm, SafetyMode};
use indicatif::{ProgressBar, ProgressStyle};
use recording::RecorderConfig;
use report::folder::Report;
use report::{ControllerRun, RunTrace, Tee, Variant, write_report};
use sim::Scenario;
use sim::lockstep::{Discard, SampleSink, run_in_process_with};
use sim::metrics::Summary;
use sim::reference::ReferenceSource;
use std::any::Any;
use std::path::{Path, PathBuf};
use supervisor::cosim::{CoSimOptions, run_multi_process};
use supervisor::role::parse_law;

/// The controllers compared when `--controllers` is not given, in the paper's order.
pub const DEFAULT_CONTROLLERS: &str = "hsmc-eso,pd-eso,lqr-3d";

/// Arguments of `ballbot compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Controllers to run, comma-separated (`hsmc-eso`, `pd-eso`, `lqr-3d`).
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_CONTROLLERS)]
    pub controllers: Vec<String>,
    /// Report folder; `reports/<scenario name>` when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run every component in this process instead of one process each.
    #[arg(long)]
    pub in_process: bool,
    /// Simulated duration in seconds instead of the scenario's.
    #[arg(long, value_parser = super::flags::positive)]
    pub duration: Option<f64>,
    /// Tilt-barrier forms, comma-separated (`polygon`, `paper`): every controller with a tilt
    /// barrier runs once per form, labelled e.g. `HSMC-ESO (paper cone)`. Absent: once each,
    /// with the scenario's `[controller.ecbf] form`.
    #[arg(long, value_delimiter = ',')]
    pub ecbf_forms: Vec<String>,
}

/// How each run is hosted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hosting {
    /// All components in this process ([`run_in_process_with`]).
    InProcess,
    /// One process per component over iceoryx2 ([`run_multi_process`]).
    MultiProcess,
}

/// A sink run beside the report's own in each controller's run (e.g. the MCAP recorder),
/// finished after the run.
pub trait Attachment: SampleSink {
    /// Called once after the run completed (flush and close files).
    fn finish(self) -> Result<()>;
}

impl Attachment for Discard {
    fn finish(self) -> Result<()> {
        Ok(())
    }
}

/// Advances a progress bar by one step on every tick.
#[derive(Clone, Debug)]
pub struct StepProgress(pub ProgressBar);

impl SampleSink for StepProgress {
    fn record<T: Sample>(&mut self, sample: &T) {
        if (sample as &dyn Any).is::<Tick>() {
            self.0.inc(1);
        }
    }
}

/// A progress bar of `len` units of `unit`, labelled `prefix`, drawn on stderr.
pub fn progress_bar(len: u64, prefix: &str, unit: &str) -> ProgressBar {
    let template = format!(
        "{{prefix:>10}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{elapsed_precise}} (eta {{eta}})"
    );
    let style = ProgressStyle::with_template(&template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    ProgressBar::new(len).with_style(style).with_prefix(prefix.to_string())
}

/// Parses controller names (no duplicates, at least one).
pub fn parse_laws(names: &[String]) -> Result<Vec<Law>> {
    let mut laws = Vec::new();
    for name in names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()) {
        let law = parse_law(name)?;
        if laws.contains(&law) {
            bail!("controller `{name}` is listed twice in --controllers");
        }
        laws.push(law);
    }
    if laws.is_empty() {
        bail!("--controllers names no controller (hsmc-eso, pd-eso, lqr-3d)");
    }
    Ok(laws)
}

/// Parses `--ecbf-forms` (no duplicates; empty when the option is absent).
pub fn parse_forms(names: &[String]) -> Result<Vec<BarrierForm>> {
    let mut forms = Vec::new();
    for name in names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()) {
        let Some(form) = BarrierForm::from_name(name) else {
            let known: Vec<&str> = BarrierForm::ALL.iter().map(|f| f.name()).collect();
            bail!("--ecbf-forms: unknown tilt-barrier form `{name}` (known: {})", known.join(", "));
        };
        if forms.contains(&form) {
            bail!("tilt-barrier form `{name}` is listed twice in --ecbf-forms");
        }
        forms.push(form);
    }
    Ok(forms)
}

/// Whether the commands of `scenario`'s controller pass the tilt barrier: its own ECBF
/// (HSMC-ESO's by default) or the safety filter of `[safety]`.
pub fn has_tilt_barrier(scenario: &Scenario) -> bool {
    scenario.controller.config.ecbf_enabled() || scenario.safety.filter != SafetyMode::Off
}

/// The runs of a comparison of `laws` on `base`: each law once, or, with `forms`, once per
/// form for each law with a tilt barrier ([`has_tilt_barrier`]); refused when `forms` are given
/// and no law has a barrier to run them in.
pub fn variants(base: &Scenario, laws: &[Law], forms: &[BarrierForm]) -> Result<Vec<Variant>> {
    let mut out = Vec::new();
    for &law in laws {
        if forms.is_empty() || !has_tilt_barrier(&with_law(base, law)) {
            out.push(Variant::of(law));
        } else {
            out.extend(forms.iter().map(|&form| Variant { law, barrier: Some(form) }));
        }
    }
    if !forms.is_empty() && out.iter().all(|v| v.barrier.is_none()) {
        bail!(
            "--ecbf-forms: none of the controllers runs a tilt barrier (HSMC-ESO's ECBF is on \
             by default; another law's with `[controller.ecbf] enabled = true` or `[safety] \
             filter`)"
        );
    }
    Ok(out)
}

/// The scenario run as `variant`: with its law ([`with_law`]) and its barrier form, if it has
/// one.
pub fn with_variant(scenario: &Scenario, variant: Variant) -> Scenario {
    let mut s = with_law(scenario, variant.law);
    if let Some(form) = variant.barrier {
        s.controller.config.ecbf.form = form;
    }
    s
}

/// The scenario with its duration replaced (validated), if one is given.
pub fn shortened(scenario: &Scenario, duration: Option<f64>, path: &Path) -> Result<Scenario> {
    let mut s = scenario.clone();
    if let Some(d) = duration {
        s.duration_s = d;
        s.validate()
            .map_err(|e| anyhow::anyhow!("--duration {d}: {e}"))
            .with_context(|| format!("scenario {}", path.display()))?;
    }
    Ok(s)
}

/// The scenario run with the built-in controller `law` instead of its first controller (the
/// rest unchanged, so the ECBF is on by default for HSMC-ESO only, as in the paper).
pub fn with_law(scenario: &Scenario, law: Law) -> Scenario {
    let mut s = scenario.clone();
    s.controller.config.law = law;
    s.controller.exec = None;
    s
}

/// Runs `scenario` on `source`, its already planned reference, hosted as asked, sending every
/// sample to `sink`. The component processes of a multi-process run load `path`, which must
/// hold `scenario`.
pub fn host<S: SampleSink>(
    hosting: Hosting,
    path: &Path,
    scenario: &Scenario,
    source: &ReferenceSource,
    sink: &mut S,
) -> Result<Summary> {
    match hosting {
        Hosting::InProcess => Ok(run_in_process_with(scenario, source.clone(), sink)?),
        Hosting::MultiProcess => {
            run_multi_process(path, scenario, source.clone(), sink, &CoSimOptions::default())
        }
    }
}

/// Writes `scenario` as the TOML file the component processes of its run load.
fn write_scenario(dir: &Path, scenario: &Scenario) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("scenario.toml");
    let text = toml::to_string(scenario).context("serialising the scenario")?;
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

impl Attachment for RunSinks {
    fn finish(self) -> Result<()> {
        RunSinks::finish(self).map(drop)
    }
}

/// Runs `ballbot compare` and prints the table; each controller's run is recorded to
/// `<out>/<law>/run.mcap` (`<out>/<law>-<form>/run.mcap` with `--ecbf-forms`), with Foxglove's channels and the scene as `ballbot run` records them.
pub fn run(args: &CompareArgs) -> Result<Report> {
    run_with(args, |dir, scenario, source| {
        let config =
            RecorderConfig { scenario_text: toml::to_string(scenario)?, ..Default::default() };
        let scene = scene_of(scenario, source)?;
        Ok(RunSinks::new(Some(viewable_recorder(&dir.join("run.mcap"), config, &scene)?), None))
    })
}

/// [`run`] with `attach(controller_folder, scenario, reference)` giving an extra sink for each
/// controller's run (the MCAP recorder, for one), fed every sample after the report's trace.
pub fn run_with<X: Attachment>(
    args: &CompareArgs,
    mut attach: impl FnMut(&Path, &Scenario, &ReferenceSource) -> Result<X>,
) -> Result<Report> {
    let loaded = Scenario::load(&args.scenario)?;
    let base = shortened(&loaded, args.duration, &args.scenario)?;
    let variants =
        variants(&base, &parse_laws(&args.controllers)?, &parse_forms(&args.ecbf_forms)?)?;
    let hosting = if args.in_process { Hosting::InProcess } else { Hosting::MultiProcess };
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("reports").join(&base.name));
    let source = ReferenceSource::plan(&base)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("planning {}", args.scenario.display()))?;
    let mut runs = Vec::new();
    for variant in variants {
        let (scenario, label) = (with_variant(&base, variant), variant.label());
        let dir = out.join(variant.name());
        let path = write_scenario(&dir, &scenario)?;
        let bar = progress_bar(scenario.steps() + 1, &label, "steps");
        let extra = attach(&dir, &scenario, &source)?;
        let mut sink = Tee::new(Tee::new(RunTrace::new(), StepProgress(bar.clone())), extra);
        let summary = host(hosting, &path, &scenario, &source, &mut sink)
            .with_context(|| format!("{label} run of {}", args.scenario.display()))?;
        bar.finish();
        let Tee { first: Tee { first: trace, .. }, second: extra } = sink;
        extra.finish().with_context(|| format!("finishing the {label} run"))?;
        runs.push(ControllerRun { variant, summary, trace });
    }
    let report = write_report(&out, &base, &source, &runs)?;
    println!("{}", report.markdown);
    println!("report: {} ({} files)", out.display(), report.files.len());
    Ok(report)
}
