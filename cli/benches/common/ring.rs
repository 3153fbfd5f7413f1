//! Rings of processes that only hand a sample on: the floor under the lockstep (a step with
//! `n` hand-overs cannot be faster than the ring of `n`). The bench binary itself is each relay
//! of a ring, started again with [`RELAY_ENV`]. Wake-up kinds ([`KINDS`]), each with the sample
//! itself sent over iceoryx2:
//!
//! - `bus`: this project's bus ([`bus::Publisher`], [`bus::Waiter`]: doorbells on a futex),
//!   each process asleep while it waits;
//! - `bus, yielding`: the same, each process joined to the chain's core as the lockstep's are
//!   ([`supervisor::affinity::join_chain`]), so that it yields the core before it sleeps;
//! - `iceoryx2`: iceoryx2's own event services (a Unix datagram socket per listener), which the
//!   bus used before;
//! - `futex`: a bare futex word per hop, the cheapest sleep there is.

use bus::samples::{Command, Estimate, InstanceId, Measurement, Tick};
use bus::{Bus, Publisher, RunId, SUPERVISOR_ROLE, Sample, Subscriber, Wake, with_waiter};
use iceoryx2::prelude::{LogLevel, set_log_level_from_env_or};
use std::process::{Child, Command as Process};
use std::time::{Duration, Instant};
use supervisor::affinity::{self, CpuMask};

/// The wake-up mechanisms.
pub const KINDS: [&str; 4] = ["bus", "bus, yielding", "iceoryx2", "futex"];

/// The environment variable that makes the bench binary a relay:
/// `<kind>:<ring>:<hop>:<run id>:<last step>`.
const RELAY_ENV: &str = "BALLBOT_HANDOVER_RELAY";

/// How long a relay waits for a sample before it gives up (the driver is gone).
const IDLE_LIMIT: Duration = Duration::from_secs(5);

/// Hands every sample of `I` on as a sample of `O` with the same step, until step `last`.
fn relay<I: Sample, O: Sample + Default>(bus: &Bus, last: u64) {
    let input: Subscriber<I> = bus.subscriber().expect("subscriber");
    let output: Publisher<O> = bus.publisher().expect("publisher");
    with_waiter(&[&input], |w| {
        loop {
            let mut done = false;
            input
                .drain(|s| {
                    let mut out = O::default();
                    out.header_mut().step = s.header().step;
                    output.publish(&out).expect("publish");
                    done |= s.header().step >= last;
                })
                .expect("receive");
            if done || w.wait(IDLE_LIMIT).expect("wait") != Wake::Notified {
                return;
            }
        }
    })
    .expect("waiter");
}

/// Runs hop `hop` (1-based) of a ring of `ring` processes: the driver publishes Measurements,
/// the hops pass Measurement -> Estimate -> Command, and the last hop publishes a Tick back.
fn run_relay(ring: usize, hop: usize, bus: &Bus, last: u64) {
    match (hop, hop + 1 == ring) {
        (1, true) => relay::<Measurement, Tick>(bus, last),
        (1, false) => relay::<Measurement, Estimate>(bus, last),
        (2, true) => relay::<Estimate, Tick>(bus, last),
        (2, false) => relay::<Estimate, Command>(bus, last),
        (3, _) => relay::<Command, Tick>(bus, last),
        _ => panic!("ring {ring} has no hop {hop}"),
    }
}

/// One ring of `kind`: starts its relays and drives it; returns the mean microseconds per
/// round over `rounds` rounds after a warm-up.
pub fn drive(kind: &str, ring: usize, rounds: u64, cpu: Option<CpuMask>) -> f64 {
    let run = RunId::generate();
    let warm_up = 1_000;
    let last = warm_up + rounds;
    let mut children: Vec<Child> = (1..ring)
        .map(|hop| {
            let mut p = Process::new(std::env::current_exe().unwrap());
            p.env(RELAY_ENV, format!("{kind}:{ring}:{hop}:{}:{last}", run.as_str()));
            if let Some(mask) = cpu {
                mask.apply_to_child(&mut p);
            }
            p.spawn().expect("spawn relay")
        })
        .collect();
    let elapsed = match kind {
        "bus" => drive_bus(&run, warm_up, last),
        "bus, yielding" => {
            let cpu = cpu.and_then(|_| affinity::current_cpu());
            std::thread::scope(|s| {
                s.spawn(|| {
                    cpu.map(affinity::join_chain);
                    drive_bus(&run, warm_up, last)
                })
                .join()
                .expect("driver")
            })
        }
        "iceoryx2" => bare::drive::<bare::Iceoryx2>(run.as_str(), ring, warm_up, rounds),
        _ => bare::drive::<bare::Futex>(run.as_str(), ring, warm_up, rounds),
    };
    for c in &mut children {
        c.wait().expect("relay exit");
    }
    elapsed.as_secs_f64() / rounds as f64 * 1e6
}

