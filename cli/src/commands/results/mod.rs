//! `ballbot results [--check]`: regenerates every result the README publishes, from the code as
//! it is: Table 2 (scenario 3) in the paper's setting and in the cone-consistent one beside the
//! paper's numbers, the findings the prose states (who tracks best, who stays inside the tilt
//! bound, who arrives first, on scenarios 1 and 3), the disturbance peaks and the sweep's
//! record. It writes `docs/results.md` and the README's section between the markers
//! [`BEGIN`] and [`END`], and every figure of the prose under "Where we differ from the paper"
//! and of the pushes under "Obstacles in the loop" between its inline markers ([`differ`],
//! [`push`], [`inline`]) and of the movers' paragraphs ([`movers`]), and every benchmark figure the README quotes from the benchmarks'
//! own files under `docs/bench/` ([`bench`]), the movers sweeps' from their committed files under
//! `docs/sweeps/` (written by `--sweeps`, their first seeds re-run and checked bit for bit) with
//! the figure of their paths (`docs/figures/movers_paths.png`); with `--check` it writes nothing and fails,
//! naming the first figure or line that differs, when either file is not what the code and the
//! benchmark files give. The benchmark figures are checked first, so a moved one fails at once.
//!
//! Every run is in process (bit-identical to the multi-process runs, see
//! `cli/tests/cosim_determinism.rs`), so the output is the same on every machine.

mod bench;
mod differ;
mod inline;
mod movers;
mod push;

