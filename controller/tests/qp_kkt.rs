//! The safety filter's answers satisfy the constraints and the optimality (KKT) conditions on
//! random states, with the constraint rows rebuilt here from the physics.

use controller::Estimate;
use controller::config::{BarrierForm, EcbfConfig};
use controller::ecbf::polygon::braking_deceleration;
use controller::ecbf::{BarrierRow, Ecbf};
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

/// The barrier conditions written as `a . tau >= c`, derived independently of the crate with
/// `p'' = f_p + g_p tau` for each tilt and `K_l = l`: for the paper's cone
/// `h = th^2 - px^2 - py^2` and `h'' + l2 h' + l1 h >= 0`; for the polygon, side by side,
/// `h = c - n . p`, `h_b = h - max(0, n . p')^2 / (2 a)` and `h'' + l2 h' + l1 h_b >= 0`.
fn barrier_rows(
    params: &Params,
    est: &Estimate,
    theta_max: f64,
    l: [f64; 2],
    polygon: Option<(usize, f64)>,
) -> Vec<([f64; 3], f64)> {
    let (px, py, wx, wy) = (est.q[2], est.q[3], est.dq[2], est.dq[3]);
    let gx = PlanarModel::at(params, Plane::Yz, px, wx).input_gain()[1];
    let gy = PlanarModel::at(params, Plane::Xz, py, wy).input_gain()[1];
    let (fx, fy) = (est.disturbance[3], est.disturbance[1]);
    let Some((sides, a)) = polygon else {
        let h = theta_max.powi(2) - px * px - py * py;
        let dh = -2.0 * (px * wx + py * wy);
        let ddh0 = -2.0 * (wx * wx + wy * wy + px * fx + py * fy);
        return vec![([-2.0 * px * gx, -2.0 * py * gy, 0.0], -(ddh0 + l[1] * dh + l[0] * h))];
    };
    let c = theta_max * (std::f64::consts::PI / sides as f64).cos();
    (0..sides)
        .map(|k| {
            let angle = 2.0 * std::f64::consts::PI * k as f64 / sides as f64;
            let (nx, ny) = (angle.cos(), angle.sin());
            let v = nx * wx + ny * wy;
            let h_b = c - nx * px - ny * py - v.max(0.0).powi(2) / (2.0 * a);
            // h'' = -(n . f) - (n . G tau), h' = -v.
            ([-nx * gx, -ny * gy, 0.0], nx * fx + ny * fy + l[1] * v - l[0] * h_b)
        })
        .collect()
}

#[test]
fn hard_qp_answers_are_feasible_and_optimal() {
    check(None, BarrierForm::Paper);
}

#[test]
fn relaxed_qp_answers_are_feasible_and_optimal() {
    check(Some(100.0), BarrierForm::Paper);
}

#[test]
fn hard_qp_answers_on_the_polygon_are_feasible_and_optimal() {
    check(None, BarrierForm::Polygon);
}

#[test]
fn relaxed_qp_answers_on_the_polygon_are_feasible_and_optimal() {
    check(Some(100.0), BarrierForm::Polygon);
}

