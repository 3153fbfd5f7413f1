//! `ballbot sweep <scenario> --seeds N`: every seed varies the scenario deterministically
//! ([`Variation`]: masses and inertias, a push on the body, optional sensor noise), every
//! controller runs every variation in process, in parallel on all cores (a shared work queue
//! over `std::thread::scope`), and the distribution of the metrics and the fraction of runs that
//! stayed inside the tilt bound are reported per controller (`sweep.md`, `sweep.json`).
//!
//! The results depend on the seeds only: run index `i` has seed `first-seed + i`, each run is a
//! pure function of its scenario, and the report orders them by index, not by completion.
//! So a sweep can be split into shards (`--shard I/K`, [`shard`]) on any number of machines,
//! each appending its finished runs to its folder ([`journal`], resumable with `--resume`), and
//! merged ([`merge`]) into the `sweep.json` a single machine writes, byte for byte. `--slurm K`
//! writes the job array that does this on a Slurm cluster ([`slurm`]).

pub mod journal;
pub mod merge;
pub mod shard;
pub mod slurm;
pub mod variation;

pub use journal::{Definition, RunLine, ShardFolder};
pub use report::Quantiles;
pub use shard::Shard;
use variation::{MOVER_RADIUS, MOVER_SPEED};
pub use variation::{MoverCount, Ranges, Variation};

use super::compare::{DEFAULT_CONTROLLERS, parse_laws, progress_bar, shortened, with_law};
use anyhow::{Context, Result, bail};
use bus::samples::{Command, Sample, command_flags};
use controller::Law;
use indicatif::ProgressBar;
use journal::{Journal, Manifest};
use report::table::significant;
use serde::{Deserialize, Serialize};
use sim::Scenario;
use sim::lockstep::{Discard, SampleSink, run_in_process_with};
use sim::metrics::{Criteria, OUTPUTS, Summary};
use sim::reference::ReferenceSource;
use std::any::Any;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Measurement noise of `--noise`: 1 mm on `x`, `y`, 1 mrad on the angles.
pub const NOISE_STD: [f64; 5] = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3];

/// `ballbot sweep`: a sweep (or its shard), or one of the subcommands on its folders.
#[derive(Debug, Clone, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepCommand {
    /// `merge` or `status`; a sweep when absent.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep.
    #[command(flatten)]
    pub sweep: SweepArgs,
}

/// The subcommands of `ballbot sweep`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum SweepAction {
    /// Merge shard folders (or sweep folders holding them) into sweep.md and sweep.json.
    Merge(MergeArgs),
    /// Runs done out of the total, per shard folder.
    Status(StatusArgs),
}

/// Arguments of `ballbot sweep merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Shard folders, or folders whose subfolders are shard folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where sweep.md and sweep.json go: the one folder given, or the first shard's parent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `ballbot sweep status`.
#[derive(Debug, Clone, clap::Args)]
pub struct StatusArgs {
    /// Shard folders, or folders whose subfolders are shard folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

/// Arguments of a sweep.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// The scenario file (TOML).
    #[arg(required = true)]
    pub scenario: Option<PathBuf>,
    /// Number of seeds (run indices; every controller runs each).
    #[arg(long, required = true)]
    pub seeds: Option<u64>,
    /// The seed of run index 0; run `i` has seed `first-seed + i`.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Controllers to run, comma-separated (`hsmc-eso`, `pd-eso`, `lqr-3d`).
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_CONTROLLERS)]
    pub controllers: Vec<String>,
    /// Output folder; `reports/<scenario name>-sweep` when absent (its `shard-I` with --shard).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulated duration in seconds instead of the scenario's.
    #[arg(long, value_parser = super::flags::positive)]
    pub duration: Option<f64>,
    /// Worker threads; all cores when absent (one per array task with --slurm).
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
    /// Add N seeded movers (people of radius 0.25 m walking at 0.3 to 0.5 m/s, reflected at
    /// the map's walls) to each run of a scenario with a planner; MIN-MAX (e.g. 1-3): each
    /// seed draws its count from the range.
    #[arg(long, value_name = "N|MIN-MAX", default_value = "0")]
    pub movers: MoverCount,
    /// Run only shard I of K: the run indices i with i mod K = I (merge with `sweep merge`).
    #[arg(long, value_name = "I/K", conflicts_with = "slurm")]
    pub shard: Option<Shard>,
    /// Continue the sweep or shard in --out: skip the runs it has, redo a line cut short.
    #[arg(long)]
    pub resume: bool,
    /// Write a Slurm job array of K shards and its merge job into --out instead of running.
    #[arg(long, value_name = "K")]
    pub slurm: Option<u64>,
    /// Also write every run's scenario, varied and with its law, to
    /// `<out>/scenarios/seed-<seed>-<law>.toml`: `ballbot run` of one repeats that run with its
    /// logs (the MCAP and Rerun recordings a sweep does not keep).
    #[arg(long)]
    pub write_scenarios: bool,
}

