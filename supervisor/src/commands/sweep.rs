//! `ballbot sweep <scenario> --seeds N`: every seed varies the scenario deterministically
//! ([`Variation`]: masses and inertias, a push on the body, optional sensor noise), every
//! controller runs every variation in process, in parallel on all cores (a shared work queue
//! over `std::thread::scope`), and the distribution of the metrics and the fraction of runs that
//! stayed inside the tilt bound are reported per controller (`sweep.md`, `sweep.json`).
//!
//! The results depend on the seeds only: each run is a pure function of its scenario, and they
//! are stored by job index, not in completion order.

pub mod stats;
pub mod variation;

pub use stats::Quantiles;
pub use variation::{Ranges, Variation};

use super::compare::{DEFAULT_CONTROLLERS, parse_laws, progress_bar, shortened, with_law};
use crate::report::table::significant;
use anyhow::{Context, Result, bail};
use controller::Law;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process_with};
use sim::metrics::{Criteria, OUTPUTS, Summary};
use sim::reference::ReferenceSource;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Measurement noise of `--noise`: 1 mm on `x`, `y`, 1 mrad on the angles.
pub const NOISE_STD: [f64; 5] = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3];

/// Arguments of `ballbot sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Number of seeds (variations).
    #[arg(long)]
    pub seeds: u64,
    /// First seed; the seeds are `first-seed .. first-seed + seeds`.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Controllers to run, comma-separated (`hsmc-eso`, `pd-eso`, `lqr-3d`).
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_CONTROLLERS)]
    pub controllers: Vec<String>,
    /// Output folder; `reports/<scenario name>-sweep` when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulated duration in seconds instead of the scenario's.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Worker threads; all cores when absent.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Largest push force in newtons (drawn from half of it to all of it, in a random direction).
    #[arg(long, default_value_t = Ranges::default().push_force_max)]
    pub max_push: f64,
    /// Largest relative error of each mass and inertia.
    #[arg(long, default_value_t = Ranges::default().param_spread)]
    pub param_spread: f64,
    /// Add measurement noise (1 mm on x, y; 1 mrad on the angles).
    #[arg(long)]
    pub noise: bool,
}

/// What one run reports in a sweep (the summary without its wall-clock fields).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Largest tilt \[rad\].
    pub max_tilt_rad: f64,
    /// Arrival at the goal \[s\], if reached.
    pub time_to_goal_s: Option<f64>,
    /// Peak wheel torque \[N m\].
    pub peak_torque_nm: f64,
    /// RMS wheel torque \[N m\].
    pub rms_torque_nm: f64,
    /// Refused commands and fallbacks.
    pub faults: u64,
    /// ISE, ITSE, IAE, ITAE per output.
    pub metrics: BTreeMap<String, Criteria>,
}

impl From<&Summary> for RunResult {
    fn from(s: &Summary) -> Self {
        Self {
            max_tilt_rad: s.max_tilt_rad,
            time_to_goal_s: s.time_to_goal_s,
            peak_torque_nm: s.peak_torque_nm,
            rms_torque_nm: s.rms_torque_nm,
            faults: s.faults,
            metrics: s.metrics.clone(),
        }
    }
}

/// One run of the sweep: a seed's variation under one controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The seed.
    pub seed: u64,
    /// The controller (`hsmc-eso`, ...).
    pub controller: String,
    /// The run's results, if it completed.
    pub result: Option<RunResult>,
    /// Why it did not (diverged, planning failed, ...).
    pub error: Option<String>,
}

/// One metric's distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricDistribution {
    /// The metric (`max_tilt_rad`, `x.ise`, ...).
    pub metric: String,
    /// Its statistics over the runs that have it.
    #[serde(flatten)]
    pub quantiles: Quantiles,
}

/// One controller's results over all seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerDistribution {
    /// The controller (`HSMC-ESO`, ...).
    pub controller: String,
    /// Runs (seeds).
    pub runs: usize,
    /// Runs that did not complete.
    pub failed: usize,
    /// Completed runs whose tilt never left the bound by more than
    /// [`TILT_TOLERANCE_RAD`].
    pub inside_bound: usize,
    /// `inside_bound / runs` (a failed run counts as outside).
    pub fraction_inside_bound: f64,
    /// Distributions, in the order of [`metric_values`].
    pub metrics: Vec<MetricDistribution>,
}

/// How far past the tilt bound a run may go and still count as inside it \[rad\]: the
/// discrete-time ECBF (one QP per control period) overshoots the continuous-time bound by up
/// to about 1e-4 rad at 1 kHz; the controller's safety tests use the same allowance.
pub const TILT_TOLERANCE_RAD: f64 = 1e-3;

