//! Each law balances the full 3D plant from 0.05 rad tilt in both planes and a 0.1 rad yaw
//! offset: after 10 s the tilt is under 1e-3 rad and the ball within 1 cm of its start.

mod common;

use common::{ClosedLoop, config};
use controller::{Law, Reference};
use plant::PlantConfig;

fn balance(law: Law) {
    let plant = PlantConfig { initial_q: [0.0, 0.0, 0.05, 0.05, 0.1], ..PlantConfig::default() };
    let mut lp = ClosedLoop::new(plant, &config(law), 1e-3);
    let records = lp.run(10.0, |_| Reference::rest_at([0.0; 5]));
    let last = records.last().unwrap();
    let tilt = last.q[2].hypot(last.q[3]);
    let dist = last.q[0].hypot(last.q[1]);
    let peak_pos = records.iter().map(|r| r.q[0].hypot(r.q[1])).fold(0.0, f64::max);
    let peak_tau = records.iter().flat_map(|r| r.cmd.tau).map(f64::abs).fold(0.0, f64::max);
    println!(
        "{law:?}: after 10 s tilt {tilt:.2e} rad, position {dist:.2e} m, yaw {:.2e} rad; \
         peak excursion {peak_pos:.3} m, peak wheel torque {peak_tau:.3} N m",
        last.q[4]
    );
    assert!(tilt < 1e-3, "{law:?}: tilt {tilt:e}");
    assert!(dist < 0.01, "{law:?}: position {dist:e}");
}

#[test]
fn hsmc_eso_balances() {
    balance(Law::HsmcEso);
}

#[test]
fn pd_eso_balances() {
    balance(Law::PdEso);
}

#[test]
fn lqr_3d_balances() {
    balance(Law::Lqr3d);
}