/// What one run reports in a sweep (the summary without its wall-clock fields).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Largest tilt \[rad\].
    pub max_tilt_rad: f64,
    /// Arrival at the goal \[s\], if reached.
    pub time_to_goal_s: Option<f64>,
    /// First time within the goal's tolerance, staying or not \[s\], if ever.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reached_goal_s: Option<f64>,
    /// Peak wheel torque \[N m\].
    pub peak_torque_nm: f64,
    /// RMS wheel torque \[N m\].
    pub rms_torque_nm: f64,
    /// Refused commands and fallbacks.
    pub faults: u64,
    /// Commands whose safety filter fell back (flagged `QP_FALLBACK`: the hard QP infeasible).
    #[serde(default)]
    pub qp_fallbacks: u64,
    /// Least clearance from an obstacle \[m\] (absent without obstacles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_clearance_m: Option<f64>,
    /// ISE, ITSE, IAE, ITAE per output.
    pub metrics: BTreeMap<String, Criteria>,
}

impl RunResult {
    /// Whether every number in it is finite.
    pub fn is_finite(&self) -> bool {
        metric_values(self).iter().all(|(_, v)| v.is_none_or(f64::is_finite))
    }
}

impl From<&Summary> for RunResult {
    fn from(s: &Summary) -> Self {
        Self {
            max_tilt_rad: s.max_tilt_rad,
            time_to_goal_s: s.time_to_goal_s,
            reached_goal_s: s.reached_goal_s,
            peak_torque_nm: s.peak_torque_nm,
            rms_torque_nm: s.rms_torque_nm,
            faults: s.faults,
            qp_fallbacks: 0,
            min_clearance_m: s.min_clearance_m,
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

/// The metrics of a run by name, in report order: tilt, arrival, torques, clearance, then ISE,
/// ITSE, IAE, ITAE of each output (`x.ise`, ...). Arrival is absent when the goal was not
/// reached, clearance when the scenario has no obstacles.
pub fn metric_values(r: &RunResult) -> Vec<(String, Option<f64>)> {
    let mut out = vec![
        ("max_tilt_rad".to_string(), Some(r.max_tilt_rad)),
        ("time_to_goal_s".to_string(), r.time_to_goal_s),
        ("reached_goal_s".to_string(), r.reached_goal_s),
        ("peak_torque_nm".to_string(), Some(r.peak_torque_nm)),
        ("rms_torque_nm".to_string(), Some(r.rms_torque_nm)),
        ("min_clearance_m".to_string(), r.min_clearance_m),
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

/// A run index's scenario and its planned reference (planned once, shared by the
/// controllers).
struct Prepared {
    index: u64,
    variation: Variation,
    scenario: Scenario,
    source: Result<ReferenceSource, String>,
}

fn prepare(definition: &Definition, index: u64) -> Prepared {
    let variation = definition.variation(index);
    let scenario = variation.apply(&definition.scenario);
    let source = scenario
        .validate()
        .map_err(|e| format!("varied scenario: {e}"))
        .and_then(|()| ReferenceSource::plan(&scenario).map_err(|e| e.to_string()));
    Prepared { index, variation, scenario, source }
}

/// A sink that counts the commands flagged `QP_FALLBACK` and hands every sample on to `inner`.
struct FallbackCount<'a, S> {
    inner: &'a mut S,
    count: u64,
}

impl<S: SampleSink> SampleSink for FallbackCount<'_, S> {
    fn record<T: Sample>(&mut self, sample: &T) {
        if let Some(c) = (sample as &dyn Any).downcast_ref::<Command>() {
            self.count += u64::from(c.flags & command_flags::QP_FALLBACK != 0);
        }
        self.inner.record(sample);
    }
}

/// One run of `definition`'s run index `index` under `law`, every sample to `sink` (what the
/// sweep records of it, with the samples the sweep drops): the line a sweep writes for it.
pub fn rerun<S: SampleSink>(
    definition: &Definition,
    index: u64,
    law: Law,
    sink: &mut S,
) -> RunLine {
    run_job(&prepare(definition, index), law, sink)
}

/// One run: a prepared index under a law, its samples to `sink`. Metrics that are not finite
/// (a run that diverged without an error) make it a failed run: they have no place in the
/// statistics, nor in JSON.
fn run_job<S: SampleSink>(prepared: &Prepared, law: Law, sink: &mut S) -> RunLine {
    let mut counted = FallbackCount { inner: sink, count: 0 };
    let outcome = prepared.source.clone().and_then(|source| {
        run_in_process_with(&with_law(&prepared.scenario, law), source, &mut counted)
            .map_err(|e| e.to_string())
    });
    let fallbacks = counted.count;
    let counted =
        |summary: Summary| RunResult { qp_fallbacks: fallbacks, ..RunResult::from(&summary) };
    let (result, error) = match outcome.map(counted) {
        Ok(result) if result.is_finite() => (Some(result), None),
        Ok(_) => (None, Some("a metric is not finite (the run diverged)".to_owned())),
        Err(e) => (None, Some(e)),
    };
    RunLine {
        index: prepared.index,
        variation: prepared.variation.clone(),
        run: RunRecord {
            seed: prepared.variation.seed,
            controller: law.name().to_owned(),
            result,
            error,
        },
    }
}

/// Runs every `(index, law)` of `indices` x `laws` that `done` does not hold: plans each index
/// that has a run to do, then runs, both on `threads` workers. Each line goes to `finished` as
/// its run ends; the first error of `finished` stops the workers taking new runs and is
/// returned.
pub fn run_indices(
    definition: &Definition,
    laws: &[Law],
    indices: impl Iterator<Item = u64>,
    done: &BTreeSet<(u64, String)>,
    threads: usize,
    finished: impl Fn(RunLine) -> Result<()> + Sync,
) -> Result<()> {
    let todo = |i: u64, law: Law| !done.contains(&(i, law.name().to_owned()));
    let wanted: Vec<u64> = indices.filter(|&i| laws.iter().any(|&l| todo(i, l))).collect();
    let prepared = parallel_map(&wanted, threads, |&i| prepare(definition, i));
    let jobs: Vec<(&Prepared, Law)> = prepared
        .iter()
        .flat_map(|p| laws.iter().filter(|&&l| todo(p.index, l)).map(move |&l| (p, l)))
        .collect();
    let stop = AtomicBool::new(false);
    let failure = Mutex::new(None);
    parallel_map(&jobs, threads, |&(p, law)| {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        if let Err(e) = finished(run_job(p, law, &mut Discard)) {
            stop.store(true, Ordering::Relaxed);
            failure.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(e);
        }
    });
    failure.into_inner().unwrap_or_else(|e| e.into_inner()).map_or(Ok(()), Err)
}

/// The whole sweep of `definition` in memory (no folder), on `threads` workers, advancing
/// `progress` by one per run.
pub fn sweep(
    definition: &Definition,
    threads: usize,
    progress: &ProgressBar,
) -> Result<SweepResult> {
    let laws = parse_laws(&definition.controllers)?;
    let lines = Mutex::new(Vec::new());
    run_indices(definition, &laws, 0..definition.seeds, &BTreeSet::new(), threads, |line| {
        lines.lock().unwrap_or_else(|e| e.into_inner()).push(line);
        progress.inc(1);
        Ok(())
    })?;
    merge::assemble(definition, lines.into_inner().unwrap_or_else(|e| e.into_inner()))
}

/// Runs `shard` of `definition` into the folder `dir`, appending each run to its journal as it
/// ends; with `resume` it continues the shard there. Returns the folder as it is after.
pub fn run_shard(
    definition: &Definition,
    shard: Shard,
    dir: &Path,
    resume: bool,
    threads: usize,
    progress: &ProgressBar,
) -> Result<ShardFolder> {
    let laws = parse_laws(&definition.controllers)?;
    let manifest = Manifest { format: journal::FORMAT, shard, definition: definition.clone() };
    let (journal, had) = Journal::open(dir, &manifest, resume)?;
    let done: BTreeSet<(u64, String)> =
        had.iter().map(|l| (l.index, l.run.controller.clone())).collect();
    let total = shard.indices(definition.seeds).count() as u64 * laws.len() as u64;
    progress.set_length(total);
    progress.set_position(done.len() as u64);
    let journal = Mutex::new(journal);
    run_indices(definition, &laws, shard.indices(definition.seeds), &done, threads, |line| {
        journal.lock().unwrap_or_else(|e| e.into_inner()).append(&line)?;
        progress.inc(1);
        Ok(())
    })?;
    ShardFolder::read(dir)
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

/// The sweep's movers in `sweep.md`'s words (nothing without movers).
fn movers_text(movers: MoverCount) -> String {
    if movers.is_none() {
        return String::new();
    }
    format!(
        "; {movers} movers of radius {MOVER_RADIUS} m at {} to {} m/s from random starts in \
         random directions, reflected at the walls",
        MOVER_SPEED[0], MOVER_SPEED[1]
    )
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
        r.noise.map_or(String::new(), |n| format!("; measurement noise std {n:?}"))
            + &movers_text(r.movers),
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
            "\n## {}\n\n| metric | n | min | median | p10 | p90 | max |\n|---|---|---|---|---|---|---|",
            d.controller
        );
        for m in &d.metrics {
            let q = &m.quantiles;
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} |",
                m.metric,
                q.n,
                significant(q.min),
                significant(q.median),
                significant(q.p10),
                significant(q.p90),
                significant(q.max)
            );
        }
    }
    out
}

