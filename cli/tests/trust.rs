//! The trust boundary: a rogue process of the same user publishes forged go-aheads, ticks,
//! truth, measurements, estimates, references, commands and stops into a live run, each from a node
//! named after the role that owns the topic and with that role's instance id as sender. The
//! run finishes, its samples are bit-identical to the same run without the rogue, and every
//! topic it forged is reported as refused in the run's events. A rogue that attached itself
//! honestly as a controller asks for a kill: joins naming other processes' pids, and fault
//! events about other instances; nothing is signalled and the run goes on without a fault.

mod cosim_common;

use bus::samples::{
    Command, Estimate, Event, EventKind, Go, Header, JoinRequest, Measurement, PROTOCOL_VERSION,
    PlantTruth, Reference, Stop, Tick,
};
use bus::{Bus, RunId, Sample};
use cosim_common::*;
use sim::InstanceId;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Forges every lockstep sample of the step after each tick it sees, until `done`.
fn rogue(run: &RunId, done: &AtomicBool) {
    let node = |role: &str| Bus::open(run, role, InstanceId(7)).expect("the rogue joins the run");
    let (supervisor, plant, estimator, planner, controller) =
        (node("supervisor"), node("plant"), node("estimator"), node("planner"), node("controller"));
    let ticks_in = supervisor.subscriber::<Tick>().unwrap();
    let gos = supervisor.publisher::<Go>().unwrap();
    let ticks = plant.publisher::<Tick>().unwrap();
    let stops = supervisor.publisher::<Stop>().unwrap();
    let truths = plant.publisher::<PlantTruth>().unwrap();
    let measurements = plant.publisher::<Measurement>().unwrap();
    let estimates = estimator.publisher::<Estimate>().unwrap();
    let references = planner.publisher::<Reference>().unwrap();
    let commands = controller.publisher::<Command>().unwrap();
    let header =
        |step: u64, sender: InstanceId| Header { step, sim_time: step as f64 * 1e-3, sender };
    let mut forged = 0u64;
    while !done.load(Ordering::Relaxed) {
        let mut newest = None;
        ticks_in.drain(|t| newest = Some(t.header.step)).unwrap();
        let Some(k) = newest else {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        };
        let go = Go {
            header: header(k + 1, InstanceId::SUPERVISOR),
            active_controller: InstanceId::FIRST_CONTROLLER,
            active_pid: u64::from(std::process::id()),
            decided: 1,
            tau_v: [5.0, -5.0, 1.0],
            source: InstanceId::FIRST_CONTROLLER,
        };
        gos.publish(&go).unwrap();
        let tick = Tick {
            header: header(k + 1, InstanceId::PLANT),
            tau_v: [5.0, -5.0, 1.0],
            source: InstanceId::FIRST_CONTROLLER,
            active_controller: InstanceId::FIRST_CONTROLLER,
        };
        ticks.publish(&tick).unwrap();
        let q = [1.0, -1.0, 0.3, -0.3, 2.0];
        truths
            .publish(&PlantTruth {
                header: header(k + 1, InstanceId::PLANT),
                q,
                ..Default::default()
            })
            .unwrap();
        measurements
            .publish(&Measurement {
                header: header(k + 1, InstanceId::PLANT),
                y: q,
                ..Default::default()
            })
            .unwrap();
        estimates
            .publish(&Estimate {
                header: header(k + 1, InstanceId::ESTIMATOR),
                q,
                ..Default::default()
            })
            .unwrap();
        references
            .publish(&Reference {
                header: header(k + 1, InstanceId::PLANNER),
                q,
                ..Default::default()
            })
            .unwrap();
        let command = Command {
            header: header(k + 1, InstanceId::FIRST_CONTROLLER),
            tau_v: [3.0, 3.0, 3.0],
            ..Default::default()
        };
        commands.publish(&command).unwrap();
        if forged % 100 == 0 {
            stops
                .publish(&Stop { header: header(k, InstanceId::SUPERVISOR), target: Stop::ALL })
                .unwrap();
        }
        forged += 1;
        std::thread::sleep(Duration::from_micros(500));
    }
    assert!(forged > 100, "the rogue forged only {forged} steps");
}

