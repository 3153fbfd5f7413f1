//! The floor under the lockstep: wall time per round of a ring of processes that only hand a
//! sample on, all pinned to one core like the lockstep, for rings of 2, 3 and 4 processes and
//! every way of waking the next process (`common::ring`).
//!
//! `cargo bench -p cli --bench handover [-- ROUNDS]` (default 20 000 rounds per ring,
//! 5 repetitions each, medians). The medians go to `docs/bench/handover.json` as
//! `<kind>_<ring>_us` per round (`bus_3_us`, `bus_yielding_4_us`, `iceoryx2_4_us`,
//! `futex_3_us`, ...) and `iceoryx2_over_bus_4` (the ring of 4's ratio).

mod common;

use common::median;
use common::record::{Record, command_line};
use common::ring::{self, KINDS};
use supervisor::affinity::{CpuMask, Pinned};

fn main() {
    if ring::serve_if_relay() {
        return;
    }
    let rounds: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20_000);
    let pinned = Pinned::here();
    let cpu = pinned.as_ref().map(|p| CpuMask::single(p.cpu()));
    let mut record = Record::new("handover");
    let mut ring_of_4 = std::collections::BTreeMap::new();
    println!("ring of n processes on one core, {rounds} rounds, 5 repetitions, medians:");
    for (kind, ring) in KINDS.into_iter().flat_map(|k| (2..=4).map(move |r| (k, r))) {
        let times: Vec<f64> = (0..5).map(|_| ring::drive(kind, ring, rounds, cpu)).collect();
        let m = median(times.clone());
        let all: Vec<String> = times.iter().map(|t| format!("{t:.1}")).collect();
        println!(
            "  {kind:<14} {ring} hand-overs: {m:6.2} us/round, {:5.2} us/hand-over   [{}]",
            m / ring as f64,
            all.join(", ")
        );
        let key = kind.replace(", ", "_");
        record.figure(format!("{key}_{ring}_us"), format!("{m:.1}"));
        if ring == 4 {
            ring_of_4.insert(key, m);
        }
    }
    record
        .figure("iceoryx2_over_bus_4", format!("{:.2}", ring_of_4["iceoryx2"] / ring_of_4["bus"]));
    record.write(&command_line("cli", "handover"));
}
