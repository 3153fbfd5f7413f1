//! `ballbot run <scenario.toml>`: one run, as separate processes (default) or in one process,
//! recorded to MCAP, shown in Rerun, summarised on the terminal and in `summary.json`.

use super::remote::Gate;
use anyhow::{Context, Result};
use bus::Sample as BusSample;
use recording::{ChunkCompression, Recorder, RecorderConfig, RecorderStats};
use sim::Scenario;
use sim::lockstep::{RunError, SampleSink, run_in_process_with};
use sim::metrics::Summary;
use sim::reference::ReferenceSource;
use sim::startup::Startup;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;
use supervisor::cosim::{CoSimOptions, RunEnded, run_multi_process};
use viz::scene::{MOVER_PERIOD, MoverTrack};
use viz::{FoxgloveView, RerunMode, SCENE_METADATA, Scene, VizConfig, VizSink, VizTarget};

/// When the command started (set by `main`; a caller that does not set it counts from
/// [`run`]'s start).
static COMMAND_START: OnceLock<Instant> = OnceLock::new();

/// Marks the command's start, the origin of `summary.json`'s `startup_s`.
pub fn mark_command_start() {
    COMMAND_START.get_or_init(Instant::now);
}

/// Arguments of `ballbot run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The scenario file.
    #[arg(default_value = "scenarios/rest_to_rest.toml")]
    pub scenario: PathBuf,
    /// Output folder for `run.mcap`, `summary.json` (and `run.rrd` when saving).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run every component in this process (same components, same schedule).
    #[arg(long)]
    pub in_process: bool,
    /// Pace steps to the wall clock, at this factor of real time (default 1; finite, > 0).
    #[arg(
        long,
        value_name = "F",
        num_args = 0..=1,
        default_missing_value = "1.0",
        allow_negative_numbers = true,
        value_parser = super::flags::positive,
        conflicts_with = "in_process"
    )]
    pub realtime: Option<f64>,
    /// Rerun: off, auto (spawn the viewer if `rerun` is installed, else save), spawn, save,
    /// or `connect ADDR`.
    #[arg(long, num_args = 1..=2, value_names = ["MODE", "ADDR"], default_value = "auto")]
    pub rerun: Vec<String>,
    /// Override the scenario's duration, in seconds.
    #[arg(long, allow_negative_numbers = true, value_parser = super::flags::positive)]
    pub duration: Option<f64>,
    /// Override the scenario's controller law (hsmc-eso, pd-eso, lqr-3d).
    #[arg(long)]
    pub controller: Option<String>,
    /// Do not write the MCAP file (for measuring the cost of logging).
    #[arg(long)]
    pub no_mcap: bool,
    /// Compress the MCAP file's chunks with zstd at this level (1 to 22, default 1): about half
    /// the size, but on two cores the writer then falls behind an in-process run and slows it.
    #[arg(
        long,
        value_name = "LEVEL",
        num_args = 0..=1,
        default_missing_value = "1",
        value_parser = clap::value_parser!(u32).range(1..=22)
    )]
    pub mcap_zstd: Option<u32>,
    /// Use this run id (for `ballbot swap`) instead of a generated one.
    #[arg(long)]
    pub run_id: Option<String>,
    /// Accept controllers from other hosts at this zenoh locator (e.g. tcp/10.0.0.1:7447): they
    /// join with `--connect <locator>` and the run key printed here (`BALLBOT_RUN_KEY` if set,
    /// else a fresh random one), as standbys (`ballbot swap <run-id> --to <instance>`), or, with
    /// `[controller] remote = true`, the first one as the run's controller.
    #[arg(long, value_name = "LOCATOR", conflicts_with = "in_process")]
    pub listen: Option<String>,
}

/// Every sample of a run goes to the MCAP recorder and the Rerun sink.
pub struct RunSinks {
    recorder: Option<Recorder>,
    viz: Option<VizSink>,
    error: Option<anyhow::Error>,
}

impl RunSinks {
    /// Sinks writing to `recorder` and `viz` (either may be absent).
    pub fn new(recorder: Option<Recorder>, viz: Option<VizSink>) -> Self {
        Self { recorder, viz, error: None }
    }

