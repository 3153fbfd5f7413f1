//! `ballbot plan <scenario>`: plans the scenario's reference, prints the minimum time and its
//! certificate, writes the dense reference (CSV) and a plot of map, tree, waypoints and
//! trajectory (SVG).

use anyhow::{Context, Result, anyhow};
use sim::Scenario;
use std::path::PathBuf;

/// Arguments of `ballbot plan`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlanArgs {
    /// The scenario file (its `[planner]` table, robot and control period).
    pub scenario: PathBuf,
    /// Output folder for `reference.csv` and `plan.svg` (default `runs/<name>/plan`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object (`duration_s`, `samples`, `certificate`, ...) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ballbot plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let config = scenario
        .planner
        .as_ref()
        .ok_or_else(|| anyhow!("{}: no [planner] table to plan", args.scenario.display()))?;
    let plan = planner::plan(config, &scenario.params, scenario.control_period_s)
        .with_context(|| format!("planning {}", args.scenario.display()))?;
    let out =
        args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name).join("plan"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("reference.csv"), plan.to_csv())?;
    planner::plot::write_svg(&plan, config, &out.join("plan.svg"))?;
    let summary = plan.summary();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let c = &plan.certificate;
        println!(
            "{}: arrival in {:.3} s ({} samples at {} s)",
            scenario.name,
            plan.duration_s,
            plan.samples(),
            scenario.control_period_s
        );
        println!("certificate: {}", serde_json::to_string(c)?);
        println!("wrote {}/reference.csv and {}/plan.svg", out.display(), out.display());
    }
    Ok(())
}
