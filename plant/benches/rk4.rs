//! Cost of one RK4 step of the 3D model and of one evaluation of M, N, J. Criterion's medians
//! go to `docs/bench/rk4.json` (`rk4_step_us`, `eom_terms_ns`).

#[path = "../../cli/benches/common/record.rs"]
mod record;

use criterion::{Criterion, criterion_group};
use model::Params;
use model::eom::{Dynamics, State};
use nalgebra::{Vector3, Vector5};
use record::{Record, command_line, criterion_median_ns};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let dynamics = Dynamics::new(&Params::default());
    let state = State {
        q: Vector5::new(0.1, -0.2, 0.05, -0.03, 0.4),
        dq: Vector5::new(0.2, 0.1, -0.3, 0.2, 0.5),
    };
    let tau = Vector3::new(0.1, -0.2, 0.05);
    c.bench_function("eom_terms_M_N_J", |b| b.iter(|| dynamics.terms(black_box(&state))));
    c.bench_function("rk4_step_3d", |b| {
        b.iter(|| {
            plant::rk4_step(&dynamics, black_box(&state), &tau, 1e-3, |_, _| Vector5::zeros())
        })
    });
}

criterion_group!(benches, bench);
fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let mut record = Record::new("rk4");
    if let Some(ns) = criterion_median_ns("rk4_step_3d") {
        record.figure("rk4_step_us", format!("{:.2}", ns / 1e3));
    }
    if let Some(ns) = criterion_median_ns("eom_terms_M_N_J") {
        record.figure("eom_terms_ns", format!("{ns:.0}"));
    }
    record.write(&command_line("plant", "rk4"));
}