    /// Closes the MCAP file (always first: it is the record of the run), then flushes the Rerun
    /// stream; reports the first recording error, or the MCAP file's counters. A Rerun stream
    /// that cannot be completed (a viewer closed or unreachable) is a warning, not a failure:
    /// the MCAP file replays it.
    pub fn finish(mut self) -> Result<Option<RecordingReport>> {
        let mcap = self.recorder.take().map(Recorder::finish).transpose();
        let viz = self.viz.take().map(VizSink::finish).transpose();
        if let Some(e) = self.error.take() {
            return Err(e.context("recording the run"));
        }
        let stats = mcap?;
        if let Err(e) = viz {
            eprintln!(
                "warning: the Rerun stream did not complete ({e}); the run is in its run.mcap, \
                 `ballbot replay` shows it"
            );
        }
        Ok(stats.map(|s| RecordingReport::of(&s)))
    }
}

/// What `summary.json` says of the MCAP file: its size, and whether the writer kept up.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RecordingReport {
    /// Size of the file \[bytes\].
    pub file_bytes: u64,
    /// Messages written, all channels.
    pub messages: u64,
    /// Times the lockstep found the writer's queue full and waited for it.
    pub backpressure_events: u64,
    /// Total time of those waits \[s\].
    pub backpressure_wait_s: f64,
    /// CPU time of the writer thread \[s\].
    pub writer_cpu_s: f64,
}

impl RecordingReport {
    /// The report of a finished recording.
    pub fn of(stats: &RecorderStats) -> Self {
        Self {
            file_bytes: stats.file_bytes,
            messages: stats.messages.values().chain(stats.derived_messages.values()).sum(),
            backpressure_events: stats.backpressure_events,
            backpressure_wait_s: stats.backpressure_wait.as_secs_f64(),
            writer_cpu_s: stats.writer_cpu.as_secs_f64(),
        }
    }
}

/// `summary.json`: the run's summary and, when it was recorded, its MCAP file's report.
#[derive(serde::Serialize)]
struct SummaryFile<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    recording: Option<RecordingReport>,
}

impl SampleSink for RunSinks {
    fn record<T: BusSample>(&mut self, sample: &T) {
        if self.error.is_some() {
            return;
        }
        // Converted for each sink apart: the recorder's conversion is built straight into its
        // batch, not copied there from one shared here.
        if let Some(viz) = &mut self.viz
            && let Err(e) = viz.consume_sample(&sample.to_any())
        {
            self.error = Some(e.into());
        }
        if let Some(rec) = &mut self.recorder {
            match rec.log(sample.to_any()) {
                Ok(Some(backpressure)) => {
                    if let Some(viz) = &mut self.viz {
                        let _ = viz.consume_sample(&backpressure.into());
                    }
                }
                Ok(None) => {}
                Err(e) => self.error = Some(e.into()),
            }
        }
    }

    /// SIGINT or SIGTERM (recorded by the handler [`run`] starts for an in-process run).
    fn interrupted(&self) -> bool {
        bus::termination_requested()
    }
}

/// Loads the scenario and applies the command-line overrides; a value the file allows but an
/// override makes impossible is blamed on the flag (`--duration 0.0001: ...`).
pub fn load_scenario(path: &Path, duration: Option<f64>, law: Option<&str>) -> Result<Scenario> {
    let mut scenario = Scenario::load(path)?;
    let mut flags = Vec::new();
    if let Some(d) = duration {
        scenario.duration_s = d;
        flags.push(format!("--duration {d}"));
    }
    if let Some(name) = law {
        scenario.controller.config.law = supervisor::role::parse_law(name)?;
        scenario.controller.exec = None;
        flags.push(format!("--controller {name}"));
    }
    scenario.validate().map_err(|m| anyhow::anyhow!("{}: {m}", flags.join(", ")))?;
    Ok(scenario)
}

/// The viewer's static scene: robot, tilt bound, obstacles, movers (sampled over the run), and
/// the RRT* tree and waypoints.
pub fn scene_of(scenario: &Scenario, source: &ReferenceSource) -> Result<Scene> {
    let mut scene = Scene::new(scenario.params);
    scene.tilt_bound_rad = Some(scenario.controller.config.theta_max);
    scene.duration_s = Some(scenario.duration_s);
    if let Some(config) = &scenario.planner {
        scene.obstacles = config.polygons()?.iter().map(|p| p.vertices().to_vec()).collect();
        let samples = (scenario.duration_s / MOVER_PERIOD).floor() as usize + 1;
        scene.movers = (config.movers.iter())
            .map(|m| MoverTrack {
                radius: m.radius,
                centres: (0..samples)
                    .map(|k| m.at(k as f64 * MOVER_PERIOD, &config.map).centre)
                    .collect(),
            })
            .collect();
    }
    if let Some(plan) = source.planned() {
        if let Some(tree) = &plan.tree {
            scene.tree_edges = tree
                .parents
                .iter()
                .enumerate()
                .filter_map(|(i, parent)| parent.map(|p| [tree.nodes[p], tree.nodes[i]]))
                .collect();
        }
        scene.waypoints = plan.waypoints.clone().unwrap_or_default();
    }
    Ok(scene)
}

