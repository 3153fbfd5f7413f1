//! Issue 6, "Show": a run survives components killed with SIGKILL (controller and estimator 20
//! times each, at random steps; the plant too), a hung component, a component that keeps
//! dying (a clear final error), the supervisor's own death (no orphans, the next run starts), a
//! foreign process publishing commands, NaN commands, and a truncated log.
//!
//! The random kill times and cut points come from a seeded generator ([`TestRng`]): each test
//! that draws them prints its seed, and `BALLBOT_TEST_SEED=N` replays the draws.

mod cosim_common;

use bus::samples::{EventKind, Header, Measurement, Tick};
use cosim_common::*;
use recording::Message;
use sim::InstanceId;
use sim::Scenario;
use sim::stages::{EstimatorStage, PlantStage};
use std::time::{Duration, Instant};

/// Simulated seconds of the fault runs (scenario 1, shortened) and their pace.
const DURATION: &str = "2";
const STEPS: u64 = 2000;
const REALTIME: &str = "4";

fn header(m: &Message) -> Header {
    Header {
        step: m.step().unwrap(),
        sim_time: m.sim_time().unwrap(),
        sender: InstanceId(m.u64("sender").unwrap()),
    }
}

fn tick_of(m: &Message) -> Tick {
    Tick {
        header: header(m),
        tau_v: m.f64s("tau_v").unwrap(),
        source: InstanceId(m.u64("source").unwrap()),
        active_controller: InstanceId(m.u64("active_controller").unwrap()),
    }
}

fn measurement_of(m: &Message) -> Measurement {
    Measurement {
        header: header(m),
        y: m.f64s("y").unwrap(),
        applied_tau_v: m.f64s("applied_tau_v").unwrap(),
    }
}

/// The log holds every step to the end, and each step before the last is decided exactly once:
/// by a command of the instance its tick names as active, or by the fallback (after a refused
/// command of that instance, which is logged too). Returns the fallback steps.
fn assert_complete(log: &Log, steps: u64) -> Vec<u64> {
    let all: Vec<u64> = (0..=steps).collect();
    for topic in ["/tick", "/measurement", "/truth", "/estimate", "/reference"] {
        assert_eq!(log.steps(topic), all, "{topic}: one sample per step up to the end");
    }
    let fallbacks: Vec<u64> = log.events_of(EventKind::Fallback).iter().map(|e| e.0).collect();
    let refusals: Vec<u64> = log
        .events_of(EventKind::CommandRefused)
        .iter()
        .filter(|e| e.2 == log.of("/tick")[e.0 as usize].u64("active_controller").unwrap())
        .map(|e| e.0)
        .collect();
    let commands = log.of("/command");
    let ticks = log.of("/tick");
    let mut c = commands.iter().peekable();
    for k in 0..steps {
        let command = c.next_if(|m| m.step().unwrap() == k);
        let fallback = fallbacks.contains(&k);
        // A command the gate refused is logged too, with the refusal.
        let refused = refusals.contains(&k);
        assert!(
            command.is_some() != fallback || refused,
            "step {k}: command {command:?}, fallback {fallback}"
        );
        assert!(!refused || (command.is_some() && fallback), "step {k}: a refusal falls back");
        if let Some(m) = command {
            let active = ticks[k as usize].u64("active_controller").unwrap();
            assert_eq!(
                m.u64("sender").unwrap(),
                active,
                "step {k}: command of the active instance"
            );
        }
    }
    assert!(c.next().is_none(), "no command after the last decided step");
    fallbacks
}

/// The "noticed .. ms after the tick" of the wall-clock event that accompanies a fault.
fn noticed_ms(log: &Log) -> f64 {
    let events = log.events_of(EventKind::Info);
    let text = events.iter().find_map(|e| e.3.split("its end noticed ").nth(1));
    let text = text.unwrap_or_else(|| panic!("no \"its end noticed\" event: {events:?}"));
    text.split(" ms").next().unwrap().parse().unwrap()
}

/// A run of scenario 1 in which `role` is killed once at a random moment of the lockstep.
struct Killed {
    log: Log,
    fault: (u64, u64, u64, String),
    /// How long after the tick the kill was noticed \[ms\].
    noticed: f64,
}