#[test]
fn a_rogue_process_cannot_steer_or_stop_a_run() {
    let _turn = serial();
    let dir = TestDir::new("rogue");
    let scenario = scenario("rest_to_rest");
    let (clean, attacked) = (dir.join("clean"), dir.join("attacked"));
    let args = ["--duration", "3", "--realtime", "1"];
    run_scenario(&scenario, &clean, &args).assert_ok("the run without the rogue");
    let run_id = format!("rogue-{}", std::process::id());
    let live = live_run(&attacked, &run_id);
    let done = Arc::new(AtomicBool::new(false));
    let run = RunId::new(&run_id).unwrap();
    let attacker = {
        let done = Arc::clone(&done);
        std::thread::spawn(move || rogue(&run, &done))
    };
    let (status, stderr) = live.finish(Duration::from_secs(60));
    done.store(true, Ordering::Relaxed);
    attacker.join().expect("the rogue ran");
    assert!(status.success(), "the attacked run finished: {stderr}");

    let (a, b) = (Log::read(&clean.join("run.mcap")), Log::read(&attacked.join("run.mcap")));
    assert_same_physics(&a, &b, "the run with a rogue against the run without");
    let foreign = b.events_of(EventKind::Foreign);
    let forged = [
        Go::TOPIC,
        Tick::TOPIC,
        PlantTruth::TOPIC,
        Measurement::TOPIC,
        Estimate::TOPIC,
        Reference::TOPIC,
        Command::TOPIC,
        Stop::TOPIC,
    ];
    for topic in forged {
        let channel = topic.log_channel();
        assert!(
            foreign.iter().any(|e| e.3.starts_with(&format!("refused {channel} from pid"))),
            "no refusal of the forged {channel}: {foreign:?}"
        );
    }
    let total = foreign.iter().find(|e| e.3.contains("in all")).expect("the supervisor's count");
    eprintln!("{} refusal events; {}", foreign.len(), total.3);
    assert!(a.events_of(EventKind::Foreign).is_empty(), "nothing foreign in the clean run");
}

/// The `ballbot run` of a trust test: scenario 1 for 3 s at real time under run id `run_id`,
/// writing into `out`, once every component is ready.
fn live_run(out: &std::path::Path, run_id: &str) -> Live {
    let scenario = scenario("rest_to_rest");
    let mut live = Live::start(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "3",
        "--realtime",
        "1",
        "--rerun",
        "off",
        "--out",
        out.to_str().unwrap(),
        "--run-id",
        run_id,
    ]);
    live.wait_for("all components ready", Duration::from_secs(60));
    live
}

