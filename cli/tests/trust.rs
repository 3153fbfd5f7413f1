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
    let ticks_in = plant.subscriber::<Tick>().unwrap();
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
    let live = live_run(&attacked, &run_id, "3");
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

/// The `ballbot run` of a trust test: scenario 1 for `seconds` at real time under run id
/// `run_id`, writing into `out`, once every component is ready.
fn live_run(out: &std::path::Path, run_id: &str, seconds: &str) -> Live {
    let extra = ["--duration", seconds, "--realtime", "1", "--run-id", run_id];
    let mut live = Live::run(&scenario("rest_to_rest"), out, &extra);
    live.wait_for("all components ready", Duration::from_secs(60));
    live
}

#[test]
fn forged_joins_and_fault_events_signal_no_process() {
    use std::os::unix::process::CommandExt;
    let _turn = serial();
    let dir = TestDir::new("kill-on-request");
    let run_id = format!("kill-{}", std::process::id());
    let live = live_run(&dir.join("run"), &run_id, "3");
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

/// The command line that runs this test binary's test `name` alone: the supervisor starts it
/// as a controller, and [`is_the_controller`] tells the test it is one.
fn this_test_as_controller(name: &str) -> Vec<String> {
    let me = std::env::current_exe().unwrap().to_str().unwrap().to_owned();
    [me.as_str(), "--exact", "--nocapture", "--test-threads", "1", name].map(str::to_owned).into()
}

/// A controller that answers every step it is active for with zero torque, and step [`TWICE`]
/// with a NaN command first and a valid one (zero torque) after it, both through one publisher
/// so that they arrive in that order; idle commands otherwise. Like a real controller it
/// answers a step once its tick and its reference are in (the planner runs ahead of a chain
/// that waits for it). It leaves on its `Stop`.
fn nan_then_valid_controller() {
    use bus::samples::command_flags::IDLE;
    let join = protocol::Join::from_env("nan then valid").unwrap();
    let trust = bus::Trust::new(&join.run, join.supervisor_pid().unwrap());
    let me = join.instance;
    let bus = Bus::open(&join.run, protocol::join::CONTROLLER_ROLE, me).unwrap().trusting(trust);
    join.handshake(&bus).expect("admitted");
    let (ticks, estimates) = (bus.subscriber::<Tick>().unwrap(), bus.subscriber().unwrap());
    let references = bus.subscriber::<Reference>().unwrap();
    let mut referenced = std::collections::BTreeSet::new();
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
            references
                .drain(|r| {
                    referenced.insert(r.header.step);
                })
                .unwrap();
            estimates.drain(|e| waiting.push(e)).unwrap();
            let ready = |e: &mut Estimate| {
                active.contains_key(&e.header.step) && referenced.contains(&e.header.step)
            };
            for e in waiting.extract_if(.., ready) {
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
    let exec = this_test_as_controller(
        "a_refused_first_command_is_the_steps_command_for_the_plant_and_the_log",
    );
    let exec = exec.into_iter().map(toml::Value::from).collect::<Vec<_>>();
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

/// A swap candidate that never joins: started by the supervisor (so a process of the run),
/// it publishes, right after each tick, a command for that step claiming the active
/// controller, sooner than the real one can answer, until it is ended.
fn forging_swap_candidate() {
    let join = protocol::Join::from_env("forger").unwrap();
    let trust = bus::Trust::new(&join.run, join.supervisor_pid().unwrap());
    let bus = Bus::open(&join.run, protocol::join::CONTROLLER_ROLE, join.instance).unwrap();
    let bus = bus.trusting(trust);
    let (ticks, commands) = (bus.subscriber::<Tick>().unwrap(), bus.publisher().unwrap());
    let end = std::time::Instant::now() + Duration::from_secs(30);
    bus::with_waiter(&[&ticks], |w| {
        while std::time::Instant::now() < end {
            ticks
                .drain(|t| {
                    let k = t.header.step;
                    let sender = InstanceId::FIRST_CONTROLLER;
                    let header = Header { step: k, sim_time: t.header.sim_time, sender };
                    let forged = Command { header, tau_v: [0.3; 3], ..Command::default() };
                    commands.publish(&forged).unwrap();
                })
                .unwrap();
            w.wait(Duration::from_millis(100)).unwrap();
        }
    })
    .unwrap();
}

#[test]
fn a_process_of_the_run_cannot_command_in_the_active_controllers_name() {
    if is_the_controller() {
        return forging_swap_candidate();
    }
    let _turn = serial();
    let dir = TestDir::new("forged-active");
    let (clean, attacked) = (dir.join("clean"), dir.join("attacked"));
    // As fast as it goes: the plant then decides its steps itself (under `--realtime` every
    // step waits for the supervisor's decided go-ahead, which never takes a forged command).
    let scenario = scenario("rest_to_rest");
    run_scenario(&scenario, &clean, &[]).assert_ok("the run without the forger");
    let run_id = format!("forged-active-{}", std::process::id());
    let mut live = Live::run(&scenario, &attacked, &["--run-id", &run_id]);
    live.wait_for("all components ready", Duration::from_secs(60));
    let exec = this_test_as_controller(
        "a_process_of_the_run_cannot_command_in_the_active_controllers_name",
    )
    .join(" ");
    let mut swap = ballbot().args(["swap", &run_id, "--exec", &exec]).spawn().unwrap();
    let (status, stderr) = live.finish(Duration::from_secs(60));
    let _ = swap.kill();
    let _ = swap.wait();
    assert!(status.success(), "the run went on to its end: {stderr}");

    let (a, b) = (Log::read(&clean.join("run.mcap")), Log::read(&attacked.join("run.mcap")));
    let forged = b.events_of(EventKind::Foreign);
    let claim = format!("claiming instance {}", InstanceId::FIRST_CONTROLLER);
    let ignored = forged.iter().filter(|e| e.3.contains(&claim)).count();
    assert!(ignored > 100, "the forger's commands reached the supervisor: {ignored}");
    assert_same_physics(&a, &b, "the run with a forger against the run without");
}

/// Opens a second "supervisor" node of run `run_id`, with a doorbell page of its own (newer
/// than the run's), as any process of the user can.
fn second_supervisor(run_id: &str) -> Bus {
    let run = RunId::new(run_id).unwrap();
    let rogue = Bus::open(&run, bus::SUPERVISOR_ROLE, InstanceId(7)).unwrap();
    assert_ne!(rogue.doorbells().creator(), 0, "a page of its own");
    rogue
}

#[test]
fn a_second_supervisor_node_and_page_leave_the_run_bit_identical() {
    let _turn = serial();
    let dir = TestDir::new("second-supervisor");
    let (clean, attacked) = (dir.join("clean"), dir.join("attacked"));
    let args = ["--duration", "2", "--realtime", "1"];
    run_scenario(&scenario("rest_to_rest"), &clean, &args).assert_ok("the run without it");
    let run_id = format!("second-{}", std::process::id());
    let live = live_run(&attacked, &run_id, "2");
    let rogue = second_supervisor(&run_id);
    let ps = run(&["ps", &run_id]);
    ps.assert_ok("ballbot ps beside a second supervisor node and page");
    for role in ["plant", "estimator", "planner", "controller"] {
        assert!(ps.stdout.contains(role), "{role}: {}", ps.stdout);
    }
    let (status, stderr) = live.finish(Duration::from_secs(60));
    drop(rogue);
    assert!(status.success(), "{stderr}");
    let (a, b) = (Log::read(&clean.join("run.mcap")), Log::read(&attacked.join("run.mcap")));
    assert_same_samples(&a, &b, "the run beside a second supervisor against the run alone");
}

#[test]
fn components_leave_when_their_supervisor_dies_though_a_second_supervisor_node_lives() {
    let _turn = serial();
    let dir = TestDir::new("supervisor-dies");
    let run_id = format!("dies-{}", std::process::id());
    let live = live_run(&dir.join("run"), &run_id, "30");
    let rogue = second_supervisor(&run_id);
    let supervisor = live.child.id();
    let components: Vec<u32> = ["plant", "estimator", "planner", "controller"]
        .into_iter()
        .map(|role| node(supervisor, role, Duration::from_secs(5)))
        .collect();
    signal(supervisor, "KILL");
    let end = std::time::Instant::now() + Duration::from_secs(3);
    while components.iter().any(|p| alive(*p)) && std::time::Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    let left: Vec<u32> = components.iter().copied().filter(|p| alive(*p)).collect();
    for pid in &left {
        signal(*pid, "KILL");
    }
    drop(rogue);
    assert!(left.is_empty(), "components {left:?} outlived their supervisor by 3 s");
}

#[test]
fn a_truncated_page_ends_the_run_with_a_message_not_a_sigbus() {
    use std::os::unix::process::ExitStatusExt;
    let _turn = serial();
    let dir = TestDir::new("truncated-page");
    let run_id = format!("cut-{}", std::process::id());
    let live = live_run(&dir.join("run"), &run_id, "30");
    let prefix = format!("ballbot.{run_id}.");
    let pages: Vec<std::path::PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_str().is_some_and(|n| n.starts_with(&prefix)))
        .map(|e| e.path())
        .collect();
    assert_eq!(pages.len(), 1, "the run's page: {pages:?}");
    let page = std::fs::File::options().write(true).open(&pages[0]).unwrap();
    page.set_len(0).unwrap();
    let start = std::time::Instant::now();
    let (status, stderr) = live.finish(Duration::from_secs(30));
    assert!(start.elapsed() < Duration::from_secs(10), "no hang: {:?}", start.elapsed());
    assert_eq!(status.signal(), None, "the supervisor was not killed: {stderr}");
    assert!(!status.success(), "the run cannot go on: {stderr}");
    assert!(stderr.contains("was truncated by another process"), "{stderr}");
    assert!(!stderr.contains("signal 7"), "no component died of SIGBUS: {stderr}");
}

/// Takes every free publisher slot of run `run_id`'s `estimate` topic as soon as it is free,
/// until `done`; returns how many it took.
fn slot_taker(run_id: &str, done: &AtomicBool) -> usize {
    let rogue = Bus::open(&RunId::new(run_id).unwrap(), "estimator", InstanceId(7)).unwrap();
    let mut taken = Vec::new();
    while !done.load(Ordering::Relaxed) {
        taken.extend(std::iter::from_fn(|| rogue.publisher::<Estimate>().ok()));
        std::thread::sleep(Duration::from_micros(200));
    }
    taken.len()
}

#[test]
fn a_topic_whose_publisher_slots_are_taken_ends_the_run_with_its_reason() {
    let _turn = serial();
    let dir = TestDir::new("slots-taken");
    let run_id = format!("slots-{}", std::process::id());
    let live = live_run(&dir.join("run"), &run_id, "30");
    let done = Arc::new(AtomicBool::new(false));
    let taker = {
        let (done, run_id) = (Arc::clone(&done), run_id.clone());
        std::thread::spawn(move || slot_taker(&run_id, &done))
    };
    std::thread::sleep(Duration::from_millis(300));
    // The restarted estimator finds its dead predecessor's slot taken too.
    signal(node(live.child.id(), "estimator", Duration::from_secs(5)), "KILL");
    let start = std::time::Instant::now();
    let (status, stderr) = live.finish(Duration::from_secs(60));
    done.store(true, Ordering::Relaxed);
    let taken = taker.join().expect("the rogue ran");
    assert!(taken >= bus::qos::MAX_PUBLISHERS - 1, "it took {taken} slots");
    assert!(start.elapsed() < Duration::from_secs(20), "no hang: {:?}", start.elapsed());
    assert!(!status.success(), "a run without an estimator cannot go on: {stderr}");
    assert!(stderr.contains("ExceedsMaxSupportedPublishers"), "the reason, told: {stderr}");
    assert!(stderr.contains("the estimator process failed 4 times"), "{stderr}");
    let log = Log::read(&dir.join("run").join("run.mcap"));
    let faults = log.events_of(EventKind::ComponentFault);
    assert!(faults.iter().filter(|e| e.3.starts_with("estimator")).count() >= 3, "{faults:?}");
}
