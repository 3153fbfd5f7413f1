//! Lockstep over real processes and real iceoryx2 shared memory: every step's sample arrives
//! exactly once and in order, stale samples are dropped and future ones kept, and two runs with
//! different ids do not see each other.

mod common;

use std::time::Duration;

use bus::samples::{
    Command, Estimate, Event, Header, InstanceId, Measurement, Reference, Stop, Tick,
};
use bus::{Bus, SUPERVISOR_ROLE, with_waiter};
use common::{Echo, PATIENCE, PlantEcho, await_ready, fresh_run, recv};

const STEPS: u64 = 500;

fn header(step: u64) -> Header {
    Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId(99) }
}

fn tick(step: u64, value: f64) -> Tick {
    Tick { header: header(step), tau_v: [value, -value, 0.5], ..Tick::default() }
}

#[test]
fn ping_pong_delivers_every_step_once_and_in_order() {
    let pp = PlantEcho::start("pp");
    let (ticks, meas) = (&pp.ticks, &pp.meas);
    with_waiter(&[meas, &pp.events], |w| {
        await_ready(w, &pp.events, &[PlantEcho::PLANT]);
        for k in 0..STEPS {
            let value = 0.25 * k as f64;
            assert_eq!(ticks.publish(&tick(k, value)).unwrap(), 1, "the plant receives tick {k}");
            let m = recv(w, meas, PATIENCE).unwrap_or_else(|| panic!("measurement {k}"));
            assert_eq!(
                m.header,
                Header { step: k, sim_time: k as f64 * 1e-3, sender: PlantEcho::PLANT }
            );
            assert_eq!(m.y, [value, -value, 0.5, k as f64, 0.0]);
            assert_eq!(meas.receive().unwrap(), None, "exactly one measurement for step {k}");
        }
        // A sample a step costs one look at the queue: the count of the topic's samples tells
        // that the queue is empty again once that sample is taken (two looks before).
        assert!(meas.looks() <= STEPS + STEPS / 10, "{} looks for {STEPS} samples", meas.looks());
    })
    .unwrap();
    pp.stop(header(STEPS));
}

#[test]
fn waits_for_all_inputs_drops_stale_and_keeps_future_samples() {
    let run = fresh_run("mi");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let est = sup.publisher::<Estimate>().unwrap();
    let reference = sup.publisher::<Reference>().unwrap();
    let stop = sup.publisher::<Stop>().unwrap();
    let cmds = sup.subscriber::<Command>().unwrap();
    let events = sup.subscriber::<Event>().unwrap();
    let mut echo = Echo::spawn(&run, InstanceId(3), "controller");
    let estimate =
        |k: u64, q0: f64| Estimate { header: header(k), q: [q0; 5], ..Default::default() };
    let refer =
        |k: u64| Reference { header: header(k), q: [k as f64 * 10.0; 5], ..Default::default() };

    with_waiter(&[&cmds, &events], |w| {
        await_ready(w, &events, &[InstanceId(3)]);
        reference.publish(&refer(0)).unwrap();
        for k in 0..100u64 {
            // A future reference (k + 1) arrives before the estimate of step k, a stale
            // estimate (k - 1) after step k - 1 was served.
            reference.publish(&refer(k + 1)).unwrap();
            if k > 0 {
                est.publish(&estimate(k - 1, -1.0)).unwrap();
            }
            est.publish(&estimate(k, k as f64)).unwrap();
            let c = recv(w, &cmds, PATIENCE).unwrap_or_else(|| panic!("command {k}"));
            assert_eq!(c.header.step, k);
            assert_eq!(c.tau_v, [k as f64, k as f64 * 10.0, k as f64 - k as f64 * 10.0]);
            assert_eq!(c.header.sender, InstanceId(3));
        }
        // Only one input of step 100 (the reference) is there: no command may come.
        assert!(
            recv(w, &cmds, Duration::from_millis(300)).is_none(),
            "no command without estimate"
        );
    })
    .unwrap();
    stop.publish(&Stop { header: header(100), target: InstanceId(3) }).unwrap();
    let (status, out, _) = echo.finish(PATIENCE).expect("the node exits after its stop");
    assert!(status.success());
    assert_eq!(out.trim(), "exit: Stopped");
}

