//! Round-trip latency over the bus between two processes, with event wake-ups on both sides:
//! this process publishes Tick k and sleeps until the `bus-echo plant` process's Measurement k
//! wakes it. Two wake-ups per iteration, the cost of one lockstep hop there and back.

use std::process::{Command, Stdio};
use std::time::Duration;

use bus::samples::{Event, EventKind, Header, InstanceId, Measurement, Stop, Tick};
use bus::{Bus, RunId, SUPERVISOR_ROLE, Wake, with_waiter};
use criterion::{Criterion, criterion_group, criterion_main};

const ECHO: InstanceId = InstanceId(2);

fn round_trip(c: &mut Criterion) {
    let run = RunId::new(&format!("bench-{}", RunId::generate())).expect("valid run id");
    let sup = Bus::open(&run, SUPERVISOR_ROLE, InstanceId(1)).expect("bus");
    let ticks = sup.publisher::<Tick>().expect("tick publisher");
    let stop = sup.publisher::<Stop>().expect("stop publisher");
    let meas = sup.subscriber::<Measurement>().expect("measurement subscriber");
    let events = sup.subscriber::<Event>().expect("event subscriber");
    let mut echo = Command::new(env!("CARGO_BIN_EXE_bus-echo"))
        .args([run.as_str(), &ECHO.to_string(), "plant"])
        .stdout(Stdio::null())
        .spawn()
        .expect("bus-echo starts");

    with_waiter(&[&meas, &events], |w| {
        let mut ready = false;
        while !ready {
            assert_eq!(w.wait(Duration::from_secs(10)).expect("wait"), Wake::Notified);
            events
                .drain(|e| ready |= e.kind == EventKind::ComponentStart as u64 && e.subject == ECHO)
                .expect("events");
        }
        let mut step = 0u64;
        c.bench_function("tick_measurement_round_trip", |b| {
            b.iter(|| {
                let header = Header { step, sim_time: 0.0, sender: InstanceId(1) };
                ticks.publish(&Tick { header, ..Tick::default() }).expect("publish");
                loop {
                    if let Some(m) = meas.receive().expect("receive") {
                        assert_eq!(m.header.step, step);
                        break;
                    }
                    assert_eq!(w.wait(Duration::from_secs(10)).expect("wait"), Wake::Notified);
                }
                step += 1;
            })
        });
    })
    .expect("wait set");
    stop.publish(&Stop { header: Header::default(), target: Stop::ALL }).expect("stop");
    echo.wait().expect("bus-echo exits");
}

criterion_group!(benches, round_trip);
criterion_main!(benches);