fn run_and_kill(dir: &TestDir, name: &str, role: &str, rng: &mut TestRng) -> Killed {
    let out = dir.join(name);
    let extra = ["--duration", DURATION, "--realtime", REALTIME];
    let mut live = Live::run(&scenario("rest_to_rest"), &out, &extra);
    live.wait_for("all components ready", Duration::from_secs(60));
    let victim = node(live.child.id(), role, Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs_f64(0.02 + 0.38 * rng.unit()));
    signal(victim, "KILL");
    let (status, stderr) = live.finish(Duration::from_secs(120));
    assert!(status.success(), "{name}: the run goes on after the kill:\n{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(log.warning, None, "{name}: complete file");
    let faults = log.events_of(EventKind::ComponentFault);
    assert_eq!(faults.len(), 1, "{name}: one fault event: {faults:?}");
    assert!(faults[0].3.starts_with(&format!("{role} ")), "{name}: {faults:?}");
    assert!(faults[0].3.contains("killed by signal 9"), "{name}: {faults:?}");
    let s = summary(&out);
    let fallbacks = log.events_of(EventKind::Fallback).len() as u64;
    assert_eq!(
        s["faults"].as_u64().unwrap(),
        1 + fallbacks,
        "{name}: the fault and its fallbacks are counted"
    );
    assert!(max_tilt(&log) < 0.1, "{name}: stays balanced, max tilt {}", max_tilt(&log));
    Killed { fault: faults[0].clone(), noticed: noticed_ms(&log), log }
}

/// Whether two series are equal bit for bit.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Prints, for the closing note, how soon after the tick the crashes were noticed.
fn report_noticed(role: &str, noticed: &[f64]) {
    eprintln!(
        "{role} kills: crash to fallback in 0 steps (the crashed step), noticed a median {:.1} ms \
         after the tick (max {:.1})",
        median(noticed.to_vec()),
        noticed.iter().cloned().fold(0.0, f64::max)
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn controller_killed_at_random_steps_20_times() {
    let _turn = serial();
    let mut rng = TestRng::seeded();
    let dir = TestDir::new("kill-controller");
    let mut noticed = Vec::new();
    for i in 0..20 {
        let name = format!("run-{i}");
        let Killed { log, fault, noticed: after } =
            run_and_kill(&dir, &name, "controller", &mut rng);
        let k = fault.0;
        // The fallback commands the step of the crash (none if the process died after sending
        // its command), and only it.
        let fallbacks = assert_complete(&log, STEPS);
        assert!(
            fallbacks.is_empty() || fallbacks == [k],
            "{name}: fallbacks {fallbacks:?}, fault {fault:?}"
        );
        // The replacement is a new instance that is active from the next step on.
        let swaps = log.events_of(EventKind::Swap);
        assert_eq!(swaps.len(), 1, "{name}: {swaps:?}");
        assert_eq!((swaps[0].0, swaps[0].2), (k + 1, 101), "{name}: {swaps:?}");
        let ticks = log.of("/tick");
        let (this, next) = (&ticks[k as usize], &ticks[k as usize + 1]);
        assert_eq!(this.u64("active_controller").unwrap(), 100);
        assert_eq!(next.u64("active_controller").unwrap(), 101);
        let source = if fallbacks.is_empty() { 100 } else { InstanceId::SUPERVISOR.0 };
        assert_eq!(next.u64("source").unwrap(), source, "{name}: who commanded step {k}");
        noticed.push(after);
    }
    report_noticed("controller", &noticed);
}

#[test]
fn estimator_killed_at_random_steps_20_times() {
    let _turn = serial();
    let mut rng = TestRng::seeded();
    let dir = TestDir::new("kill-estimator");
    let scenario = Scenario::load(&scenario("rest_to_rest")).unwrap();
    let mut noticed = Vec::new();
    for i in 0..20 {
        let name = format!("run-{i}");
        let Killed { log, fault, noticed: after } =
            run_and_kill(&dir, &name, "estimator", &mut rng);
        let k = fault.0;
        let fallbacks = assert_complete(&log, STEPS);
        assert!(
            fallbacks.is_empty() || fallbacks == [k],
            "{name}: fallbacks {fallbacks:?}, fault {fault:?}"
        );
        // Every estimate, the supervisor's standby one at the crash and the restarted process's
        // after it, is exactly the estimator applied to the logged measurements: the restarted
        // process resumed in the state its predecessor died in.
        let mut estimator = EstimatorStage::new(&scenario).unwrap();
        for (m, e) in log.of("/measurement").iter().zip(log.of("/estimate")) {
            let expected = estimator.on_measurement(&measurement_of(m)).unwrap();
            let step = e.step().unwrap();
            let standby = fallbacks.contains(&step);
            let sender = if standby { InstanceId::SUPERVISOR } else { InstanceId::ESTIMATOR }.0;
            assert_eq!(e.u64("sender").unwrap(), sender, "{name}: sender of estimate {step}");
            for (field, value) in [("q", expected.q.to_vec()), ("dq", expected.dq.to_vec())] {
                let got = e.f64s::<5>(field).unwrap();
                assert!(same_bits(&got, &value), "{name}: estimate {step} {field}");
            }
            let got = e.f64s::<4>("disturbance").unwrap();
            assert!(same_bits(&got, &expected.disturbance), "{name}: estimate {step}");
        }
        assert!(log.events_of(EventKind::Swap).is_empty(), "{name}: the controller is untouched");
        noticed.push(after);
    }
    report_noticed("estimator", &noticed);
}

#[test]
fn plant_killed_mid_run_resumes_in_the_exact_state() {
    let _turn = serial();
    let mut rng = TestRng::seeded();
    let dir = TestDir::new("kill-plant");
    let scenario = Scenario::load(&scenario("rest_to_rest")).unwrap();
    for i in 0..5 {
        let name = format!("run-{i}");
        let Killed { log, .. } = run_and_kill(&dir, &name, "plant", &mut rng);
        // The plant's step is retried: no step is lost, none needs the fallback.
        assert!(assert_complete(&log, STEPS).is_empty(), "{name}: no fallback needed");
        let mut plant = PlantStage::new(&scenario).unwrap();
        for (t, truth) in log.of("/tick").iter().zip(log.of("/truth")) {
            let (_, expected) = plant.on_tick(&tick_of(t)).unwrap();
            let q = truth.f64s::<5>("q").unwrap();
            assert!(same_bits(&q, &expected.q), "{name}: truth {}", truth.step().unwrap());
        }
    }
}

#[test]
fn hung_controller_is_caught_by_the_deadline_killed_and_replaced() {
    let _turn = serial();
    let dir = TestDir::new("hung");
    let scenario = scenario_variant(&dir, "hung.toml", "rest_to_rest", |t| {
        set(t, "timing", "step_deadline_ms", 20.0);
    });
    let out = dir.join("out");
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        DURATION,
        "--realtime",
        REALTIME,
        "--rerun",
        "off",
        "--out",
        out.to_str().unwrap(),
    ]);
    live.wait_for("all components ready", Duration::from_secs(60));
    let victim = node(live.child.id(), "controller", Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(150));
    signal(victim, "STOP");
    let (status, stderr) = live.finish(Duration::from_secs(120));
    assert!(status.success(), "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    let fallbacks = assert_complete(&log, STEPS);
    assert_eq!(
        fallbacks.len(),
        3,
        "three silent deadlines, then the replacement commands: {fallbacks:?}"
    );
    assert!(fallbacks.windows(2).all(|w| w[1] == w[0] + 1), "{fallbacks:?}");
    let faults = log.events_of(EventKind::ComponentFault);
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert!(faults[0].3.contains("hung"), "{faults:?}");
    assert_eq!(faults[0].0, fallbacks[2]);
    let misses = log.events_of(EventKind::DeadlineMiss);
    assert_eq!(
        misses.iter().map(|e| e.0).collect::<Vec<_>>(),
        fallbacks,
        "each silent step is a miss"
    );
    assert_eq!(summary(&out)["deadline_misses"], 3);
    let swaps = log.events_of(EventKind::Swap);
    assert_eq!(swaps.iter().map(|e| (e.0, e.2)).collect::<Vec<_>>(), vec![(fallbacks[2] + 1, 101)]);
}

#[test]
fn a_component_that_keeps_dying_ends_the_run_with_a_clear_error() {
    let _turn = serial();
    let dir = TestDir::new("keeps-dying");
    let scenario = scenario_variant(&dir, "fragile.toml", "rest_to_rest", |t| {
        set(t, "timing", "max_restarts", 2);
    });
    let out = dir.join("out");
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "20",
        "--realtime",
        "2",
        "--rerun",
        "off",
        "--out",
        out.to_str().unwrap(),
    ]);
    live.wait_for("all components ready", Duration::from_secs(60));
    let sup = live.child.id();
    let mut killed = Vec::new();
    for _ in 0..3 {
        let end = Instant::now() + Duration::from_secs(10);
        let victim = loop {
            if let Some(pid) =
                nodes(sup, "estimator").into_iter().find(|p| !killed.contains(p) && alive(*p))
            {
                break pid;
            }
            assert!(Instant::now() < end, "no new estimator process");
            std::thread::sleep(Duration::from_millis(5));
        };
        std::thread::sleep(Duration::from_millis(100));
        signal(victim, "KILL");
        killed.push(victim);
    }
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("the estimator process failed 3 times, more than timing.max_restarts = 2"),
        "a clear final error:\n{stderr}"
    );
    let log = Log::read(&out.join("run.mcap"));
    assert_eq!(log.events_of(EventKind::ComponentFault).len(), 3, "every death is logged");
}

