//! Tracking a rest-to-rest reference: HSMC-ESO against PD-ESO and LQR-3D.
//!
//! The reference moves the ball from (0, 0) to (1.5, 1) m in 10 s and holds. It is made
//! dynamically consistent through the flat output of each plane (Eq. 87-92): `F(t) = S1 p(t)`
//! with `p` the degree-9 smoothstep (zero derivatives up to the fourth at both ends), so
//! `q_r, q_r', q_r''` and `tau_ff` are those of a trajectory the planar model can follow.

mod common;

use common::{ClosedLoop, Record, config};
use controller::{Law, Reference};
use model::Params;
use model::flat::FlatMaps;
use model::planar::Plane;
use plant::PlantConfig;

const DURATION: f64 = 10.0;
const GOAL: [f64; 2] = [1.5, 1.0];

/// `d^n/dtau^n` of `126 t^5 - 420 t^6 + 540 t^7 - 315 t^8 + 70 t^9` for n = 0..=4.
fn smoothstep(tau: f64) -> [f64; 5] {
    let c: [(f64, i32); 5] = [(126.0, 5), (-420.0, 6), (540.0, 7), (-315.0, 8), (70.0, 9)];
    let mut out = [0.0; 5];
    if tau >= 1.0 {
        out[0] = 1.0;
        return out;
    }
    let tau = tau.max(0.0);
    for (n, o) in out.iter_mut().enumerate() {
        for &(a, p) in &c {
            if p >= n as i32 {
                let falling: f64 = (0..n as i32).map(|k| f64::from(p - k)).product();
                *o += a * falling * tau.powi(p - n as i32);
            }
        }
    }
    out
}

fn reference(t: f64) -> Reference {
    let params = Params::default();
    let s = smoothstep(t / DURATION);
    let mut r = Reference::default();
    for (plane, goal, pos, tilt, torque) in
        [(Plane::Xz, GOAL[0], 0, 3, 1), (Plane::Yz, GOAL[1], 1, 2, 0)]
    {
        let maps = FlatMaps::new(&params, plane);
        let f: [f64; 5] = std::array::from_fn(|n| maps.s1 * goal * s[n] / DURATION.powi(n as i32));
        let st = maps.state(f);
        r.q[pos] = st.pos;
        r.dq[pos] = st.vel;
        r.ddq[pos] = st.acc;
        r.q[tilt] = st.phi;
        r.dq[tilt] = st.dphi;
        r.ddq[tilt] = st.ddphi;
        r.tau_ff[torque] = st.torque;
    }
    r
}

/// ISE and peak error of the position `sqrt(e_x^2 + e_y^2)` over the records.
fn position_error(records: &[Record], period: f64) -> (f64, f64) {
    let e = |r: &Record| (r.q[0] - r.reference.q[0]).hypot(r.q[1] - r.reference.q[1]);
    (records.iter().map(|r| e(r).powi(2) * period).sum(), records.iter().map(e).fold(0.0, f64::max))
}

#[test]
fn reference_is_consistent_at_rest_ends() {
    let start = reference(0.0);
    let end = reference(DURATION);
    assert!(start.q.iter().chain(&start.dq).chain(&start.tau_ff).all(|v| v.abs() < 1e-12));
    assert!((end.q[0] - GOAL[0]).abs() < 1e-12 && (end.q[1] - GOAL[1]).abs() < 1e-12);
    assert!(end.dq.iter().chain(&end.ddq).all(|v| v.abs() < 1e-9));
}

#[test]
fn hsmc_eso_tracks_better_than_the_baselines() {
    let period = 1e-3;
    let mut report = Vec::new();
    for law in [Law::HsmcEso, Law::PdEso, Law::Lqr3d] {
        let mut lp = ClosedLoop::new(PlantConfig::default(), &config(law), period);
        let records = lp.run(DURATION + 4.0, reference);
        let (ise, peak) = position_error(&records, period);
        let last = records.last().unwrap();
        let final_err = (last.q[0] - GOAL[0]).hypot(last.q[1] - GOAL[1]);
        println!(
            "{law:?}: position ISE {ise:.3e} m^2 s, peak error {peak:.4} m, final {final_err:.2e} m"
        );
        report.push((law, ise, peak));
    }
    let hsmc = report[0];
    for other in &report[1..] {
        assert!(hsmc.1 < other.1, "ISE: {hsmc:?} vs {other:?}");
        assert!(hsmc.2 < other.2, "peak: {hsmc:?} vs {other:?}");
    }
}