/// The run's MCAP recorder with Foxglove's well-known schemas beside our channels (`/tf`,
/// `/scene`, `/pose`, `/log`) and the scene in the metadata ([`SCENE_METADATA`], which
/// `ballbot replay` draws): a file any viewer shows.
pub fn viewable_recorder(path: &Path, config: RecorderConfig, scene: &Scene) -> Result<Recorder> {
    let foxglove = Box::new(FoxgloveView::new(scene.clone())?);
    let mut recorder = Recorder::create_with_derived(path, config, Some(foxglove))?;
    recorder.write_metadata(SCENE_METADATA, scene.to_metadata()?)?;
    Ok(recorder)
}

/// Opens the gate of `ballbot run --listen <locator>` for run `run` and prints its run key;
/// with `[controller] remote = true` makes the run's first controller the proxy of the first
/// remote that joins (`ballbot remote-proxy --gate <socket>`).
fn listen_for_remote(scenario: &mut Scenario, locator: &str, run: &bus::RunId) -> Result<Gate> {
    let key = super::remote::run_key()?;
    let hex = key.hex();
    let gate = Gate::open(locator, key, run, scenario.controller.remote)?;
    if scenario.controller.remote {
        let me = std::env::current_exe().context("finding the ballbot executable")?;
        let socket = gate.socket().display().to_string();
        let proxy = [me.display().to_string(), "remote-proxy".into(), "--gate".into(), socket];
        scenario.controller.exec = Some(proxy.to_vec());
        scenario.controller.fmu = None;
        println!("listening for the remote controller at {locator}; run key {hex}");
    } else {
        println!("listening for remote standby controllers at {locator}; run key {hex}");
    }
    Ok(gate)
}

/// Runs `ballbot run`.
pub fn run(args: &RunArgs) -> Result<Summary> {
    let mut scenario = load_scenario(&args.scenario, args.duration, args.controller.as_deref())?;
    // A run that listens for remotes needs its id before it starts (its gate and proxies).
    let run_id = match (&args.run_id, &args.listen) {
        (Some(id), _) => Some(id.clone()),
        (None, Some(_)) => Some(bus::RunId::generate().to_string()),
        (None, None) => None,
    };
    // Held until the run is over: dropped, it ends the remotes' proxies and tells the remotes.
    let _gate = match (&args.listen, &run_id) {
        (Some(locator), Some(id)) => {
            Some(listen_for_remote(&mut scenario, locator, &bus::RunId::new(id)?)?)
        }
        _ if scenario.controller.remote => anyhow::bail!(
            "{}: [controller] remote = true needs `ballbot run --listen tcp/ADDR:PORT`, where \
             the remote controller joins",
            args.scenario.display()
        ),
        _ => None,
    };
    if args.in_process
        && let Some(command) = scenario.external_controller()
    {
        return Err(RunError::ExternalController(command).into());
    }
    // An FMU plant or controller the lockstep cannot step is refused before any process starts.
    crate::fmi_import::plant::check(&scenario)?;
    crate::fmi_import::controller::check(&scenario)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let scenario_text = std::fs::read_to_string(&args.scenario)?;
    let planning = Instant::now();
    let source = ReferenceSource::plan(&scenario).map_err(|e| anyhow::anyhow!("{e}"))?;
    let planned = Instant::now();
    let scene = scene_of(&scenario, &source)?;
    let recorder = if args.no_mcap {
        None
    } else {
        let compression = args.mcap_zstd.map_or(ChunkCompression::None, ChunkCompression::Zstd);
        let config = RecorderConfig { scenario_text, compression, ..Default::default() };
        Some(viewable_recorder(&out.join("run.mcap"), config, &scene)?)
    };
    let mode = RerunMode::parse(&args.rerun[0], args.rerun.get(1).map(String::as_str))?;
    let target: VizTarget = mode.open(&scenario.name, &out.join("run.rrd"))?;
    eprintln!("{target}");
    let viz = match target.stream() {
        Some(stream) => Some(VizSink::new(stream.clone(), scene, VizConfig::default())?),
        None => None,
    };
    let mut sinks = RunSinks::new(recorder, viz);
    let before_run = CommandShare::measured(planning, planned);
    let result = if args.in_process {
        // From here SIGINT and SIGTERM are recorded, and the runner ends the run on them with
        // its summary (`outcome` interrupted) instead of the process dying.
        bus::termination_requested();
        run_in_process_with(&scenario, source, &mut sinks).map_err(anyhow::Error::from)
    } else {
        let options = CoSimOptions { realtime: args.realtime, run_id };
        run_multi_process(&args.scenario, &scenario, source, &mut sinks, &options)
    };
    let summary = match result {
        Ok(summary) => before_run.added_to(summary),
        Err(e) => {
            // The run's record up to its end, then why it ended.
            let ended = match e.downcast_ref::<RunError>() {
                Some(RunError::Ended { summary, .. }) => Some(summary.as_ref()),
                _ => e.downcast_ref::<RunEnded>().map(|ended| &ended.summary),
            };
            if let Some(summary) = ended {
                let recording = sinks.finish().ok().flatten();
                write_summary(&out, &before_run.added_to(summary.clone()), recording)?;
            }
            return Err(e);
        }
    };
    let recording = sinks.finish()?;
    drop(target);
    if let Some(r) = &recording {
        println!(
            "run.mcap: {:.1} MB, {} messages, {} waits for the writer ({:.1} ms)",
            r.file_bytes as f64 / 1e6,
            r.messages,
            r.backpressure_events,
            r.backpressure_wait_s * 1e3
        );
    }
    write_summary(&out, &summary, recording)?;
    print_summary(&summary, &out);
    Ok(summary)
}

