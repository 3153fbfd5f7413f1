//! A lockstep hand-over allocates on the heap only what iceoryx2 itself does once the ports are
//! open: waiting for the answer and taking it (the trust verdict, the queue's count) allocate
//! nothing, and publishing a sample only iceoryx2 0.10's shared state of the loaned sample
//! (`ChunkMutSharedState::new`, one `Rc` a loan). A global allocator counts every allocation of
//! this process over 1,000 round trips with an echoing node process; the bus itself allocated
//! three more a round before (its error map copied the port's name on every send and receive).

mod common;

use std::alloc::System;

use bus::samples::{Header, InstanceId, Tick};
use bus::with_waiter;
use common::{PATIENCE, PlantEcho, await_ready, recv};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

/// The system allocator, counting every allocation and reallocation.
#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

const ROUNDS: u64 = 1000;

fn header(step: u64) -> Header {
    Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId(99) }
}

#[test]
fn a_thousand_round_trips_allocate_only_iceoryx2s_loans() {
    let pp = PlantEcho::start("al");
    let allocations = with_waiter(&[&pp.meas, &pp.events], |w| {
        await_ready(w, &pp.events, &[PlantEcho::PLANT]);
        let round = |w: &mut bus::Waiter<'_>, k: u64| {
            let tick = Tick { header: header(k), tau_v: [k as f64, 0.0, 0.5], ..Tick::default() };
            assert_eq!(pp.ticks.publish(&tick).unwrap(), 1, "the echo receives tick {k}");
            let m = recv(w, &pp.meas, PATIENCE).unwrap_or_else(|| panic!("measurement {k}"));
            assert_eq!(m.header.step, k);
        };
        // The first rounds fill what is filled once: the publisher's verdict, the connection.
        for k in 0..10 {
            round(w, k);
        }
        let region = Region::new(GLOBAL);
        for k in 10..10 + ROUNDS {
            round(w, k);
        }
        let change = region.change();
        (change.allocations + change.reallocations) as u64
    })
    .unwrap();
    pp.stop(header(ROUNDS + 10));
    assert!(
        allocations <= ROUNDS,
        "{allocations} allocations in {ROUNDS} round trips: more than iceoryx2's one a loan"
    );
}