/// Runs `ballbot sweep` and its subcommands.
pub fn run_command(command: &SweepCommand) -> Result<()> {
    match &command.action {
        None => run(&command.sweep).map(|_| ()),
        Some(SweepAction::Merge(args)) => merge_folders(args).map(|_| ()),
        Some(SweepAction::Status(args)) => {
            let folders = read_shards(&args.dirs)?;
            print!("{}", merge::status(&folders));
            Ok(())
        }
    }
}

impl SweepArgs {
    /// The sweep these arguments describe (scenario loaded, ranges and seeds checked).
    pub fn definition(&self) -> Result<Definition> {
        let (Some(path), Some(seeds)) = (&self.scenario, self.seeds) else {
            bail!("a sweep needs a scenario file and --seeds N");
        };
        if seeds == 0 {
            bail!("--seeds must be at least 1");
        }
        self.first_seed.checked_add(seeds).context("--first-seed + --seeds overflows")?;
        let loaded = Scenario::load(path)?;
        let scenario = shortened(&loaded, self.duration, path)?;
        let controllers =
            parse_laws(&self.controllers)?.iter().map(|l| l.name().to_owned()).collect();
        let ranges = Ranges {
            push_force_max: self.max_push,
            param_spread: self.param_spread,
            noise: self.noise.then_some(NOISE_STD),
            movers: self.movers,
            ..Ranges::default()
        };
        ranges.validate().map_err(|e| anyhow::anyhow!("sweep variation: {e}"))?;
        Ok(Definition { scenario, ranges, controllers, first_seed: self.first_seed, seeds })
    }

