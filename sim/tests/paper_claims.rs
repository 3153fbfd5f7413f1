//! The paper's claims about HSMC-ESO with the ECBF against PD-ESO and LQR-3D, on scenario 1.
//!
//! With the paper's own settings (`rest_to_rest.toml`) the reference's combined tilt leaves the
//! filter's cone, so the filter keeps HSMC-ESO inside the bound at the cost of tracking; with a
//! reference that fits the cone (`rest_to_rest_cone.toml`) HSMC-ESO both tracks best and stays
//! inside while the baselines leave the bound.

use controller::Law;
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process};
use sim::metrics::Summary;
use std::path::Path;

fn run(file: &str, law: Law) -> Summary {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(file);
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.controller.config.law = law;
    run_in_process(&scenario, &mut Discard).unwrap()
}

#[test]
fn with_a_cone_consistent_reference_hsmc_eso_tracks_best_and_stays_inside() {
    let [hsmc, pd, lqr] =
        [Law::HsmcEso, Law::PdEso, Law::Lqr3d].map(|l| run("rest_to_rest_cone.toml", l));
    for axis in ["x", "y", "phi_x", "phi_y"] {
        let ise = |s: &Summary| s.metrics[axis].ise;
        assert!(
            ise(&hsmc) < ise(&pd) && ise(&hsmc) < ise(&lqr),
            "{axis}: {} vs {} / {}",
            ise(&hsmc),
            ise(&pd),
            ise(&lqr)
        );
    }
    assert!(hsmc.max_tilt_rad < 0.1, "HSMC-ESO max tilt {}", hsmc.max_tilt_rad);
    assert!(
        pd.max_tilt_rad > 0.1 && lqr.max_tilt_rad > 0.1,
        "baselines {} / {}",
        pd.max_tilt_rad,
        lqr.max_tilt_rad
    );
    let arrival = |s: &Summary| s.time_to_goal_s.expect("arrives");
    assert!(arrival(&hsmc) < arrival(&pd) && arrival(&hsmc) < arrival(&lqr));
}

#[test]
fn with_the_papers_box_reference_the_filter_trades_tracking_for_the_bound() {
    let hsmc = run("rest_to_rest.toml", Law::HsmcEso);
    let pd = run("rest_to_rest.toml", Law::PdEso);
    assert!(hsmc.max_tilt_rad < 0.1, "HSMC-ESO max tilt {}", hsmc.max_tilt_rad);
    assert!(pd.max_tilt_rad > 0.1, "PD-ESO max tilt {}", pd.max_tilt_rad);
    // The filter refuses the reference's 0.141 rad combined tilt: HSMC-ESO falls behind.
    assert!(hsmc.metrics["x"].ise > 10.0 * pd.metrics["x"].ise);
}
