//! The safety filter's answers satisfy the constraints and the optimality (KKT) conditions on
//! random states, with the constraint rows rebuilt here from the physics.

use controller::Estimate;
use controller::config::EcbfConfig;
use controller::ecbf::Ecbf;
use controller::qp::{FilterOutcome, SafetyFilter};
use controller::torque::TorqueMap;
use model::Params;
use model::omega::omega;
use model::planar::{PlanarModel, Plane};

/// SplitMix64, so the test needs no RNG crate and is reproducible.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `h'' + l2 h' + l1 h >= 0` written as `a . tau >= c`, derived independently of the crate:
/// `h = th^2 - px^2 - py^2`, `p'' = f_p + g_p tau` for each tilt.
fn barrier_row(params: &Params, est: &Estimate, theta_max: f64, l: [f64; 2]) -> ([f64; 3], f64) {
    let (px, py, wx, wy) = (est.q[2], est.q[3], est.dq[2], est.dq[3]);
    let gx = PlanarModel::at(params, Plane::Yz, px, wx).input_gain()[1];
    let gy = PlanarModel::at(params, Plane::Xz, py, wy).input_gain()[1];
    let (fx, fy) = (est.disturbance[3], est.disturbance[1]);
    let h = theta_max.powi(2) - px * px - py * py;
    let dh = -2.0 * (px * wx + py * wy);
    let ddh0 = -2.0 * (wx * wx + wy * wy + px * fx + py * fy);
    ([-2.0 * px * gx, -2.0 * py * gy, 0.0], -(ddh0 + l[1] * dh + l[0] * h))
}

#[test]
fn hard_qp_answers_are_feasible_and_optimal() {
    check(None);
}

#[test]
fn relaxed_qp_answers_are_feasible_and_optimal() {
    check(Some(100.0));
}

/// Random cases through the filter with relaxation weight `rho` (`None`: hard QP).
fn check(rho: Option<f64>) {
    let params = Params::default();
    let omega = omega(&params);
    let theta_max = 0.1;
    let ecbf = Ecbf::new(&params, theta_max, &EcbfConfig::default()).unwrap();
    let mut rng = Rng(42);
    let (mut nominal, mut cone, mut limits, mut fallback) = (0, 0, 0, 0);
    for case in 0..3000 {
        let tau_max = rng.uniform(0.2, 3.0);
        let filter = SafetyFilter::new(TorqueMap::new(&params, tau_max), rho).unwrap();
        let mut est = Estimate::default();
        est.q[2] = rng.uniform(-0.11, 0.11);
        est.q[3] = rng.uniform(-0.11, 0.11);
        est.dq[2] = rng.uniform(-0.8, 0.8);
        est.dq[3] = rng.uniform(-0.8, 0.8);
        for f in &mut est.disturbance {
            *f = rng.uniform(-6.0, 6.0);
        }
        let tau_n = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0)];
        let (a, c) = barrier_row(&params, &est, theta_max, [10.0, 10.0]);
        // Rows as `row . tau <= b`: ECBF, Omega tau <= tau_max, -Omega tau <= tau_max.
        let mut rows = vec![[-a[0], -a[1], -a[2]]];
        let mut b = vec![-c];
        for sign in [1.0, -1.0] {
            for i in 0..3 {
                rows.push([sign * omega[(i, 0)], sign * omega[(i, 1)], sign * omega[(i, 2)]]);
                b.push(tau_max);
            }
        }
        let dot = |r: &[f64; 3], t: &[f64; 3]| r[0] * t[0] + r[1] * t[1] + r[2] * t[2];
        let out = filter.filter(&tau_n, &ecbf.row(&est, &tau_n));
        assert!(out.tau_v.iter().all(|v| v.is_finite()), "case {case}");
        match out.outcome {
            FilterOutcome::Nominal => {
                nominal += 1;
                assert_eq!(out.tau_v, tau_n, "case {case}: the nominal must pass unchanged");
                for (r, bi) in rows.iter().zip(&b) {
                    assert!(dot(r, &tau_n) <= *bi, "case {case}: nominal passed but infeasible");
                }
            }
            FilterOutcome::Solved { multipliers: z, violation: d, .. } => {
                let t = out.tau_v;
                // The relaxed row 0 reads -a . t - d <= -c; stationarity in d: rho d = z_0.
                match rho {
                    None => assert_eq!(d, 0.0),
                    Some(rho) => {
                        assert!((rho * d - z[0]).abs() < 1e-6 * (1.0 + z[0]), "case {case}")
                    }
                }
                let scale = 1.0 + tau_n.iter().map(|v| v.abs()).fold(0.0, f64::max);
                for (i, (r, bi)) in rows.iter().zip(&b).enumerate() {
                    let slack = bi - dot(r, &t) + if i == 0 { d } else { 0.0 };
                    let row_scale = 1.0 + bi.abs() + r.iter().map(|v| v.abs()).sum::<f64>();
                    assert!(slack >= -1e-7 * row_scale, "case {case} row {i}: violated by {slack}");
                    assert!(z[i] >= -1e-9, "case {case} row {i}: multiplier {}", z[i]);
                    assert!(
                        (z[i] * slack).abs() < 1e-7 * row_scale * scale,
                        "case {case} row {i}: complementarity"
                    );
                }
                // Stationarity of 1/2 |t - tau_n|^2 + z . (rows t - b).
                for j in 0..3 {
                    let grad = t[j] - tau_n[j] + (0..7).map(|i| z[i] * rows[i][j]).sum::<f64>();
                    assert!(grad.abs() < 1e-6 * scale, "case {case}: stationarity {grad}");
                }
                if z[0] > 1e-6 {
                    cone += 1;
                }
                if z[1..].iter().any(|&zi| zi > 1e-6) {
                    limits += 1;
                }
            }
            FilterOutcome::Fallback { .. } => {
                assert!(rho.is_none(), "case {case}: the relaxed QP is always feasible");
                fallback += 1;
                // Certify infeasibility: the largest a . tau over the torque box, with
                // w = Omega tau, is tau_max |Omega^-T a|_1; it must fall short of c.
                let oi = omega.try_inverse().unwrap();
                let best: f64 = (0..3)
                    .map(|i| (0..3).map(|j| a[j] * oi[(j, i)]).sum::<f64>().abs())
                    .sum::<f64>()
                    * tau_max;
                assert!(best < c + 1e-6 * (1.0 + c.abs()), "case {case}: fallback but feasible");
                assert_eq!(out.tau_v, tau_n);
            }
        }
    }
    println!(
        "nominal {nominal}, cone active {cone}, torque limit active {limits}, fallback {fallback}"
    );
    assert!(nominal > 100 && cone > 100 && limits > 100);
    assert!(fallback > 10 || rho.is_some());
}