/// The driver's side of a `bus` ring: publishes Measurement k, waits for Tick k.
fn drive_bus(run: &RunId, warm_up: u64, last: u64) -> Duration {
    // As the run's supervisor, whose bus removes the run's doorbell page when dropped.
    let bus = Bus::open(run, SUPERVISOR_ROLE, InstanceId(1)).expect("bus");
    let out: Publisher<Measurement> = bus.publisher().expect("publisher");
    let back: Subscriber<Tick> = bus.subscriber().expect("subscriber");
    with_waiter(&[&back], |w| {
        let send = |k: u64| {
            let mut m = Measurement::default();
            m.header.step = k;
            out.publish(&m).expect("publish");
        };
        // Until every relay is connected, step 0 is sent again every 10 ms.
        let mut answered = false;
        while !answered {
            send(0);
            w.wait(Duration::from_millis(10)).expect("wait");
            back.drain(|t| answered |= t.header.step == 0).expect("receive");
        }
        let mut start = Instant::now();
        for k in 1..=last {
            if k == warm_up + 1 {
                start = Instant::now();
            }
            send(k);
            let mut got = false;
            while !got {
                assert_eq!(w.wait(IDLE_LIMIT).expect("wait"), Wake::Notified, "ring stalled");
                back.drain(|t| got |= t.header.step == k).expect("receive");
            }
        }
        start.elapsed()
    })
    .expect("waiter")
}

/// If this process was started as a relay of a ring ([`RELAY_ENV`] set), runs its hop and
/// returns true; a bench's `main` calls this first.
pub fn serve_if_relay() -> bool {
    set_log_level_from_env_or(LogLevel::Error);
    let Ok(spec) = std::env::var(RELAY_ENV) else { return false };
    let parts: Vec<&str> = spec.split(':').collect();
    let [kind, ring, hop, run, last] = parts[..] else { panic!("bad {RELAY_ENV}: {spec}") };
    let (ring, hop, last) = (ring.parse().unwrap(), hop.parse().unwrap(), last.parse().unwrap());
    match kind {
        "bus" | "bus, yielding" => {
            if kind != "bus" {
                affinity::join_chain(affinity::current_cpu().expect("a relay's CPU"));
            }
            let run = RunId::new(run).expect("run id");
            // The driver, as the run's supervisor, creates the doorbell page: wait for it.
            let end = Instant::now() + Duration::from_secs(10);
            let bus = loop {
                match Bus::open(&run, &format!("relay{hop}"), InstanceId(1 + hop as u64)) {
                    Ok(bus) => break bus,
                    Err(e) if Instant::now() > end => panic!("relay {hop}: {e}"),
                    Err(_) => std::thread::sleep(Duration::from_millis(5)),
                }
            };
            run_relay(ring, hop, &bus, last);
        }
        "iceoryx2" => bare::relay::<bare::Iceoryx2>(run, ring, hop, last),
        _ => bare::relay::<bare::Futex>(run, ring, hop, last),
    }
    true
}

/// Bare rings: each process takes a `u64` step from the iceoryx2 service of its hop, hands it
/// on to the next hop's service, and sleeps in between with a [`bare::WakeUp`].
mod bare {
    use iceoryx2::port::{publisher::Publisher, subscriber::Subscriber};
    use iceoryx2::prelude::*;
    use std::time::{Duration, Instant};

    /// How a hop wakes the process of the next one.
    pub trait WakeUp: Sized {
        /// The wake-up of ring `run` from hop `from` to hop `to`.
        fn open(node: &Node<ipc::Service>, run: &str, from: usize, to: usize) -> Self;
        /// Wakes the process of hop `to`.
        fn ring(&self);
        /// A token taken before looking for input, for [`Self::sleep`].
        fn ticket(&self) -> u32;
        /// Sleeps until rung after `ticket` was taken, or `timeout`.
        fn sleep(&self, ticket: u32, timeout: Duration);
        /// Removes what the ring `run` left behind, once every hop has opened it.
        fn remove(_run: &str) {}
    }

    /// iceoryx2's event services (a Unix datagram socket per listener).
    pub struct Iceoryx2 {
        listener: iceoryx2::port::listener::Listener<ipc::Service>,
        notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    }

    impl WakeUp for Iceoryx2 {
        fn open(node: &Node<ipc::Service>, run: &str, from: usize, to: usize) -> Self {
            let event = |i| {
                node.service_builder(&name(run, i))
                    .event()
                    .event_id_max_value(0)
                    .open_or_create()
                    .unwrap()
            };
            Self {
                listener: event(from).listener_builder().create().unwrap(),
                notifier: event(to).notifier_builder().create().unwrap(),
            }
        }
        fn ring(&self) {
            self.notifier.notify().unwrap();
        }
        fn ticket(&self) -> u32 {
            0
        }
        fn sleep(&self, _: u32, timeout: Duration) {
            self.listener.timed_wait(|_| {}, timeout).unwrap();
        }
    }