    /// The sweep's folder (the shard's, with --shard).
    fn out_dir(&self, definition: &Definition) -> PathBuf {
        self.out.clone().unwrap_or_else(|| {
            let sweep =
                PathBuf::from("reports").join(format!("{}-sweep", definition.scenario.name));
            match self.shard {
                Some(shard) => sweep.join(format!("shard-{}", shard.index)),
                None => sweep,
            }
        })
    }

    /// The command line of this sweep for one shard, without the shard, folder and threads.
    fn shard_arguments(&self) -> Result<Vec<String>> {
        let scenario = self.scenario.as_ref().context("a sweep needs a scenario file")?;
        let scenario = std::path::absolute(scenario).context("the scenario's absolute path")?;
        let mut args = vec![
            scenario.to_string_lossy().into_owned(),
            format!("--seeds={}", self.seeds.unwrap_or_default()),
            format!("--first-seed={}", self.first_seed),
            format!("--controllers={}", self.controllers.join(",")),
            format!("--max-push={}", self.max_push),
            format!("--param-spread={}", self.param_spread),
        ];
        args.extend(self.duration.map(|d| format!("--duration={d}")));
        args.extend(self.noise.then(|| "--noise".to_owned()));
        args.push(format!("--movers={}", self.movers));
        args.extend(self.write_scenarios.then(|| "--write-scenarios".to_owned()));
        Ok(args)
    }
}