/// Random cases through the filter with relaxation weight `rho` (`None`: hard QP) and the
/// barrier of `form`.
fn check(rho: Option<f64>, form: BarrierForm) {
    let params = Params::default();
    let omega = omega(&params);
    let theta_max = 0.1;
    let config = EcbfConfig { form, ..EcbfConfig::default() };
    let mut rng = Rng(42);
    let (mut nominal, mut cone, mut limits, mut fallback) = (0, 0, 0, 0);
    for case in 0..3000 {
        let tau_max = rng.uniform(0.2, 3.0);
        let torque = TorqueMap::new(&params, tau_max);
        let Ok(ecbf) = Ecbf::new(&params, theta_max, &config, &torque) else {
            // The polygon refuses a torque limit that cannot hold the body at the bound.
            assert!(braking_deceleration(&params, theta_max, &torque).is_err());
            continue;
        };
        let polygon = ecbf.polygon().map(|p| (p.sides(), p.braking()));
        let mut filter = SafetyFilter::new(torque, rho, ecbf.row_count(), 0).unwrap();
        let mut est = Estimate::default();
        est.q[2] = rng.uniform(-0.11, 0.11);
        est.q[3] = rng.uniform(-0.11, 0.11);
        // A third of the polygon's cases near rest, where a small nominal passes its rows.
        let calm = if form == BarrierForm::Polygon && case % 3 == 0 { 0.05 } else { 1.0 };
        est.dq[2] = calm * rng.uniform(-0.8, 0.8);
        est.dq[3] = calm * rng.uniform(-0.8, 0.8);
        for f in &mut est.disturbance {
            *f = calm * rng.uniform(-6.0, 6.0);
        }
        // The polygon's rows leave a nominal tilt acceleration of about l1 c = 0.9 rad/s^2 at
        // rest, 0.04 N m of torque: smaller nominals, so that some pass unchanged.
        let size = if form == BarrierForm::Paper { 2.0 } else { 0.1 };
        let tau_n = [rng.uniform(-size, size), rng.uniform(-size, size), rng.uniform(-1.0, 1.0)];
        let expected = barrier_rows(&params, &est, theta_max, [10.0, 10.0], polygon);
        let barriers = expected.len();
        // Rows as `row . tau <= b`: the barrier's, Omega tau <= tau_max, -Omega tau <= tau_max.
        let mut rows: Vec<[f64; 3]> = expected.iter().map(|(a, _)| a.map(|v| -v)).collect();
        let mut b: Vec<f64> = expected.iter().map(|(_, c)| -c).collect();
        for sign in [1.0, -1.0] {
            for i in 0..3 {
                rows.push([sign * omega[(i, 0)], sign * omega[(i, 1)], sign * omega[(i, 2)]]);
                b.push(tau_max);
            }
        }
        let dot = |r: &[f64; 3], t: &[f64; 3]| r[0] * t[0] + r[1] * t[1] + r[2] * t[2];
        let mut computed = vec![BarrierRow::default(); barriers];
        ecbf.rows(&est, &tau_n, &mut computed);
        for (row, (a, c)) in computed.iter().zip(&expected) {
            let scale = 1.0 + c.abs();
            assert!((row.c - c).abs() < 1e-12 * scale, "case {case}: rhs {} vs {c}", row.c);
            for (x, y) in row.a.iter().zip(a) {
                assert!((x - y).abs() < 1e-12 * (1.0 + y.abs()), "case {case}: {x} vs {y}");
            }
        }
        let out = filter.filter(&tau_n, &computed);
        assert!(out.tau_v.iter().all(|v| v.is_finite()), "case {case}");
        match out.outcome {
            FilterOutcome::Nominal => {
                nominal += 1;
                assert_eq!(out.tau_v, tau_n, "case {case}: the nominal must pass unchanged");
                for (r, bi) in rows.iter().zip(&b) {
                    assert!(dot(r, &tau_n) <= *bi, "case {case}: nominal passed but infeasible");
                }
            }
            FilterOutcome::Solved { violation: d, .. } => {
                let z = filter.multipliers();
                let t = out.tau_v;
                // The relaxed barrier rows read -a . t - d <= -c; stationarity in d:
                // rho d = sum of their multipliers.
                let z_barrier: f64 = z[..barriers].iter().sum();
                match rho {
                    None => assert_eq!(d, 0.0),
                    Some(rho) => {
                        assert!(
                            (rho * d - z_barrier).abs() < 1e-6 * (1.0 + z_barrier),
                            "case {case}"
                        )
                    }
                }
                // Clarabel's tolerances are relative to the problem's size, multipliers included.
                let z_sum: f64 = z.iter().sum();
                let scale = 1.0 + tau_n.iter().map(|v| v.abs()).fold(0.0, f64::max) + z_sum;
                for (i, (r, bi)) in rows.iter().zip(&b).enumerate() {
                    let slack = bi - dot(r, &t) + if i < barriers { d } else { 0.0 };
                    let row_scale = 1.0 + bi.abs() + r.iter().map(|v| v.abs()).sum::<f64>();
                    assert!(slack >= -1e-7 * row_scale, "case {case} row {i}: violated by {slack}");
                    assert!(z[i] >= -1e-9, "case {case} row {i}: multiplier {}", z[i]);
                    assert!(
                        (z[i] * slack).abs() < 1e-7 * row_scale * scale,
                        "case {case} row {i}: complementarity {} * {slack}, status {:?}",
                        z[i],
                        out.outcome
                    );
                }
                // Stationarity of 1/2 |t - tau_n|^2 + z . (rows t - b).
                for j in 0..3 {
                    let grad =
                        t[j] - tau_n[j] + (0..rows.len()).map(|i| z[i] * rows[i][j]).sum::<f64>();
                    assert!(grad.abs() < 1e-6 * scale, "case {case}: stationarity {grad}");
                }
                if z[..barriers].iter().any(|&zi| zi > 1e-6) {
                    cone += 1;
                }
                if z[barriers..].iter().any(|&zi| zi > 1e-6) {
                    limits += 1;
                }
            }
            FilterOutcome::Fallback { .. } => {
                assert!(rho.is_none(), "case {case}: the relaxed QP is always feasible");
                fallback += 1;
                assert_eq!(out.tau_v, tau_n);
                match polygon {
                    None => {
                        // Certify infeasibility: the largest a . tau over the torque box, with
                        // w = Omega tau, is tau_max |Omega^-T a|_1; it must fall short of c.
                        let (a, c) = expected[0];
                        let oi = omega.try_inverse().unwrap();
                        let best: f64 = (0..3)
                            .map(|i| (0..3).map(|j| a[j] * oi[(j, i)]).sum::<f64>().abs())
                            .sum::<f64>()
                            * tau_max;
                        let tol = 1e-6 * (1.0 + c.abs());
                        assert!(best < c + tol, "case {case}: fallback but feasible");
                    }
                    Some((sides, a)) => assert!(
                        !proven_feasible(&params, &est, theta_max, sides, a, &torque),
                        "case {case}: fallback where the polygon's proof says feasible"
                    ),
                }
            }
        }
    }
    println!(
        "nominal {nominal}, cone active {cone}, torque limit active {limits}, fallback {fallback}"
    );
    // The polygon's rows bind before the torque limit in most cases.
    let limit_cases = if form == BarrierForm::Paper { 100 } else { 20 };
    assert!(nominal > 100 && cone > 100 && limits > limit_cases);
    if rho.is_none() && form == BarrierForm::Paper {
        assert!(fallback > 10, "the cone's hard QP is infeasible in some cases");
    }
}

/// The conditions under which `controller::ecbf::polygon` proves the hard QP feasible (with
/// `K_l = [10, 10]` and no robust margin), checked from the state: `|phi'| <= sqrt(2 a c)` and
/// `l1 |phi| + l2 |phi'| + |f| <= g_min u_in`.
fn proven_feasible(
    params: &Params,
    est: &Estimate,
    theta_max: f64,
    sides: usize,
    a: f64,
    torque: &TorqueMap,
) -> bool {
    let (px, py, wx, wy) = (est.q[2], est.q[3], est.dq[2], est.dq[3]);
    let gx = PlanarModel::at(params, Plane::Yz, px, wx).input_gain()[1].abs();
    let gy = PlanarModel::at(params, Plane::Xz, py, wy).input_gain()[1].abs();
    let c = theta_max * (std::f64::consts::PI / sides as f64).cos();
    let rate = wx.hypot(wy);
    let f = est.disturbance[3].hypot(est.disturbance[1]);
    let u_in = controller::ecbf::polygon::tilt_torque_radius(torque);
    rate <= (2.0 * a * c).sqrt() && 10.0 * px.hypot(py) + 10.0 * rate + f <= gx.min(gy) * u_in
}