    /// A futex word per hop on a page shared by the ring's processes.
    pub struct Futex {
        words: &'static [std::sync::atomic::AtomicU32; 16],
        from: usize,
        to: usize,
    }

    impl Futex {
        fn file(run: &str) -> std::ffi::CString {
            std::ffi::CString::new(format!("/ballbot-bench-{run}")).unwrap()
        }
    }

    impl WakeUp for Futex {
        fn open(_: &Node<ipc::Service>, run: &str, from: usize, to: usize) -> Self {
            let file = Self::file(run);
            // SAFETY: a fresh or existing 4 KiB shared page, mapped for the process's lifetime
            // (leaked on purpose: a bench process).
            let words = unsafe {
                let fd = libc::shm_open(file.as_ptr(), libc::O_CREAT | libc::O_RDWR, 0o600);
                assert!(fd >= 0 && libc::ftruncate(fd, 4096) == 0);
                let p = libc::mmap(
                    std::ptr::null_mut(),
                    4096,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_SHARED,
                    fd,
                    0,
                );
                assert_ne!(p, libc::MAP_FAILED);
                &*(p as *const [std::sync::atomic::AtomicU32; 16])
            };
            Self { words, from, to }
        }
        fn ring(&self) {
            let word = &self.words[self.to];
            word.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            // SAFETY: a valid u32 in shared memory.
            unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, 1, 0, 0, 0) };
        }
        fn ticket(&self) -> u32 {
            self.words[self.from].load(std::sync::atomic::Ordering::SeqCst)
        }
        fn sleep(&self, ticket: u32, timeout: Duration) {
            let ts = libc::timespec {
                tv_sec: timeout.as_secs() as libc::time_t,
                tv_nsec: timeout.subsec_nanos() as libc::c_long,
            };
            let word = self.words[self.from].as_ptr();
            // SAFETY: as above; `ts` outlives the call.
            unsafe { libc::syscall(libc::SYS_futex, word, libc::FUTEX_WAIT, ticket, &ts, 0, 0) };
        }
        fn remove(run: &str) {
            // SAFETY: a valid C string.
            unsafe { libc::shm_unlink(Self::file(run).as_ptr()) };
        }
    }

    fn name(run: &str, hop: usize) -> ServiceName {
        ServiceName::new(&format!("ballbot-bench/{run}/{hop}")).unwrap()
    }

    /// One process's hop of a ring.
    struct Hop<W> {
        input: Subscriber<ipc::Service, u64, ()>,
        output: Publisher<ipc::Service, u64, ()>,
        wake: W,
        _node: Node<ipc::Service>,
    }

    impl<W: WakeUp> Hop<W> {
        fn open(run: &str, ring: usize, at: usize) -> Self {
            let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
            let to = (at + 1) % ring;
            let data = |i| {
                node.service_builder(&name(run, i))
                    .publish_subscribe::<u64>()
                    .open_or_create()
                    .unwrap()
            };
            Self {
                input: data(at).subscriber_builder().create().unwrap(),
                output: data(to).publisher_builder().create().unwrap(),
                wake: W::open(&node, run, at, to),
                _node: node,
            }
        }

        fn send(&self, k: u64) {
            self.output.loan_uninit().unwrap().write_payload(k).send().unwrap();
            self.wake.ring();
        }

        /// The newest step waiting, sleeping for it up to `timeout`.
        fn next(&self, timeout: Duration) -> Option<u64> {
            let start = Instant::now();
            loop {
                let ticket = self.wake.ticket();
                let mut newest = None;
                while let Some(s) = self.input.receive().unwrap() {
                    newest = Some(*s.payload());
                }
                if newest.is_some() || start.elapsed() >= timeout {
                    return newest;
                }
                self.wake.sleep(ticket, timeout);
            }
        }
    }

    /// Hop `at` of a ring of `ring` processes, until step `last`.
    pub fn relay<W: WakeUp>(run: &str, ring: usize, at: usize, last: u64) {
        let hop = Hop::<W>::open(run, ring, at);
        while let Some(k) = hop.next(super::IDLE_LIMIT) {
            hop.send(k);
            if k >= last {
                return;
            }
        }
    }

    /// The driver's side (hop 0): the wall time of `rounds` rounds after `warm_up` ones.
    pub fn drive<W: WakeUp>(run: &str, ring: usize, warm_up: u64, rounds: u64) -> Duration {
        let hop = Hop::<W>::open(run, ring, 0);
        while hop.next(Duration::from_millis(10)).is_none() {
            hop.send(0);
        }
        W::remove(run);
        let mut start = Instant::now();
        for k in 1..=warm_up + rounds {
            if k == warm_up + 1 {
                start = Instant::now();
            }
            hop.send(k);
            while hop.next(super::IDLE_LIMIT).expect("ring stalled") != k {}
        }
        start.elapsed()
    }
}