use crate::commands::compare::{with_law, with_variant};
use crate::commands::sweep::{Definition, Ranges};
use anyhow::{Context, Result, bail};
use bus::samples::command_flags;
use controller::Law;
use controller::config::BarrierForm;
use report::metrics::tilt;
use report::table::significant;
use report::{RunTrace, Variant};
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process};
use sim::metrics::{OUTPUTS, Summary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The line that opens the generated part of the README.
pub const BEGIN: &str = "<!-- results:begin (written by `ballbot results`; do not edit) -->";
/// The line that closes it.
pub const END: &str = "<!-- results:end -->";

/// Arguments of `ballbot results`.
#[derive(Debug, Clone, clap::Args)]
pub struct ResultsArgs {
    /// Compare instead of writing: fail if a file differs from what the code produces.
    #[arg(long)]
    pub check: bool,
    /// The results page.
    #[arg(long, default_value = "docs/results.md")]
    pub out: PathBuf,
    /// The README whose generated section is rewritten.
    #[arg(long, default_value = "README.md")]
    pub readme: PathBuf,
    /// The folder of the scenario files.
    #[arg(long, default_value = "scenarios")]
    pub scenarios: PathBuf,
    /// The folder of the benchmarks' figures files (`<bench>.json`, written by the benchmarks).
    #[arg(long, default_value = "docs/bench")]
    pub bench: PathBuf,
    /// Also write the prose's figures as one JSON object, name to text (what the tests
    /// assert on besides the check).
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// The folder of the committed movers sweeps (`movers-replanned/`, `movers-static/`).
    #[arg(long, default_value = "docs/sweeps")]
    pub sweeps_dir: PathBuf,
    /// Run the committed movers sweeps in full and write them into --sweeps-dir (minutes)
    /// instead of reading them and re-running their first seeds.
    #[arg(long, conflicts_with = "check")]
    pub sweeps: bool,
    /// Where the figure of the movers' paths goes (`movers_paths.png` and `.svg`):
    /// `docs/figures` when absent, nowhere with --check unless given.
    #[arg(long)]
    pub plots: Option<PathBuf>,
}

/// Table 2 of the paper (scenario 3): ISE and IAE per output and controller, in the order of
/// `sim::metrics::OUTPUTS` and [`Law::ALL`], as printed.
const PAPER_TABLE_2: [[(&str, &str); 3]; 5] = [
    [("0.05", "2.001"), ("0.09", "2.464"), ("0.09", "2.651")],
    [("0.10", "2.422"), ("0.24", "3.890"), ("0.25", "3.936")],
    [("0.002", "0.3595"), ("0.003", "0.5235"), ("0.003", "0.4328")],
    [("0.0003", "0.1138"), ("0.0002", "0.0970"), ("0.0002", "0.0969")],
    [("4.4e-9", "0.0005"), ("7.4e-9", "0.0006"), ("1.4e-10", "8.6e-5")],
];

/// The tilt outputs and positions the paper's tracking claim is about.
const TRACKED: [&str; 4] = ["x", "y", "phi_x", "phi_y"];

/// Seconds after the push's start in which the disturbance is looked at.
const PUSH_WINDOW: f64 = 3.0;

/// Seeds of the published sweep.
const SWEEP_SEEDS: u64 = 100;

/// One scenario run once per built-in law, in the order of [`Law::ALL`].
struct Comparison {
    summaries: Vec<Summary>,
}

impl Comparison {
    fn of(scenario: &Scenario) -> Result<Self> {
        let summaries = Law::ALL
            .iter()
            .map(|&law| run_in_process(&with_law(scenario, law), &mut Discard))
            .collect::<Result<_, _>>()?;
        Ok(Self { summaries })
    }

    fn ise(&self, law: usize, output: &str) -> f64 {
        self.summaries[law].metrics[output].ise
    }

    fn iae(&self, law: usize, output: &str) -> f64 {
        self.summaries[law].metrics[output].iae
    }

    /// The law with the lowest ISE on `output`.
    fn best(&self, output: &str) -> usize {
        (0..Law::ALL.len())
            .min_by(|&a, &b| self.ise(a, output).total_cmp(&self.ise(b, output)))
            .unwrap()
    }

    /// `HSMC-ESO tracks x, y, phi_x and phi_y best` or which law is best on which output.
    fn tracking(&self) -> String {
        let best: Vec<usize> = TRACKED.iter().map(|o| self.best(o)).collect();
        if best.iter().all(|&b| b == best[0]) {
            return format!("{} tracks x, y, phi_x and phi_y best", Law::ALL[best[0]].label());
        }
        let each: Vec<String> = TRACKED
            .iter()
            .zip(&best)
            .map(|(o, &b)| format!("{o}: {}", Law::ALL[b].label()))
            .collect();
        format!("the best tracking is {}", each.join(", "))
    }

    /// `max tilt: HSMC-ESO 0.093 (inside), PD-ESO 0.100 (leaves it), ...`.
    fn tilts(&self, bound: f64) -> String {
        let each: Vec<String> = self
            .summaries
            .iter()
            .zip(Law::ALL)
            .map(|(s, law)| {
                let verdict = if s.max_tilt_rad <= bound { "inside" } else { "leaves it" };
                format!("{} {} ({verdict})", law.label(), significant(s.max_tilt_rad))
            })
            .collect();
        format!("max tilt against the {bound} rad bound: {}", each.join(", "))
    }

    /// `arrival: HSMC-ESO first at 22.3 s, PD-ESO 24.0 s, ...`.
    fn arrival(&self) -> String {
        let times: Vec<Option<f64>> = self.summaries.iter().map(|s| s.time_to_goal_s).collect();
        let first = (0..times.len())
            .filter(|&i| times[i].is_some())
            .min_by(|&a, &b| times[a].unwrap().total_cmp(&times[b].unwrap()));
        let each: Vec<String> = Law::ALL
            .iter()
            .zip(&times)
            .map(|(law, t)| match t {
                Some(t) => format!("{} {t:.1} s", law.label()),
                None => format!("{} does not arrive", law.label()),
            })
            .collect();
        let lead = first.map_or("nobody arrives".to_owned(), |i| {
            format!("{} arrives first", Law::ALL[i].label())
        });
        format!("{lead} ({})", each.join(", "))
    }

    /// `RMS wheel torque: ...` and who has the smallest.
    fn torque(&self) -> String {
        let each: Vec<String> = self
            .summaries
            .iter()
            .zip(Law::ALL)
            .map(|(s, law)| format!("{} {}", law.label(), significant(s.rms_torque_nm)))
            .collect();
        format!("RMS wheel torque (N m): {}", each.join(", "))
    }

    /// `min clearance from the obstacles (m): HSMC-ESO -0.013, ...` (a negative one touched
    /// an obstacle), for a scenario with obstacles.
    fn clearance(&self) -> Option<String> {
        let each: Option<Vec<String>> = self
            .summaries
            .iter()
            .zip(Law::ALL)
            .map(|(s, law)| {
                s.min_clearance_m.map(|c| format!("{} {}", law.label(), significant(c)))
            })
            .collect();
        Some(format!(
            "min clearance from the obstacles, footprint subtracted (m): {}",
            each?.join(", ")
        ))
    }

    /// The findings of one scenario, as Markdown list items.
    fn findings(&self, bound: f64) -> String {
        let yaw = Law::ALL[self.best("phi_z")].label();
        let clearance = self.clearance().map_or(String::new(), |c| format!("  - {c}\n"));
        format!(
            "  - {}\n  - {}\n  - {}\n  - {}\n{clearance}  - {yaw} is best on yaw (phi_z ISE)\n",
            self.tracking(),
            self.tilts(bound),
            self.arrival(),
            self.torque()
        )
    }
}

/// Every published result.
struct Results {
    paper: Comparison,
    cone: Comparison,
    scenario1_paper: Comparison,
    scenario1_cone: Comparison,
    bound: f64,
    /// Peak tilts in the window after the push: the three laws, then HSMC-ESO without ECBF.
    push: [f64; 4],
    /// HSMC-ESO with the paper's cone and with our polygon: scenario 1, then the push.
    barrier: [BarrierRun; 4],
    /// Scenario 3 (cone config) with our defaults: the polygon barrier and the tracking tube.
    defaults: Comparison,
    push_force: f64,
    /// Per law: runs inside the bound (with the sweep's allowance), runs, largest and median
    /// peak tilt.
    sweep: Vec<(String, usize, usize, f64, f64)>,
    /// The figures of "Where we differ from the paper".
    figures: Vec<differ::Figure>,
    /// The paths and movers of the re-run seeds of the movers sweeps.
    movers_plot: report::plot::Figure,
}

/// A scenario file as the paper's reproduction runs it: with the paper's barrier (Eq. 58) and
/// no tracking tube around the obstacles, whatever the file says (our defaults are the polygon,
/// compared in [`BarrierRun`], and a 0.06 m tube, compared in [`Comparison::clearance`]).
fn load(dir: &Path, file: &str) -> Result<Scenario> {
    let mut scenario = load_as_is(dir, file)?;
    scenario.controller.config.ecbf.form = BarrierForm::Paper;
    if let Some(planner) = &mut scenario.planner {
        planner.tracking_margin = 0.0;
    }
    Ok(scenario)
}

/// A scenario file with our defaults.
fn load_as_is(dir: &Path, file: &str) -> Result<Scenario> {
    Scenario::load(&dir.join(file)).with_context(|| format!("loading {file}"))
}

/// HSMC-ESO on one scenario with one barrier form: what the form changes.
struct BarrierRun {
    /// Commands flagged `QP_FALLBACK` (the hard QP infeasible).
    fallbacks: usize,
    peak_torque: f64,
    max_tilt: f64,
    arrival: Option<f64>,
}

impl BarrierRun {
    fn of(scenario: &Scenario, form: BarrierForm) -> Result<Self> {
        let run = with_variant(scenario, Variant { law: Law::HsmcEso, barrier: Some(form) });
        let mut trace = RunTrace::new();
        let summary = run_in_process(&run, &mut trace)?;
        Ok(Self {
            fallbacks: trace.commands_flagged(command_flags::QP_FALLBACK),
            peak_torque: summary.peak_torque_nm,
            max_tilt: summary.max_tilt_rad,
            arrival: summary.time_to_goal_s,
        })
    }

    /// `3 QP fallbacks, peak wheel torque 10.00 N m, max tilt 0.074 rad, arrival 20.1 s`.
    fn describe(&self) -> String {
        let arrival = self.arrival.map_or("no arrival".to_owned(), |t| format!("arrival {t:.1} s"));
        format!(
            "{} QP fallbacks, peak wheel torque {} N m, max tilt {} rad, {arrival}",
            self.fallbacks,
            significant(self.peak_torque),
            significant(self.max_tilt)
        )
    }
}

/// Peak tilt of `scenario` in the window after `from`.
fn window_peak(scenario: &Scenario, from: f64) -> Result<f64> {
    let mut trace = RunTrace::new();
    run_in_process(scenario, &mut trace)?;
    Ok(trace
        .truth
        .iter()
        .filter(|t| (from..=from + PUSH_WINDOW).contains(&t.header.sim_time))
        .map(|t| tilt(&t.q))
        .fold(0.0, f64::max))
}

impl Results {
    fn compute(dir: &Path, sweeps: &movers::SweepFiles) -> Result<Self> {
        let paper_config = load(dir, "indoor_rrt.toml")?;
        let pushed = load(dir, "push_disturbance.toml")?;
        let Some(push) = pushed.plant.pushes.first() else {
            bail!("push_disturbance.toml has no push");
        };
        let (start, push_force) =
            (push.start, push.force.iter().map(|f| f * f).sum::<f64>().sqrt());
        let mut push_peaks = [0.0; 4];
        for (i, &law) in Law::ALL.iter().enumerate() {
            push_peaks[i] = window_peak(&with_law(&pushed, law), start)?;
        }
        let mut unfiltered = with_law(&pushed, Law::HsmcEso);
        unfiltered.controller.config.ecbf.enabled = Some(false);
        push_peaks[3] = window_peak(&unfiltered, start)?;
        let swept = load(dir, "rest_to_rest_cone.toml")?;
        let definition = Definition {
            scenario: swept.clone(),
            ranges: Ranges::default(),
            controllers: Law::ALL.iter().map(|l| l.name().to_owned()).collect(),
            first_seed: 1,
            seeds: SWEEP_SEEDS,
        };
        let result = differ::sweep_on_all_cores(&definition)?;
        let sweep = result
            .distributions
            .iter()
            .map(|d| {
                let tilt = d.metrics.iter().find(|m| m.metric == "max_tilt_rad");
                let (max, median) =
                    tilt.map_or((f64::NAN, f64::NAN), |m| (m.quantiles.max, m.quantiles.median));
                (d.controller.clone(), d.inside_bound, d.runs, max, median)
            })
            .collect();
        let scenario1 = load(dir, "rest_to_rest.toml")?;
        let defaults_scenario3 = load_as_is(dir, "indoor_rrt_cone.toml")?;
        let defaults = Comparison::of(&defaults_scenario3)?;
        let mut figures = differ::figures(
            &scenario1,
            &load_as_is(dir, "rest_to_rest_cone.toml")?,
            &defaults_scenario3,
        )?;
        figures.extend(push::figures(&defaults_scenario3)?);
        let movers =
            movers::figures(&load_as_is(dir, "indoor_movers.toml")?, &defaults_scenario3, sweeps)?;
        figures.extend(movers.figures);
        let barrier = [
            BarrierRun::of(&scenario1, BarrierForm::Paper)?,
            BarrierRun::of(&scenario1, BarrierForm::Polygon)?,
            BarrierRun::of(&pushed, BarrierForm::Paper)?,
            BarrierRun::of(&pushed, BarrierForm::Polygon)?,
        ];
        Ok(Self {
            barrier,
            defaults,
            bound: paper_config.controller.config.theta_max,
            paper: Comparison::of(&paper_config)?,
            cone: Comparison::of(&load(dir, "indoor_rrt_cone.toml")?)?,
            scenario1_paper: Comparison::of(&scenario1)?,
            scenario1_cone: Comparison::of(&swept)?,
            push: push_peaks,
            push_force,
            sweep,
            figures,
            movers_plot: movers.plot,
        })
    }

    /// Table 2, paper beside ours in both settings.
    fn table(&self) -> String {
        let mut out = String::from(
            "| output | controller | ISE paper | ISE ours, paper config | ISE ours, cone config \
             | IAE paper | IAE ours, paper config | IAE ours, cone config |\n\
             |---|---|---|---|---|---|---|---|\n",
        );
        for (o, output) in OUTPUTS.iter().enumerate() {
            for (l, law) in Law::ALL.iter().enumerate() {
                let (ise, iae) = PAPER_TABLE_2[o][l];
                let _ = writeln!(
                    out,
                    "| {output} | {} | {ise} | {} | {} | {iae} | {} | {} |",
                    law.label(),
                    significant(self.paper.ise(l, output)),
                    significant(self.cone.ise(l, output)),
                    significant(self.paper.iae(l, output)),
                    significant(self.cone.iae(l, output)),
                );
            }
        }
        out
    }

    /// The README's generated section: the table and the findings.
    fn readme_section(&self) -> String {
        let b = self.bound;
        format!(
            "{BEGIN}\n{}\nWhat the table's runs show (`ballbot results` writes this from them):\n\n\
             - Scenario 3, cone config:\n{}- Scenario 3, paper config:\n{}\
             - Scenario 1, cone config (`rest_to_rest_cone.toml`):\n{}\
             - Scenario 1, paper config (`rest_to_rest.toml`):\n{}\n\
             **Disturbance** (`scenarios/push_disturbance.toml`, a {} N push on the body at \
             t = 8 s): in the {PUSH_WINDOW} s after it the tilt peaks at {} rad with HSMC-ESO, {} \
             with PD-ESO and {} with LQR-3D; with the ECBF switched off HSMC-ESO reaches {} rad.\n\
             **Tilt barrier** (HSMC-ESO, hard QP; every run above uses the paper's cone, \
             `form = \"paper\"`): on `rest_to_rest.toml` the paper's cone gives {}, our polygon \
             (the default) {}; on `push_disturbance.toml` the cone gives {}, the polygon {}.\n\
             **Our defaults** (scenario 3, cone config, with the polygon barrier and the 0.06 m \
             tracking tube around the obstacles, `[planner] tracking_margin`):\n{}\n\
             **Sweep** ({SWEEP_SEEDS} seeds of `rest_to_rest_cone.toml`, masses and inertias \
             within +-20 %, one random 20-40 N push each): {}.\n{END}",
            self.table(),
            self.cone.findings(b),
            self.paper.findings(b),
            self.scenario1_cone.findings(b),
            self.scenario1_paper.findings(b),
            significant(self.push_force),
            significant(self.push[0]),
            significant(self.push[1]),
            significant(self.push[2]),
            significant(self.push[3]),
            self.barrier[0].describe(),
            self.barrier[1].describe(),
            self.barrier[2].describe(),
            self.barrier[3].describe(),
            self.defaults.findings(b),
            self.sweep
                .iter()
                .map(|(c, inside, runs, max, median)| format!(
                    "{c} stays within {b} rad + 1 mrad in {inside} of {runs} runs (largest peak \
                     {}, median {})",
                    significant(*max),
                    significant(*median)
                ))
                .collect::<Vec<_>>()
                .join("; "),
        )
    }

    /// `docs/results.md`.
    fn page(&self) -> String {
        format!(
            "# Published results\n\nWritten by `ballbot results` from in-process runs of the \
             scenario files; `ballbot results --check` (run by the tests) fails when the code \
             no longer produces them. The README includes the same section.\n\n{}\n",
            self.readme_section()
        )
    }
}

/// The README with its generated section replaced by `section`.
fn with_section(readme: &str, section: &str) -> Result<String> {
    let (Some(start), Some(end)) = (readme.find(BEGIN), readme.find(END)) else {
        bail!("the README has no `{BEGIN}` ... `{END}` section");
    };
    Ok(format!("{}{section}{}", &readme[..start], &readme[end + END.len()..]))
}

/// The first line where `ours` and `theirs` differ, for the message.
fn first_difference(ours: &str, theirs: &str) -> String {
    let (mut a, mut b) = (ours.lines(), theirs.lines());
    for n in 1.. {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => continue,
            (x, y) => {
                return format!(
                    "line {n}:\n  the code produces: {}\n  the file says:     {}",
                    x.unwrap_or("(end)"),
                    y.unwrap_or("(end)")
                );
            }
        }
    }
    unreachable!()
}