/// The command's share of the start-up, before the runner starts the components: its own
/// start, planning and the outputs, as [`Startup`] parts.
#[derive(Clone, Copy)]
struct CommandShare(Startup);

impl CommandShare {
    /// Measured now, the runner about to start: planning from `planning` to `planned`.
    fn measured(planning: Instant, planned: Instant) -> Self {
        let start = *COMMAND_START.get_or_init(|| planning);
        Self(Startup {
            launch_s: planning.duration_since(start).as_secs_f64(),
            planning_s: planned.duration_since(planning).as_secs_f64(),
            outputs_s: planned.elapsed().as_secs_f64(),
            ..Startup::default()
        })
    }

    /// `summary` with this share added to the runner's start-up.
    fn added_to(self, mut summary: Summary) -> Summary {
        summary.startup = summary.startup.map(|runner| runner.startup.plus(self.0).report());
        summary
    }
}

/// Writes `out/summary.json`.
fn write_summary(out: &Path, summary: &Summary, recording: Option<RecordingReport>) -> Result<()> {
    let file = SummaryFile { summary, recording };
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&file)? + "\n")?;
    Ok(())
}

fn print_summary(s: &Summary, out: &Path) {
    println!(
        "{}: {} steps, {:.3} s simulated in {:.3} s ({:.1}x real time), {} deadline misses, {} faults",
        s.scenario,
        s.steps,
        s.sim_time_s,
        s.wall_time_s,
        s.real_time_factor,
        s.deadline_misses,
        s.faults
    );
    let goal = s.time_to_goal_s.map_or("not reached".to_string(), |t| format!("{t:.2} s"));
    let clearance =
        s.min_clearance_m.map_or(String::new(), |c| format!(", min clearance {c:.4} m"));
    println!(
        "max tilt {:.4} rad, time to goal {goal}, peak wheel torque {:.3} N m{clearance}",
        s.max_tilt_rad, s.peak_torque_nm
    );
    if let Some(r) = &s.startup {
        let p = &r.startup;
        let ms = |s: f64| format!("{:.1}", s * 1e3);
        println!(
            "start-up {} ms: launch {}, planning {}, outputs {}, spawn {}, joins {} ms",
            ms(r.startup_s),
            ms(p.launch_s),
            ms(p.planning_s),
            ms(p.outputs_s),
            ms(p.spawn_s),
            ms(p.joins_s)
        );
    }
    println!("{:<6} {:>12} {:>12} {:>12} {:>12}", "output", "ISE", "ITSE", "IAE", "ITAE");
    for (name, c) in &s.metrics {
        println!("{name:<6} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e}", c.ise, c.itse, c.iae, c.itae);
    }
    println!("wrote {}", out.display());
}