#[test]
fn supervisor_killed_20_times_leaves_no_orphans_and_the_next_run_starts() {
    let _turn = serial();
    let mut rng = TestRng::seeded();
    let dir = TestDir::new("kill-supervisor");
    let scenario = scenario("rest_to_rest");
    let mut exits = Vec::new();
    let mut killed_supervisors = Vec::new();
    for i in 0..20 {
        let out = dir.join(&format!("run-{i}"));
        let mut live = Live::start(&[
            "run",
            scenario.to_str().unwrap(),
            "--duration",
            "20",
            "--realtime",
            "1",
            "--rerun",
            "off",
            "--out",
            out.to_str().unwrap(),
        ]);
        // Each run must start cleanly after the killed one before it.
        live.wait_for("all components ready", Duration::from_secs(60));
        let sup = live.child.id();
        killed_supervisors.push(sup);
        let pids: Vec<u32> = children(sup).into_iter().map(|(p, _)| p).collect();
        assert_eq!(pids.len(), 4, "run {i}: four component processes");
        // The first runs last long enough for the recorder to have closed a chunk.
        let before = if i < 2 { 1.3 } else { 0.05 + 0.25 * rng.unit() };
        std::thread::sleep(Duration::from_secs_f64(before));
        signal(sup, "KILL");
        let killed = Instant::now();
        while pids.iter().any(|p| alive(*p)) {
            assert!(
                killed.elapsed() < Duration::from_secs(1),
                "run {i}: components outlive the supervisor by 1 s: {:?}",
                pids.iter().filter(|p| alive(**p)).collect::<Vec<_>>()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        exits.push(killed.elapsed().as_secs_f64() * 1e3);
        let _ = live.finish(Duration::from_secs(5));
        if i < 2 {
            // A crash leaves a file readable up to its last complete chunk.
            let log = Log::read(&out.join("run.mcap"));
            assert!(log.warning.is_some(), "run {i}: the reader reports the truncation");
            let truth = log.steps("/truth");
            assert!(
                truth.len() > 500,
                "run {i}: about a second of steps survives, got {}",
                truth.len()
            );
            assert_eq!(
                truth,
                (0..truth.len() as u64).collect::<Vec<_>>(),
                "run {i}: a prefix of the run"
            );
        }
    }
    let out = dir.join("after");
    run_scenario(&scenario, &out, &["--duration", "0.5"]).assert_ok("a run after 20 killed ones");
    assert_eq!(summary(&out)["steps"], 500);
    // The next run's clean-up removed the killed runs' doorbell pages (run ids are
    // `<supervisor pid>-<time>`).
    let pages: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|name| {
            killed_supervisors.iter().any(|p| name.starts_with(&format!("ballbot.{p}-")))
        })
        .collect();
    assert!(pages.is_empty(), "doorbell pages of killed runs left: {pages:?}");
    eprintln!(
        "supervisor kills: components gone a median {:.0} ms after (max {:.0})",
        median(exits.clone()),
        exits.iter().cloned().fold(0.0, f64::max)
    );
}

#[test]
fn foreign_commands_are_refused_and_nan_commands_fall_back() {
    use bus::samples::Command;
    let _turn = serial();
    let dir = TestDir::new("rogue");
    let scenario = scenario_variant(&dir, "nan.toml", "rest_to_rest", |t| {
        t.insert("faults".to_owned(), injected(&[(1200, "nan"), (1201, "nan")]));
    });
    let out = dir.join("out");
    let run_id = format!("rogue-{}", std::process::id());
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        DURATION,
        "--realtime",
        REALTIME,
        "--rerun",
        "off",
        "--out",
        out.to_str().unwrap(),
        "--run-id",
        &run_id,
    ]);
    live.wait_for("all components ready", Duration::from_secs(60));
    let bus = bus::Bus::open(&bus::RunId::new(&run_id).unwrap(), "rogue", InstanceId(666)).unwrap();
    let commands = bus.publisher::<Command>().unwrap();
    let rogue = |step| Command {
        header: Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId(666) },
        tau_v: [10.0, -10.0, 3.0],
        ..Command::default()
    };
    for i in 0..10 {
        commands.publish(&rogue(i * 100)).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let (status, stderr) = live.finish(Duration::from_secs(60));
    assert!(status.success(), "{stderr}");
    let log = Log::read(&out.join("run.mcap"));
    let refused = log.events_of(EventKind::CommandRefused);
    // The rogue's commands never reach the gate: its publisher is refused on receipt, logged
    // once by name, and each of its samples counted.
    let foreign: Vec<String> = log.events_of(EventKind::Foreign).into_iter().map(|e| e.3).collect();
    let me =
        format!("refused /command from pid {} (node ballbot/{run_id}/rogue)", std::process::id());
    assert!(foreign.iter().any(|t| t.starts_with(&me)), "the rogue is named: {foreign:?}");
    assert!(
        foreign.iter().any(|t| t == "refused 10 samples of foreign publishers in all"),
        "every foreign command is counted: {foreign:?}"
    );
    assert!(refused.iter().all(|e| e.2 != 666), "none reaches the gate: {refused:?}");
    let ticks = log.of("/tick");
    assert!(
        ticks.iter().all(|t| t.u64("source").unwrap() != 666),
        "the foreign process never steers"
    );
    assert!(log.of("/command").iter().all(|c| c.u64("sender").unwrap() == 100));
    let nan: Vec<_> = refused.iter().filter(|e| e.3 == "non-finite torque").collect();
    assert_eq!(nan.iter().map(|e| e.0).collect::<Vec<_>>(), vec![1200, 1201], "{refused:?}");
    assert_eq!(
        assert_complete(&log, STEPS),
        vec![1200, 1201],
        "the fallback commands the NaN steps"
    );
    for k in [1201, 1202] {
        let t = &ticks[k];
        assert_eq!(t.u64("source").unwrap(), InstanceId::SUPERVISOR.0);
        assert!(t.f64s::<3>("tau_v").unwrap().iter().all(|v| v.is_finite()));
    }
    // The foreign commands are not faults of the run (they never reach it): the NaNs are.
    assert_eq!(summary(&out)["faults"], 2, "the refused NaN commands");
}