/// `text` with the figures of `kind` filled in; with `check`, an error naming the first figure
/// whose text is not its value.
fn fill_checked<N: AsRef<str>>(
    text: &str,
    figures: &[(N, String)],
    kind: &inline::Kind,
    check: bool,
    readme: &Path,
) -> Result<String> {
    let filled = inline::fill(text, figures, kind)
        .with_context(|| format!("the figures in {}", readme.display()))?;
    if let (true, Some(moved)) = (check, filled.moved.first()) {
        bail!("{}, {moved}", readme.display());
    }
    Ok(filled.text)
}

/// Runs `ballbot results`.
pub fn run(args: &ResultsArgs) -> Result<()> {
    let readme_now = std::fs::read_to_string(&args.readme)
        .with_context(|| format!("reading {}", args.readme.display()))?;
    let benched = bench::figures(&args.bench)?;
    let readme_now = fill_checked(&readme_now, &benched, &inline::BENCH, args.check, &args.readme)?;
    let sweeps = movers::SweepFiles { dir: &args.sweeps_dir, rewrite: args.sweeps };
    let results = Results::compute(&args.scenarios, &sweeps)?;
    let readme_now =
        fill_checked(&readme_now, &results.figures, &inline::RESULT, args.check, &args.readme)?;
    let readme = with_section(&readme_now, &results.readme_section())?;
    if let Some(path) = &args.figures {
        let figures: serde_json::Map<String, serde_json::Value> =
            results.figures.iter().map(|(n, v)| ((*n).to_owned(), v.clone().into())).collect();
        std::fs::write(path, serde_json::to_string_pretty(&figures)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let plots = args.plots.clone().or_else(|| (!args.check).then(|| PathBuf::from("docs/figures")));
    if let Some(dir) = plots {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        results.movers_plot.write(&dir, movers::PLOT_STEM)?;
    }
    let page = results.page();
    for (path, text) in [(&args.readme, &readme), (&args.out, &page)] {
        if args.check {
            let now = std::fs::read_to_string(path).unwrap_or_default();
            if now != *text {
                bail!(
                    "{} differs from the results: {}",
                    path.display(),
                    first_difference(text, &now)
                );
            }
        } else {
            std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    eprintln!(
        "{} {} and {}",
        if args.check { "checked" } else { "wrote" },
        args.readme.display(),
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_section_is_replaced_and_a_difference_is_named() {
        let readme = format!("intro\n{BEGIN}\nold\n{END}\noutro\n");
        let new = with_section(&readme, &format!("{BEGIN}\nnew\n{END}")).unwrap();
        assert_eq!(new, format!("intro\n{BEGIN}\nnew\n{END}\noutro\n"));
        assert!(with_section("no markers", "x").is_err());
        let diff = first_difference("a\nb 0.093\n", "a\nb 0.094\n");
        assert!(diff.starts_with("line 2:") && diff.contains("0.093") && diff.contains("0.094"));
    }
}
