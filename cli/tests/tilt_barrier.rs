//! The default tilt barrier (the polygon with braking, `controller::ecbf::polygon`) on the
//! scenarios of the paper: HSMC-ESO's hard QP never falls back, its wheel torques stay small,
//! and the tilt stays inside the bound; the paper's cone, on the same runs, falls back.

use bus::samples::command_flags;
use controller::config::BarrierForm;
use report::RunTrace;
use sim::Scenario;
use sim::lockstep::run_in_process;
use std::path::Path;

/// The tilt bound of the scenarios \[rad\], and what the true tilt may exceed it by: the
/// barrier holds on the estimate at the samples (the ESO's tilt error is of order 1e-5 rad).
const THETA_MAX: f64 = 0.1;
const TOLERANCE: f64 = 1e-3;

/// HSMC-ESO on `file` with the barrier `form`: QP fallbacks, peak wheel torque, max tilt.
fn run(file: &str, form: BarrierForm) -> (usize, f64, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(file);
    let mut scenario = Scenario::load(&path).expect("scenario");
    scenario.controller.config.law = controller::Law::HsmcEso;
    scenario.controller.config.ecbf.form = form;
    let mut trace = RunTrace::new();
    let summary = run_in_process(&scenario, &mut trace).expect("run");
    let fallbacks = trace.commands_flagged(command_flags::QP_FALLBACK);
    (fallbacks, summary.peak_torque_nm, summary.max_tilt_rad)
}

#[test]
fn hsmc_esos_hard_qp_never_falls_back_on_the_papers_scenarios() {
    for (file, torque_bound) in [
        ("rest_to_rest.toml", Some(5.0)),
        ("indoor_rrt_cone.toml", Some(5.0)),
        ("push_disturbance.toml", None),
    ] {
        let (fallbacks, peak, tilt) = run(file, BarrierForm::Polygon);
        println!(
            "{file}: {fallbacks} QP fallbacks, peak wheel torque {peak:.3} N m, tilt {tilt:.4}"
        );
        assert_eq!(fallbacks, 0, "{file}: the polygon's hard QP is always feasible");
        assert!(tilt <= THETA_MAX + TOLERANCE, "{file}: tilt {tilt}");
        if let Some(bound) = torque_bound {
            assert!(peak <= bound, "{file}: peak wheel torque {peak} N m");
        }
    }
    let (fallbacks, peak, _) = run("rest_to_rest.toml", BarrierForm::Paper);
    println!("rest_to_rest.toml, the paper's cone: {fallbacks} QP fallbacks, peak {peak:.3} N m");
    assert!(fallbacks > 0 && peak > 5.0, "the cone loses its authority at upright");
}