/// Everything `sweep.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// Scenario name.
    pub scenario: String,
    /// Simulated duration of each run \[s\].
    pub duration_s: f64,
    /// The tilt bound \[rad\].
    pub tilt_bound_rad: f64,
    /// The ranges the variations were drawn from.
    pub ranges: Ranges,
    /// Each seed's variation.
    pub variations: Vec<Variation>,
    /// Per controller, in the order asked.
    pub distributions: Vec<ControllerDistribution>,
    /// Every run, seed-major in the order of the seeds and controllers.
    pub runs: Vec<RunRecord>,
}

/// The metrics of a run by name, in report order: tilt, arrival, torques, then ISE, ITSE, IAE,
/// ITAE of each output (`x.ise`, ...). Arrival is absent when the goal was not reached.
pub fn metric_values(r: &RunResult) -> Vec<(String, Option<f64>)> {
    let mut out = vec![
        ("max_tilt_rad".to_string(), Some(r.max_tilt_rad)),
        ("time_to_goal_s".to_string(), r.time_to_goal_s),
        ("peak_torque_nm".to_string(), Some(r.peak_torque_nm)),
        ("rms_torque_nm".to_string(), Some(r.rms_torque_nm)),
    ];
    for output in OUTPUTS {
        let c = r.metrics.get(output).copied().unwrap_or_default();
        for (name, v) in [("ise", c.ise), ("itse", c.itse), ("iae", c.iae), ("itae", c.itae)] {
            out.push((format!("{output}.{name}"), Some(v)));
        }
    }
    out
}

/// `f` of every item, computed on `threads` workers that take the next item from a shared
/// queue; the results are in item order, whatever order they finished in.
pub fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, items.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let result = f(item);
                    slots.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(result);
                }
            });
        }
    });
    slots.into_inner().unwrap_or_else(|e| e.into_inner()).into_iter().flatten().collect()
}

/// A seed's scenario and its planned reference (planned once, shared by the controllers).
struct Prepared {
    scenario: Scenario,
    source: Result<ReferenceSource, String>,
}

fn prepare(base: &Scenario, variation: &Variation) -> Prepared {
    let scenario = variation.apply(base);
    let source = scenario
        .validate()
        .map_err(|e| format!("varied scenario: {e}"))
        .and_then(|()| ReferenceSource::plan(&scenario).map_err(|e| e.to_string()));
    Prepared { scenario, source }
}

/// One run: a prepared seed under a law.
fn run_job(prepared: &Prepared, seed: u64, law: Law) -> RunRecord {
    let outcome = prepared.source.clone().and_then(|source| {
        run_in_process_with(&with_law(&prepared.scenario, law), source, &mut Discard)
            .map_err(|e| e.to_string())
    });
    let (result, error) = match outcome {
        Ok(summary) => (Some(RunResult::from(&summary)), None),
        Err(e) => (None, Some(e)),
    };
    RunRecord { seed, controller: law.name().to_owned(), result, error }
}

/// Plans every variation, then runs every `(seed, law)` pair, both on `threads` workers,
/// advancing `progress` by one per run; returns the records in job order (seed-major).
pub fn run_all(
    base: &Scenario,
    variations: &[Variation],
    laws: &[Law],
    threads: usize,
    progress: &ProgressBar,
) -> Vec<RunRecord> {
    let prepared = parallel_map(variations, threads, |v| prepare(base, v));
    let jobs: Vec<(usize, Law)> =
        (0..variations.len()).flat_map(|i| laws.iter().map(move |&law| (i, law))).collect();
    parallel_map(&jobs, threads, |&(i, law)| {
        let record = run_job(&prepared[i], variations[i].seed, law);
        progress.inc(1);
        record
    })
}

/// The distribution of each controller's records.
pub fn distributions(
    records: &[RunRecord],
    laws: &[Law],
    tilt_bound: f64,
) -> Vec<ControllerDistribution> {
    laws.iter()
        .map(|&law| {
            let mine: Vec<&RunRecord> =
                records.iter().filter(|r| r.controller == law.name()).collect();
            let done: Vec<&RunResult> = mine.iter().filter_map(|r| r.result.as_ref()).collect();
            let inside =
                done.iter().filter(|r| r.max_tilt_rad <= tilt_bound + TILT_TOLERANCE_RAD).count();
            let mut columns: Vec<(String, Vec<f64>)> = Vec::new();
            for result in &done {
                for (i, (name, value)) in metric_values(result).into_iter().enumerate() {
                    if columns.len() <= i {
                        columns.push((name, Vec::new()));
                    }
                    columns[i].1.extend(value);
                }
            }
            let metrics = columns
                .into_iter()
                .filter_map(|(metric, values)| {
                    Quantiles::of(&values).map(|quantiles| MetricDistribution { metric, quantiles })
                })
                .collect();
            ControllerDistribution {
                controller: law.label().to_string(),
                runs: mine.len(),
                failed: mine.len() - done.len(),
                inside_bound: inside,
                fraction_inside_bound: if mine.is_empty() {
                    0.0
                } else {
                    inside as f64 / mine.len() as f64
                },
                metrics,
            }
        })
        .collect()
}

