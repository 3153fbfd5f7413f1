//! The disturbance scenario: the push on the body drives PD-ESO and LQR-3D out of the 0.1 rad
//! tilt bound, while HSMC-ESO with its ECBF stays inside for the whole run (and leaves it
//! without the ECBF).

use controller::Law;
use report::RunTrace;
use report::metrics::tilt;
use sim::Scenario;
use sim::lockstep::run_in_process;
use std::path::Path;

/// Seconds after the push's start in which its effect is looked at.
const WINDOW: f64 = 3.0;

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/push_disturbance.toml");
    Scenario::load(&path).expect("push_disturbance.toml loads")
}

/// Largest tilt of the whole run and of the window after `from`.
fn tilts(scenario: &Scenario, law: Law, from: f64) -> (f64, f64) {
    let mut s = scenario.clone();
    s.controller.config.law = law;
    let mut trace = RunTrace::new();
    let summary = run_in_process(&s, &mut trace).expect("the run completes");
    let window = trace
        .truth
        .iter()
        .filter(|t| (from..=from + WINDOW).contains(&t.header.sim_time))
        .map(|t| tilt(&t.q))
        .fold(0.0, f64::max);
    (summary.max_tilt_rad, window)
}

#[test]
fn the_push_takes_the_baselines_out_of_the_bound_but_not_hsmc_eso() {
    let pushed = scenario();
    let bound = pushed.controller.config.theta_max;
    assert_eq!(bound, 0.1);
    assert_eq!(pushed.plant.pushes.len(), 1);
    let start = pushed.plant.pushes[0].start;
    let mut calm = pushed.clone();
    calm.plant.pushes.clear();

    let (hsmc_run, hsmc_window) = tilts(&pushed, Law::HsmcEso, start);
    assert!(hsmc_run < bound, "HSMC-ESO with the ECBF: max tilt {hsmc_run} rad over the run");
    assert!(hsmc_window > 0.5 * bound, "the push moves HSMC-ESO too ({hsmc_window} rad)");
    // The ECBF is what keeps it inside: the same law without it leaves the bound too.
    let mut unfiltered = pushed.clone();
    unfiltered.controller.config.ecbf.enabled = Some(false);
    let (_, no_ecbf) = tilts(&unfiltered, Law::HsmcEso, start);
    assert!(no_ecbf > bound, "HSMC-ESO without the ECBF: {no_ecbf} rad after the push");
    for law in [Law::PdEso, Law::Lqr3d] {
        let (_, window) = tilts(&pushed, law, start);
        assert!(window > bound, "{law:?}: {window} rad after the push should exceed {bound}");
        // Without the push the same window stays inside: it is the push that takes them out
        // (they also leave the bound at the start and end of the move, outside this window).
        let (_, calm_window) = tilts(&calm, law, start);
        assert!(calm_window < bound, "{law:?} without the push: {calm_window} rad");
    }
}
