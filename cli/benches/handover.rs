//! The floor under the lockstep: wall time per round of a ring of processes that only hand a
//! sample on, all pinned to one core like the lockstep, for rings of 2, 3 and 4 processes and
//! every way of waking the next process (`common::ring`).
//!
//! `cargo bench -p cli --bench handover [-- ROUNDS]` (default 20 000 rounds per ring,
//! 5 repetitions each, medians).

mod common;

use common::median;
use common::ring::{self, KINDS};
use supervisor::affinity::{CpuMask, Pinned};

fn main() {
    if ring::serve_if_relay() {
        return;
    }
    let rounds: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20_000);
    let pinned = Pinned::here();
    let cpu = pinned.as_ref().map(|p| CpuMask::single(p.cpu()));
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
    }
}