/// Runs a sweep, its shard (`--shard`), or writes its Slurm job array (`--slurm`). A whole
/// sweep writes `sweep.md` and `sweep.json` and returns its result; a shard leaves its runs in
/// its folder for `sweep merge`.
pub fn run(args: &SweepArgs) -> Result<Option<SweepResult>> {
    let definition = args.definition()?;
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None if args.slurm.is_some() => 1,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let out = args.out_dir(&definition);
    if let Some(shards) = args.slurm {
        if shards == 0 {
            bail!("--slurm must be at least 1 (the number of array tasks)");
        }
        let files = slurm::write(&out, shards, threads, &args.shard_arguments()?)?;
        // The shards' folders now, so that `sweep status` counts them from the start.
        for index in 0..shards {
            let shard = Shard { index, count: shards };
            let manifest =
                Manifest { format: journal::FORMAT, shard, definition: definition.clone() };
            Journal::open(&out.join(format!("shard-{index}")), &manifest, args.resume)?;
        }
        println!(
            "wrote {}, {} and {}\nsubmit with: bash {} [sbatch options, e.g. -p PARTITION]\n\
             follow with: ballbot sweep status {}",
            files.array.display(),
            files.merge.display(),
            files.submit.display(),
            files.submit.display(),
            out.display()
        );
        return Ok(None);
    }
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    if args.write_scenarios {
        write_scenarios(&definition, shard, &out.join("scenarios"))?;
    }
    let started = std::time::Instant::now();
    let bar = progress_bar(0, "sweep", "runs");
    let folder = run_shard(&definition, shard, &out, args.resume, threads, &bar)?;
    bar.finish();
    let elapsed = started.elapsed().as_secs_f64();
    if !shard.is_whole() {
        println!(
            "sweep shard {shard}: {}/{} runs done on {threads} threads in {elapsed:.1} s; in {}\n\
             merge the shards with: ballbot sweep merge <their folders>",
            folder.lines.len(),
            folder.total_runs(),
            out.display()
        );
        return Ok(None);
    }
    let result = merge::assemble(&definition, folder.lines)?;
    let text = write_result(&out, &result)?;
    println!("{text}");
    println!(
        "sweep: {} runs on {threads} threads in {elapsed:.1} s; written to {}",
        result.runs.len(),
        out.display()
    );
    Ok(Some(result))
}

/// Writes the scenario of every run of `shard` into `dir` as `seed-<seed>-<law>.toml`: the
/// varied scenario with the law set, as the sweep runs it in process.
fn write_scenarios(definition: &Definition, shard: Shard, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for law in parse_laws(&definition.controllers)? {
        for index in shard.indices(definition.seeds) {
            let variation = definition.variation(index);
            let scenario = with_law(&variation.apply(&definition.scenario), law);
            let path = dir.join(format!("seed-{}-{}.toml", variation.seed, law.name()));
            let text = toml::to_string(&scenario).context("serialising the scenario")?;
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(())
}

/// Writes `sweep.md` and `sweep.json` into `out`; returns the Markdown.
pub fn write_result(out: &Path, result: &SweepResult) -> Result<String> {
    let text = markdown(result);
    let write = |name: &str, body: String| {
        let path = out.join(name);
        std::fs::write(&path, body).with_context(|| format!("writing {}", path.display()))
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write("sweep.md", text.clone())?;
    write("sweep.json", serde_json::to_string_pretty(result)? + "\n")?;
    Ok(text)
}

/// The shard folders named by `dirs`, read.
fn read_shards(dirs: &[PathBuf]) -> Result<Vec<ShardFolder>> {
    merge::find_shards(dirs)?.iter().map(|d| ShardFolder::read(d)).collect()
}

/// `ballbot sweep merge`: writes the merged `sweep.md` and `sweep.json`, returns the result.
pub fn merge_folders(args: &MergeArgs) -> Result<SweepResult> {
    let folders = read_shards(&args.dirs)?;
    let merged = merge::merge(&folders)?;
    for note in &merged.notes {
        eprintln!("note: {note}");
    }
    let out = match (&args.out, args.dirs.as_slice()) {
        (Some(out), _) => out.clone(),
        (None, [one]) if !ShardFolder::is_shard(one) => one.clone(),
        _ => folders[0]
            .dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
    };
    let text = write_result(&out, &merged.result)?;
    println!("{text}");
    println!(
        "merged {} runs from {} shard folders into {}",
        merged.result.runs.len(),
        folders.len(),
        out.display()
    );
    Ok(merged.result)
}
