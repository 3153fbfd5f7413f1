//! The published results regenerate themselves: the README's generated section and
//! `docs/results.md` are exactly what `ballbot results` writes from the code as it is, so a
//! change that moves a number (a gain, the planner, a law) fails here, naming the line.

mod cosim_common;

use cosim_common::*;

#[test]
fn the_published_results_are_what_the_code_produces() {
    let checked = run(&["results", "--check"]);
    assert!(
        checked.status.success(),
        "the README or docs/results.md no longer match the code; regenerate with \
         `cargo run --release -- results` and review the diff:\n{}",
        checked.stderr
    );
}