#[test]
fn two_controller_instances_answer_until_the_old_one_is_stopped() {
    // The hot-swap topology: two controllers on the same services, then a stop for one.
    let run = fresh_run("sw");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let est = sup.publisher::<Estimate>().unwrap();
    let reference = sup.publisher::<Reference>().unwrap();
    let stop = sup.publisher::<Stop>().unwrap();
    let cmds = sup.subscriber::<Command>().unwrap();
    let events = sup.subscriber::<Event>().unwrap();
    let mut old = Echo::spawn(&run, InstanceId(3), "controller");
    let _new = Echo::spawn(&run, InstanceId(4), "controller");
    // Publishes the inputs of step k; `readers` controllers must receive them.
    let inputs = |k: u64, readers: usize| {
        let r = Reference { header: header(k), ..Default::default() };
        let e = Estimate { header: header(k), ..Default::default() };
        assert_eq!(reference.publish(&r).unwrap(), readers);
        assert_eq!(est.publish(&e).unwrap(), readers);
    };
    with_waiter(&[&cmds, &events], |w| {
        await_ready(w, &events, &[InstanceId(3), InstanceId(4)]);
        for k in 0..20 {
            inputs(k, 2);
            let mut senders = [recv(w, &cmds, PATIENCE), recv(w, &cmds, PATIENCE)]
                .map(|c| c.map(|c| (c.header.step, c.header.sender)));
            senders.sort();
            assert_eq!(
                senders,
                [Some((k, InstanceId(3))), Some((k, InstanceId(4)))],
                "one command per instance"
            );
        }
        stop.publish(&Stop { header: header(20), target: InstanceId(3) }).unwrap();
        let (status, out, _) = old.finish(PATIENCE).expect("the old controller exits");
        assert!(status.success() && out.trim() == "exit: Stopped", "{out}");
        for k in 20..40 {
            inputs(k, 1);
            let c = recv(w, &cmds, PATIENCE).expect("the new controller goes on");
            assert_eq!((c.header.step, c.header.sender), (k, InstanceId(4)));
            assert!(recv(w, &cmds, Duration::from_millis(20)).is_none(), "only one command");
        }
    })
    .unwrap();
}

#[test]
fn two_runs_do_not_see_each_other() {
    let (run_a, run_b) = (fresh_run("a"), fresh_run("b"));
    let sup_a = Bus::open(&run_a, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let sup_b = Bus::open(&run_b, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let (ticks_a, ticks_b) =
        (sup_a.publisher::<Tick>().unwrap(), sup_b.publisher::<Tick>().unwrap());
    let meas_a = sup_a.subscriber::<Measurement>().unwrap();
    let meas_b = sup_b.subscriber::<Measurement>().unwrap();
    let events_a = sup_a.subscriber::<Event>().unwrap();
    let events_b = sup_b.subscriber::<Event>().unwrap();
    let _echo_a = Echo::spawn(&run_a, InstanceId(1), "plant");
    let _echo_b = Echo::spawn(&run_b, InstanceId(1), "plant");

    // A waiter sleeps on the doorbells of one run: one waiter per run.
    with_waiter(&[&meas_a, &events_a], |wa| {
        with_waiter(&[&meas_b, &events_b], |wb| {
            await_ready(wa, &events_a, &[InstanceId(1)]);
            await_ready(wb, &events_b, &[InstanceId(1)]);
            for k in 0..50 {
                let only_a = ticks_a.publish(&tick(k, 1.0 + k as f64)).unwrap();
                assert_eq!(only_a, 1, "only run a's plant");
                let m = recv(wa, &meas_a, PATIENCE).expect("run a answers");
                assert_eq!((m.header.step, m.y[0]), (k, 1.0 + k as f64));
                assert_eq!(ticks_b.publish(&tick(k, 100.0 + k as f64)).unwrap(), 1);
                let m = recv(wb, &meas_b, PATIENCE).expect("run b answers");
                assert_eq!((m.header.step, m.y[0]), (k, 100.0 + k as f64));
                assert_eq!(meas_a.receive().unwrap(), None, "run a sees nothing of run b");
            }
        })
        .unwrap();
    })
    .unwrap();
    let mixed = with_waiter(&[&meas_a, &meas_b], |_| ()).unwrap_err();
    assert!(matches!(mixed, bus::BusError::MixedRuns), "{mixed}");
}
