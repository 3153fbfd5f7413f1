//! Per-step cost of each law, with and without an active QP, of the estimator, and of the
//! whole closed loop (plant + estimator + controller) at 1 kHz.
//!
//! First prints median and p99 of individually timed steps (criterion reports means and
//! medians but no tail), then runs the criterion benchmarks.
//! The run's `[safety]` filter with the obstacle rows is timed alone (`filter, ...`).
//! Run: `cargo bench -p controller --bench step`. The individually timed medians and p99s
//! (microseconds) and the closed loop's step go to `docs/bench/step.json` before criterion
//! starts, named by the case (`hsmc_eso_qp_active_median_us`, `..._p99_us`, `closed_loop_us`).

use controller::config::{BarrierForm, SafetyConfig, SafetyMode};
use controller::io::HalfPlane;
use controller::safety::TiltFilter;
use controller::{Controller, ControllerConfig, Estimate, Law, Reference, flags};
use criterion::Criterion;
use estimator::{Estimator, EstimatorConfig};
use model::Params;
use plant::{NoiseConfig, Plant, PlantConfig};
use std::hint::black_box;
use std::time::Instant;

#[path = "../../cli/benches/common/record.rs"]
mod record;

use record::{Record, command_line};

const PERIOD: f64 = 1e-3;

/// Upright-ish: every constraint holds, the filter passes the nominal without a solve. (Yaw at
/// its reference, so the yaw integral does not wind up over the repeated steps.)
fn calm() -> Estimate {
    Estimate {
        q: [0.01, -0.02, 0.01, 0.02, 0.0],
        dq: [0.05, 0.02, 0.05, -0.05, 0.0],
        disturbance: [0.1, 0.5, -0.1, 0.4],
    }
}

/// Near the cone's boundary and tilting outwards: the ECBF row is violated, the QP runs.
fn leaning() -> Estimate {
    Estimate {
        q: [0.0, 0.0, 0.08, 0.05, 0.0],
        dq: [0.0, 0.0, 0.6, 0.5, 0.0],
        disturbance: [0.0, 4.0, 0.0, 4.0],
    }
}

fn controller(law: Law, ecbf: Option<bool>) -> Controller {
    with_form(law, ecbf, BarrierForm::Polygon)
}

fn with_form(law: Law, ecbf: Option<bool>, form: BarrierForm) -> Controller {
    let mut cfg = ControllerConfig { law, ..ControllerConfig::default() };
    cfg.ecbf.enabled = ecbf;
    cfg.ecbf.form = form;
    Controller::new(&Params::default(), &cfg, PERIOD).expect("config")
}

fn cases() -> Vec<(&'static str, Controller, Estimate)> {
    let cone = |e| (with_form(Law::HsmcEso, None, BarrierForm::Paper), e);
    let (cone_idle, cone_active) = (cone(calm()), cone(leaning()));
    vec![
        ("hsmc-eso, ECBF idle", controller(Law::HsmcEso, None), calm()),
        ("hsmc-eso, QP active", controller(Law::HsmcEso, None), leaning()),
        ("hsmc-eso, cone idle", cone_idle.0, cone_idle.1),
        ("hsmc-eso, cone QP active", cone_active.0, cone_active.1),
        ("hsmc-eso, no ECBF", controller(Law::HsmcEso, Some(false)), calm()),
        ("pd-eso", controller(Law::PdEso, None), calm()),
        ("lqr-3d", controller(Law::Lqr3d, None), calm()),
    ]
}

/// The run's `[safety] filter = "tilt+obstacles"` on a command, with four obstacle rows: at
/// rest away from them (no solve), moving at a wall 0.1 m ahead (the obstacle rows bind), and
/// that while leaning out of the cone (tilt and obstacle rows bind).
fn obstacle_filter_cases(record: &mut Record) {
    let safety = SafetyConfig { filter: SafetyMode::TiltObstacles, ..SafetyConfig::default() };
    let config = ControllerConfig::default();
    let filter = TiltFilter::of_run(&Params::default(), &config, &safety).unwrap().unwrap();
    let walls = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]].map(|normal| HalfPlane {
        normal,
        offset: 0.1,
        speed: 0.0,
    });
    let mut moving = calm();
    moving.dq[0] = 0.3;
    let mut both = leaning();
    both.dq[0] = 0.3;
    // HSMC-ESO's command at the calm estimate meets the tilt rows there.
    let reference = Reference::default();
    let nominal = controller(Law::HsmcEso, None).step(&calm(), &reference).unwrap().tau_v;
    for (name, est, solves) in [
        ("filter, obstacles idle", calm(), false),
        ("filter, obstacle rows active", moving, true),
        ("filter, tilt+obstacle active", both, true),
    ] {
        let mut filter = filter.clone();
        let walls = if solves { &walls[..] } else { &walls[..0] };
        let out = filter.filter_command(&est, walls, &nominal);
        assert_eq!(out.flags & flags::SAFETY_FILTERED != 0, solves, "{name}: {:?}", out);
        if solves {
            assert!(out.rows.mask >> 32 != 0, "{name}: an obstacle row binds: {:?}", out.rows);
        }
        percentiles(record, name, || {
            black_box(filter.filter_command(black_box(&est), walls, &nominal));
        });
    }
}

