//! The paper's claims about HSMC-ESO with the ECBF against PD-ESO and LQR-3D, on scenarios 1
//! and 3, as the README states them.
//!
//! With the paper's own settings (`rest_to_rest.toml`) the reference's combined tilt leaves the
//! filter's cone, so the filter keeps HSMC-ESO inside the bound at the cost of tracking; with a
//! reference that fits the cone (`rest_to_rest_cone.toml`) HSMC-ESO both tracks best and stays
//! inside while the baselines leave the bound. The claims are the paper's, so every run uses
//! the paper's barrier (`[controller.ecbf] form = "paper"`, Eq. 58), not our default polygon,
//! and plans without our tracking tube around the obstacles (`[planner] tracking_margin = 0`).

use controller::Law;
use controller::config::BarrierForm;
use sim::Scenario;
use sim::lockstep::{Discard, run_in_process};
use sim::metrics::Summary;
use std::path::Path;

fn run(file: &str, law: Law) -> Summary {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(file);
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.controller.config.law = law;
    scenario.controller.config.ecbf.form = BarrierForm::Paper;
    if let Some(planner) = &mut scenario.planner {
        planner.tracking_margin = 0.0;
    }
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

/// Per law, in [`Law::ALL`] order, the runs of one scenario file.
fn all(file: &str) -> [Summary; 3] {
    Law::ALL.map(|l| run(file, l))
}

#[test]
fn scenario_3_with_the_cone_config_hsmc_eso_tracks_best_arrives_first_and_everyone_stays_inside() {
    let [hsmc, pd, lqr] = all("indoor_rrt_cone.toml");
    for axis in ["x", "y", "phi_x", "phi_y"] {
        let ise = |s: &Summary| s.metrics[axis].ise;
        assert!(ise(&hsmc) < ise(&pd) && ise(&hsmc) < ise(&lqr), "{axis}");
    }
    for (s, name) in [(&hsmc, "HSMC-ESO"), (&pd, "PD-ESO"), (&lqr, "LQR-3D")] {
        assert!(s.max_tilt_rad < 0.1, "{name} stays inside: {}", s.max_tilt_rad);
    }
    let arrival = |s: &Summary| s.time_to_goal_s.expect("arrives");
    assert!(arrival(&hsmc) < arrival(&pd) && arrival(&hsmc) < arrival(&lqr));
    let yaw = |s: &Summary| s.metrics["phi_z"].ise;
    assert!(yaw(&lqr) < yaw(&hsmc) && yaw(&lqr) < yaw(&pd), "LQR-3D is best on yaw");
}

#[test]
fn scenario_3_with_the_paper_config_only_hsmc_eso_stays_inside_but_it_tracks_worse() {
    let [hsmc, pd, lqr] = all("indoor_rrt.toml");
    assert!(hsmc.max_tilt_rad < 0.1, "HSMC-ESO max tilt {}", hsmc.max_tilt_rad);
    assert!(pd.max_tilt_rad > 0.1 && lqr.max_tilt_rad > 0.1, "the baselines leave the bound");
    for axis in ["x", "y", "phi_x", "phi_y"] {
        let ise = |s: &Summary| s.metrics[axis].ise;
        assert!(ise(&hsmc) > ise(&pd) && ise(&hsmc) > ise(&lqr), "{axis}");
    }
    let arrival = |s: &Summary| s.time_to_goal_s.expect("arrives");
    assert!(arrival(&hsmc) > arrival(&pd) && arrival(&hsmc) > arrival(&lqr), "HSMC-ESO last");
}

#[test]
fn scenario_1_with_the_paper_config_hsmc_eso_arrives_last() {
    let [hsmc, pd, lqr] = all("rest_to_rest.toml");
    let arrival = |s: &Summary| s.time_to_goal_s.expect("arrives");
    assert!(arrival(&hsmc) > arrival(&pd) && arrival(&hsmc) > arrival(&lqr));
    assert!(lqr.max_tilt_rad > 0.1, "LQR-3D leaves the bound too: {}", lqr.max_tilt_rad);
}