#[test]
fn a_truncated_log_replays_up_to_its_last_complete_chunk() {
    let _turn = serial();
    let mut rng = TestRng::seeded();
    let dir = TestDir::new("truncated-run");
    let out = dir.join("out");
    run_scenario(&scenario("rest_to_rest"), &out, &["--duration", "6"]).assert_ok("ballbot run");
    let full = Log::read(&out.join("run.mcap"));
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    for i in 0..4 {
        let cut_at = (bytes.len() as f64 * (0.2 + 0.75 * rng.unit())) as usize;
        let cut = dir.join(&format!("cut-{i}.mcap"));
        std::fs::write(&cut, &bytes[..cut_at]).unwrap();
        let rrd = dir.join(&format!("cut-{i}.rrd"));
        let replay = run(&["replay", cut.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
        replay.assert_ok(&format!(
            "ballbot replay of a file cut at byte {cut_at} of {}",
            bytes.len()
        ));
        assert!(replay.stderr.contains("warning"), "a warning, not silence:\n{}", replay.stderr);
        assert!(rrd.exists());
        let part = Log::read(&cut);
        assert!(part.warning.is_some());
        for (topic, messages) in &part.topics {
            assert_eq!(
                messages[..],
                full.of(topic)[..messages.len()],
                "cut {i}: {topic} is a prefix"
            );
        }
    }
}