/// Runs a sweep of `base` over `seeds` for `laws`.
pub fn sweep(
    base: &Scenario,
    laws: &[Law],
    seeds: &[u64],
    ranges: &Ranges,
    threads: usize,
    progress: &ProgressBar,
) -> SweepResult {
    let variations: Vec<Variation> =
        seeds.iter().map(|&s| Variation::draw(s, base.duration_s, ranges)).collect();
    let runs = run_all(base, &variations, laws, threads, progress);
    let tilt_bound = base.controller.config.theta_max;
    SweepResult {
        scenario: base.name.clone(),
        duration_s: base.duration_s,
        tilt_bound_rad: tilt_bound,
        ranges: *ranges,
        variations,
        distributions: distributions(&runs, laws, tilt_bound),
        runs,
    }
}

/// `sweep.md`: the tilt bound's record, then each controller's distributions.
pub fn markdown(result: &SweepResult) -> String {
    let r = &result.ranges;
    let mut out = format!(
        "# Sweep of scenario {}: {} seeds, {} s each\n\nPer seed: masses and inertias scaled by \
         factors in [{}, {}] (every component uses the varied parameters), one push of {} to {} N \
         in a random horizontal direction for {} s at {} to {} m above the ball centre, starting \
         in [{}, {}] of the run{}.\n\n",
        result.scenario,
        result.variations.len(),
        result.duration_s,
        1.0 - r.param_spread,
        1.0 + r.param_spread,
        0.5 * r.push_force_max,
        r.push_force_max,
        r.push_duration,
        r.push_height[0],
        r.push_height[1],
        r.push_window[0],
        r.push_window[1],
        r.noise.map_or(String::new(), |n| format!("; measurement noise std {n:?}")),
    );
    let _ = writeln!(
        out,
        "## Tilt bound ({} rad)\n\n| controller | runs | failed | inside the bound (+{} rad) | \
         max tilt median [rad] | p10 | p90 | max |\n|---|---|---|---|---|---|---|---|",
        result.tilt_bound_rad, TILT_TOLERANCE_RAD
    );
    for d in &result.distributions {
        let tilt = d.metrics.iter().find(|m| m.metric == "max_tilt_rad").map(|m| m.quantiles);
        let cell =
            |f: fn(&Quantiles) -> f64| tilt.as_ref().map_or("-".into(), |q| format!("{:.4}", f(q)));
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} ({:.0} %) | {} | {} | {} | {} |",
            d.controller,
            d.runs,
            d.failed,
            d.inside_bound,
            100.0 * d.fraction_inside_bound,
            cell(|q| q.median),
            cell(|q| q.p10),
            cell(|q| q.p90),
            cell(|q| q.max),
        );
    }
    for d in &result.distributions {
        let _ = writeln!(
            out,
            "\n## {}\n\n| metric | n | median | p10 | p90 | max |\n|---|---|---|---|---|---|",
            d.controller
        );
        for m in &d.metrics {
            let q = &m.quantiles;
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} |",
                m.metric,
                q.n,
                significant(q.median),
                significant(q.p10),
                significant(q.p90),
                significant(q.max)
            );
        }
    }
    out
}

/// Runs `ballbot sweep`: writes `sweep.md` and `sweep.json` and prints the Markdown.
pub fn run(args: &SweepArgs) -> Result<SweepResult> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let loaded = Scenario::load(&args.scenario)?;
    let base = shortened(&loaded, args.duration, &args.scenario)?;
    let laws = parse_laws(&args.controllers)?;
    let ranges = Ranges {
        push_force_max: args.max_push,
        param_spread: args.param_spread,
        noise: args.noise.then_some(NOISE_STD),
        ..Ranges::default()
    };
    ranges.validate().map_err(|e| anyhow::anyhow!("sweep variation: {e}"))?;
    let last =
        args.first_seed.checked_add(args.seeds).context("--first-seed + --seeds overflows")?;
    let seeds: Vec<u64> = (args.first_seed..last).collect();
    let threads =
        args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(format!("{}-sweep", base.name)));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let started = std::time::Instant::now();
    let bar = progress_bar(seeds.len() as u64 * laws.len() as u64, "sweep", "runs");
    let result = sweep(&base, &laws, &seeds, &ranges, threads, &bar);
    bar.finish();
    let text = markdown(&result);
    let write = |name: &str, body: String| {
        let path = out.join(name);
        std::fs::write(&path, body).with_context(|| format!("writing {}", path.display()))
    };
    write("sweep.md", text.clone())?;
    write("sweep.json", serde_json::to_string_pretty(&result)? + "\n")?;
    println!("{text}");
    println!(
        "sweep: {} runs on {threads} threads in {:.1} s; written to {}",
        result.runs.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(result)
}
