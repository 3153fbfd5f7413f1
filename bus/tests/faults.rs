//! What SIGKILL leaves behind: nodes exit when their supervisor is killed, and a run's services
//! stay usable after its processes are killed and cleaned up.

mod common;

use std::time::Duration;

use bus::samples::{Event, Header, InstanceId, Measurement, Tick};
use bus::{Bus, SUPERVISOR_ROLE, cleanup_stale_nodes, members, qos, with_waiter};
use common::{Echo, PATIENCE, await_ready, fresh_run, open_when_ready, recv};

#[test]
fn nodes_exit_within_a_second_of_the_supervisor_being_killed() {
    let run = fresh_run("sk");
    let mut supervisor = Echo::spawn(&run, InstanceId(1), "hold");
    let observer = open_when_ready(&run, "observer", InstanceId(50));
    assert!(observer.supervisor_alive().unwrap(), "its node exists before its page");
    let events = observer.subscriber::<Event>().unwrap();
    let mut plant = Echo::spawn(&run, InstanceId(2), "plant");
    let mut controller = Echo::spawn(&run, InstanceId(3), "controller");
    with_waiter(&[&events], |w| {
        await_ready(w, &events, &[InstanceId(2), InstanceId(3)]);
    })
    .unwrap();

    supervisor.kill();
    for node in [&mut plant, &mut controller] {
        let (status, out, waited) = node.finish(Duration::from_secs(3)).expect("the node exits");
        assert!(status.success());
        assert_eq!(out.trim(), "exit: SupervisorGone");
        assert!(waited < Duration::from_secs(1), "took {waited:?}");
    }
}

#[test]
fn a_node_leaves_its_loop_cleanly_on_sigterm() {
    let run = fresh_run("tm");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let events = sup.subscriber::<Event>().unwrap();
    let mut plant = Echo::spawn(&run, InstanceId(4), "plant");
    with_waiter(&[&events], |w| await_ready(w, &events, &[InstanceId(4)])).unwrap();
    plant.terminate();
    let (status, out, waited) = plant.finish(PATIENCE).expect("the node exits");
    assert!(status.success());
    assert_eq!(out.trim(), "exit: Terminated");
    assert!(waited < Duration::from_millis(500), "took {waited:?}");
    cleanup_stale_nodes().unwrap();
    let left = members(&run).unwrap();
    let me = bus::Member { role: SUPERVISOR_ROLE.into(), alive: true, pid: std::process::id() };
    assert_eq!(left, vec![me]);
}

#[test]
fn a_run_goes_on_after_its_node_is_sigkilled_again_and_again() {
    let run = fresh_run("rk");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(99)).unwrap();
    let ticks = sup.publisher::<Tick>().unwrap();
    let meas = sup.subscriber::<Measurement>().unwrap();
    let events = sup.subscriber::<Event>().unwrap();

    // More restarts than a service has publisher slots: each dead plant holds one until
    // its stale resources are removed.
    let restarts = qos::MAX_PUBLISHERS as u64 + 2;
    with_waiter(&[&meas, &events], |w| {
        for (step, instance) in (100..100 + restarts).enumerate() {
            let (step, instance) = (step as u64, InstanceId(instance));
            let mut plant = Echo::spawn(&run, instance, "plant");
            await_ready(w, &events, &[instance]);
            let header = Header { step, sim_time: 0.0, sender: InstanceId(99) };
            ticks.publish(&Tick { header, ..Tick::default() }).unwrap();
            let m = recv(w, &meas, PATIENCE).expect("the restarted plant answers");
            assert_eq!((m.header.step, m.header.sender), (step, instance));

            plant.kill();
            cleanup_stale_nodes().unwrap();
            let after = members(&run).unwrap();
            assert!(after.iter().all(|m| m.alive), "stale nodes left: {after:?}");
            assert!(after.iter().any(|m| m.role == SUPERVISOR_ROLE));
        }
    })
    .unwrap();
}

#[test]
fn services_of_a_killed_run_are_removed_and_its_id_is_reusable() {
    let run = fresh_run("rr");
    {
        let mut supervisor = Echo::spawn(&run, InstanceId(1), "hold");
        let observer = open_when_ready(&run, "observer", InstanceId(3));
        let events = observer.subscriber::<Event>().unwrap();
        let mut plant = Echo::spawn(&run, InstanceId(2), "plant");
        with_waiter(&[&events], |w| await_ready(w, &events, &[InstanceId(2)])).unwrap();
        supervisor.kill();
        plant.kill();
    }
    cleanup_stale_nodes().unwrap();
    assert_eq!(members(&run).unwrap(), vec![], "every node of the killed run is gone");

    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(10)).unwrap();
    let ticks = sup.publisher::<Tick>().unwrap();
    let meas = sup.subscriber::<Measurement>().unwrap();
    let events = sup.subscriber::<Event>().unwrap();
    let _plant = Echo::spawn(&run, InstanceId(11), "plant");
    with_waiter(&[&meas, &events], |w| {
        await_ready(w, &events, &[InstanceId(11)]);
        ticks.publish(&Tick::default()).unwrap();
        let m = recv(w, &meas, PATIENCE).expect("the new run works under the old id");
        assert_eq!(m.header.sender, InstanceId(11));
    })
    .unwrap();
}