/// Times `f` 100 000 times, prints the median and p99 and records them as
/// `<name>_median_us` and `<name>_p99_us` (the name's words joined by `_`).
fn percentiles(record: &mut Record, name: &str, mut f: impl FnMut()) {
    let n = 100_000;
    for _ in 0..1000 {
        f();
    }
    let mut ns: Vec<u128> = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_nanos()
        })
        .collect();
    ns.sort_unstable();
    let (median, p99) = (ns[n / 2], ns[n * 99 / 100]);
    println!("{name:<28} median {median:>7} ns   p99 {p99:>7} ns");
    let key: Vec<&str> =
        name.split(|c: char| !c.is_ascii_alphanumeric()).filter(|w| !w.is_empty()).collect();
    let key = key.join("_").to_lowercase();
    record.figure(format!("{key}_median_us"), format!("{:.2}", median as f64 / 1e3));
    record.figure(format!("{key}_p99_us"), format!("{:.2}", p99 as f64 / 1e3));
}

fn closed_loop() -> (Plant, Estimator, Controller) {
    let params = Params::default();
    // Measurement noise keeps the state from decaying into subnormal floats over the millions
    // of benchmark steps (which would time the FPU's slow path, not the code).
    let plant_cfg = PlantConfig {
        initial_q: [0.0, 0.0, 0.05, 0.05, 0.1],
        noise: Some(NoiseConfig { std_dev: [1e-4; 5], seed: 1 }),
        ..Default::default()
    };
    (
        Plant::new(&params, plant_cfg, PERIOD).expect("plant"),
        Estimator::new(&params, &EstimatorConfig::default(), PERIOD).expect("estimator"),
        controller(Law::HsmcEso, None),
    )
}

fn loop_step(plant: &mut Plant, est: &mut Estimator, ctl: &mut Controller, applied: &mut [f64; 3]) {
    let e = est.step(&plant.measurement(), applied).expect("estimate");
    let e = Estimate { q: e.q, dq: e.dq, disturbance: e.disturbance };
    let cmd = ctl.step(&e, &Reference::default()).expect("command");
    plant.step(&cmd.tau_v).expect("plant");
    *applied = cmd.tau_v;
}

fn main() {
    let mut record = Record::new("step");
    let reference = Reference::default();
    for (name, mut c, e) in cases() {
        let cmd = c.step(&e, &reference).expect("command");
        let active = cmd.flags & flags::QP_ACTIVE != 0;
        assert_eq!(active, name.contains("QP active"), "{name}: flags {}", cmd.flags);
        percentiles(&mut record, name, || {
            black_box(c.step(black_box(&e), &reference).expect("command"));
        });
    }
    obstacle_filter_cases(&mut record);
    let mut est = Estimator::new(&Params::default(), &EstimatorConfig::default(), PERIOD).unwrap();
    percentiles(&mut record, "estimator", || {
        black_box(est.step(black_box(&[0.01, 0.02, 0.03, 0.04, 0.05]), &[0.1, 0.2, 0.0]).unwrap());
    });
    let (mut plant, mut est, mut ctl) = closed_loop();
    let mut applied = [0.0; 3];
    let steps = 20_000;
    let t = Instant::now();
    for _ in 0..steps {
        loop_step(&mut plant, &mut est, &mut ctl, &mut applied);
    }
    let wall = t.elapsed().as_secs_f64();
    record.figure("closed_loop_us", format!("{:.2}", wall / steps as f64 * 1e6));
    record.write(&command_line("controller", "step"));
    println!(
        "closed loop at 1 kHz (plant 1 RK4 substep, noise + estimator + hsmc-eso/ECBF): \
         {:.2} us/step, real-time factor {:.0}",
        wall / steps as f64 * 1e6,
        steps as f64 * PERIOD / wall
    );

    let mut crit = Criterion::default().configure_from_args();
    for (name, mut c, e) in cases() {
        crit.bench_function(name, |b| b.iter(|| c.step(black_box(&e), &reference).unwrap()));
    }
    let (mut plant, mut est, mut ctl) = closed_loop();
    let mut applied = [0.0; 3];
    crit.bench_function("closed loop step", |b| {
        b.iter(|| loop_step(&mut plant, &mut est, &mut ctl, &mut applied))
    });
    crit.final_summary();
}
