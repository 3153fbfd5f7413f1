//! The ECBF keeps the tilt inside the cone under a push that takes the baselines out of it.
//!
//! Push: `[40, 20, 0]` N (world axes) on the body's axis 0.5 m above the ball centre (its centre
//! of mass) for 0.1 s at t = 1 s, from upright rest, so both tilt planes and the cone (not a
//! single plane's bound) are exercised.

mod common;

use common::{ClosedLoop, Record, config, max_tilt};
use controller::config::BarrierForm;
use controller::{Law, Reference, flags};
use plant::{PlantConfig, Push};

const THETA_MAX: f64 = 0.1;
/// The barrier is enforced at the samples on the estimated state: between samples and through
/// the observer's error the true tilt may exceed it slightly.
const TOLERANCE: f64 = 1e-3;

fn pushed(cfg: &controller::ControllerConfig) -> Vec<Record> {
    let push = Push { force: [40.0, 20.0, 0.0], height: 0.5, start: 1.0, duration: 0.1 };
    let plant = PlantConfig { pushes: vec![push], ..PlantConfig::default() };
    ClosedLoop::new(plant, cfg, 1e-3).run(12.0, |_| Reference::rest_at([0.0; 5]))
}

#[test]
fn ecbf_keeps_hsmc_inside_the_cone_where_the_baselines_leave_it() {
    let pd = max_tilt(&pushed(&config(Law::PdEso)));
    let lqr = max_tilt(&pushed(&config(Law::Lqr3d)));
    let mut unfiltered = config(Law::HsmcEso);
    unfiltered.ecbf.enabled = Some(false);
    let hsmc_off = max_tilt(&pushed(&unfiltered));
    let filtered = pushed(&config(Law::HsmcEso));
    let hsmc_on = max_tilt(&filtered);
    let active = filtered.iter().filter(|r| r.cmd.flags & flags::QP_ACTIVE != 0).count();
    let fallback = filtered.iter().filter(|r| r.cmd.flags & flags::QP_FALLBACK != 0).count();
    println!(
        "peak tilt: PD-ESO {pd:.4}, LQR-3D {lqr:.4}, HSMC-ESO without ECBF {hsmc_off:.4}, \
         with ECBF {hsmc_on:.4} (QP active {active} steps, fallback {fallback})"
    );
    assert!(pd > THETA_MAX, "the push must take PD-ESO out of the cone: {pd}");
    assert!(lqr > THETA_MAX, "and LQR-3D: {lqr}");
    assert!(hsmc_off > THETA_MAX, "HSMC-ESO alone leaves it too: {hsmc_off}");
    assert!(hsmc_on <= THETA_MAX + TOLERANCE, "with the ECBF: {hsmc_on}");
    assert!(active > 0);
    // After the push the robot is back upright and the filter idle.
    let last = filtered.last().unwrap();
    let tilt = last.q[2].hypot(last.q[3]);
    assert!(
        tilt < 5e-3 && last.cmd.flags == 0,
        "after 11 s: tilt {tilt}, flags {}",
        last.cmd.flags
    );
}

#[test]
fn robust_margin_keeps_a_wider_distance_from_the_boundary() {
    let plain = max_tilt(&pushed(&paper_form()));
    let mut robust = paper_form();
    robust.ecbf.robust_margin = true;
    let robust = max_tilt(&pushed(&robust));
    println!("cone: peak tilt with the ECBF {plain:.4}, with the robust margin {robust:.4}");
    assert!(robust < plain - 0.01, "{robust} vs {plain}");
}

#[test]
fn the_polygon_takes_the_robust_margin_only_with_the_slack_for_it() {
    let mut robust = config(Law::HsmcEso);
    robust.ecbf.robust_margin = true;
    let params = model::Params::default();
    let refused = controller::Controller::new(&params, &robust, 1e-3).unwrap_err().to_string();
    assert!(refused.contains("ecbf.robust_margin") && refused.contains("ecbf.k[0]"), "{refused}");
    // The cone scenarios' gains (both roots at -20) leave the slack.
    let mut plain = config(Law::HsmcEso);
    plain.ecbf.k = [400.0, 40.0];
    robust.ecbf.k = [400.0, 40.0];
    let (plain, robust) = (pushed(&plain), pushed(&robust));
    let (tp, tr) = (max_tilt(&plain), max_tilt(&robust));
    println!("polygon, K_l = [400, 40]: peak tilt {tp:.4}, with the robust margin {tr:.4}");
    assert!(tr < tp, "{tr} vs {tp}");
    assert_eq!(fallbacks(&robust), 0);
}

fn peak_tau(records: &[Record]) -> f64 {
    records.iter().flat_map(|x| x.cmd.tau).map(f64::abs).fold(0.0, f64::max)
}

fn fallbacks(records: &[Record]) -> usize {
    records.iter().filter(|r| r.cmd.flags & flags::QP_FALLBACK != 0).count()
}

/// HSMC-ESO with the paper's cone barrier.
fn paper_form() -> controller::ControllerConfig {
    let mut cfg = config(Law::HsmcEso);
    cfg.ecbf.form = BarrierForm::Paper;
    cfg
}

#[test]
fn the_cones_relaxed_qp_keeps_the_tilt_without_the_torque_spikes_at_upright() {
    let hard = pushed(&paper_form());
    let mut relaxed = paper_form();
    relaxed.ecbf.relaxation_weight = Some(100.0);
    let relaxed = pushed(&relaxed);
    let (th, tr) = (max_tilt(&hard), max_tilt(&relaxed));
    let (uh, ur) = (peak_tau(&hard), peak_tau(&relaxed));
    println!("hard QP: peak tilt {th:.4}, peak wheel torque {uh:.2}; relaxed: {tr:.4}, {ur:.2}");
    assert!((th - tr).abs() < 1e-3, "{th} vs {tr}");
    assert!(ur < 0.5 * uh, "{ur} vs {uh}");
}

#[test]
fn the_polygons_hard_qp_keeps_the_tilt_with_no_fallback_and_no_torque_spike() {
    let cone = pushed(&paper_form());
    let polygon = pushed(&config(Law::HsmcEso));
    let (tc, tp) = (max_tilt(&cone), max_tilt(&polygon));
    let (uc, up) = (peak_tau(&cone), peak_tau(&polygon));
    let (fc, fp) = (fallbacks(&cone), fallbacks(&polygon));
    println!(
        "cone: peak tilt {tc:.4}, peak wheel torque {uc:.2}, fallbacks {fc}; \
         polygon: {tp:.4}, {up:.2}, {fp}"
    );
    assert!(fc > 0, "the cone's hard QP falls back under this push");
    assert_eq!(fp, 0, "the polygon's never does");
    assert!(tp <= THETA_MAX + TOLERANCE, "{tp}");
    assert!(up < 0.5 * uc, "{up} vs {uc}");
}

#[test]
fn the_filter_also_guards_a_baseline_when_switched_on() {
    let mut pd = config(Law::PdEso);
    pd.ecbf.enabled = Some(true);
    let peak = max_tilt(&pushed(&pd));
    assert!(peak <= THETA_MAX + TOLERANCE, "{peak}");
}