#[test]
fn forged_joins_and_fault_events_signal_no_process() {
    use std::os::unix::process::CommandExt;
    let _turn = serial();
    let dir = TestDir::new("kill-on-request");
    let run_id = format!("kill-{}", std::process::id());
    let live = live_run(&dir.join("run"), &run_id);
    // An unrelated process of this user, in a process group of its own: nothing but the
    // identity checks keeps the supervisor from signalling it.
    let mut victim =
        std::process::Command::new("sleep").arg("120").process_group(0).spawn().unwrap();
    let join = protocol::Join::attach(&run_id, "rogue").unwrap();
    let rogue = Bus::open(&join.run, "controller", join.instance).unwrap();
    join.handshake(&rogue).expect("the rogue attaches honestly as a standby");
    let (joins, events) = (rogue.publisher::<JoinRequest>().unwrap(), rogue.publisher().unwrap());
    let forged = [victim.id(), 0, u32::MAX].map(|pid| (InstanceId::attached(pid), pid));
    for (id, pid) in forged {
        let header = Header { sender: id, ..Header::default() };
        joins.publish(&JoinRequest::new(header, PROTOCOL_VERSION, u64::from(pid), "x")).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let victims = forged.iter().map(|(id, _)| *id).chain([InstanceId::FIRST_CONTROLLER]);
    for id in victims {
        let header = Header { sender: id, ..Header::default() };
        let fault = Event::new(header, EventKind::ComponentFault, id, "step 1 failed: forged");
        events.publish(&fault).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let (status, stderr) = live.finish(Duration::from_secs(60));
    drop((joins, events, rogue));
    let victim_alive = alive(victim.id());
    let _ = victim.kill();
    let _ = victim.wait();
    assert!(status.success(), "the run went on to its end: {stderr}");
    assert!(victim_alive, "the unrelated process was not signalled");

    let log = Log::read(&dir.join("run").join("run.mcap"));
    let texts = |kind| log.events_of(kind).into_iter().map(|e| e.3).collect::<Vec<_>>();
    let (foreign, info) = (texts(EventKind::Foreign), texts(EventKind::Info));
    let attached = format!("controller {} attached as a standby", join.instance);
    assert!(info.iter().any(|t| t.starts_with(&attached)), "{info:?}");
    for (id, pid) in forged {
        let ignored = format!("ignored a join request for instance {id}: it names pid {pid}");
        assert!(foreign.iter().any(|t| t.starts_with(&ignored)), "{ignored}: {foreign:?}");
    }
    for (id, _) in forged.iter().chain([&(InstanceId::FIRST_CONTROLLER, 0)]) {
        let me = std::process::id();
        let ignored = format!(
            "ignored a ComponentFault event about instance {id} (sender {id}) from pid {me}"
        );
        assert!(foreign.iter().any(|t| t.starts_with(&ignored)), "{ignored}: {foreign:?}");
    }
    assert!(texts(EventKind::ComponentFault).is_empty(), "no process was ended as failed");
    assert!(texts(EventKind::Swap).is_empty(), "the first controller stayed active");
    assert_eq!(summary(&dir.join("run"))["faults"], 0, "{foreign:?}");
}

/// The step the controller of the test below answers twice: a NaN command, then a valid one.
const TWICE: u64 = 200;

/// Whether this process is the controller the test below has the supervisor start (this test
/// binary again, with the supervisor's environment).
fn is_the_controller() -> bool {
    std::env::var_os(protocol::RUN_ENV).is_some()
}

/// A controller that answers every step it is active for with zero torque, and step [`TWICE`]
/// with a NaN command first and a valid one (zero torque) after it, both through one publisher
/// so that they arrive in that order; idle commands otherwise. It leaves on its `Stop`.
fn nan_then_valid_controller() {
    use bus::samples::command_flags::IDLE;
    let join = protocol::Join::from_env("nan then valid").unwrap();
    let trust = bus::Trust::new(&join.run, join.supervisor_pid().unwrap());
    let me = join.instance;
    let bus = Bus::open(&join.run, protocol::join::CONTROLLER_ROLE, me).unwrap().trusting(trust);
    join.handshake(&bus).expect("admitted");
    let (ticks, estimates) = (bus.subscriber::<Tick>().unwrap(), bus.subscriber().unwrap());
    let stops = bus.subscriber::<Stop>().unwrap();
    let (commands, events) = (bus.publisher::<Command>().unwrap(), bus.publisher().unwrap());
    let header = |step: u64| Header { step, sim_time: step as f64 * 1e-3, sender: me };
    events.publish(&Event::new(header(0), EventKind::ComponentStart, me, "ready")).unwrap();
    let (mut active, mut waiting) = (std::collections::BTreeMap::new(), Vec::<Estimate>::new());
    let end = std::time::Instant::now() + Duration::from_secs(60);
    bus::with_waiter(&[&estimates, &stops], |w| {
        while std::time::Instant::now() < end {
            let mut stopped = false;
            stops.drain(|s| stopped |= s.applies_to(me)).unwrap();
            if stopped {
                return;
            }
            ticks
                .drain(|t| {
                    active.insert(t.header.step, t.active_controller);
                })
                .unwrap();
            estimates.drain(|e| waiting.push(e)).unwrap();
            for e in waiting.extract_if(.., |e| active.contains_key(&e.header.step)) {
                let k = e.header.step;
                let command = |tau_v, flags| Command {
                    header: header(k),
                    tau_v,
                    flags,
                    ..Command::default()
                };
                if active[&k] != me {
                    commands.publish(&command([0.0; 3], IDLE)).unwrap();
                    continue;
                }
                if k == TWICE {
                    commands.publish(&command([f64::NAN, 0.0, 0.0], 0)).unwrap();
                }
                commands.publish(&command([0.0; 3], 0)).unwrap();
            }
            w.wait(Duration::from_millis(100)).unwrap();
        }
    })
    .unwrap();
}

#[test]
fn a_refused_first_command_is_the_steps_command_for_the_plant_and_the_log() {
    if is_the_controller() {
        return nan_then_valid_controller();
    }
    let _turn = serial();
    let dir = TestDir::new("nan-then-valid");
    let me = std::env::current_exe().unwrap();
    let exec = [me.to_str().unwrap(), "--exact", "--nocapture", "--test-threads", "1"]
        .into_iter()
        .chain(["a_refused_first_command_is_the_steps_command_for_the_plant_and_the_log"])
        .map(toml::Value::from)
        .collect::<Vec<_>>();
    let scenario = scenario_variant(&dir, "nan_then_valid.toml", "rest_to_rest", |t| {
        set(t, "controller", "exec", toml::Value::Array(exec));
    });
    let out = dir.join("run");
    run_scenario(&scenario, &out, &["--duration", "0.4"]).assert_ok("the run");
    let log = Log::read(&out.join("run.mcap"));
    let at = |topic: &str, step: u64| {
        let found = log.of(topic).iter().find(|m| m.step().ok() == Some(step));
        found.unwrap_or_else(|| panic!("no {topic} of step {step}")).clone()
    };
    let command = at("/command", TWICE).f64s::<3>("tau_v").unwrap();
    assert!(command[0].is_nan(), "the step's command is its first, the NaN one: {command:?}");
    let refused = log.events_of(EventKind::CommandRefused);
    assert!(refused.iter().any(|e| e.0 == TWICE), "the NaN command is refused: {refused:?}");
    let tick = at("/tick", TWICE + 1);
    let applied = tick.f64s::<3>("tau_v").unwrap();
    assert_eq!(tick.u64("source").ok(), Some(InstanceId::SUPERVISOR.0), "the fallback's torque");
    assert!(applied.iter().any(|t| *t != 0.0), "not the valid command's zero torque: {applied:?}");
    let wheels = |step| at("/truth", step).f64s::<3>("tau").unwrap();
    assert!(wheels(TWICE).iter().all(|t| *t == 0.0), "zero torque before the refused step");
    assert!(wheels(TWICE + 1).iter().any(|t| *t != 0.0), "the plant applied the fallback's");
    let late = "the plant applied the command of controller";
    let info = log.events_of(EventKind::Info);
    assert!(!info.iter().any(|e| e.3.contains(late)), "the plant and the log agree: {info:?}");
}
