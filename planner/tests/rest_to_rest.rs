//! Scenario 1 (rest to rest, Algorithm 1): constraints, boundary conditions, flatness,
//! consistency with the planar dynamics, and the optimality certificate.

mod common;

use common::{PERIOD, assert_constraints, plan, scenario};
use model::Params;
use model::flat::FlatMaps;
use model::planar::{PlanarModel, Plane};
use nalgebra::Vector2;
use planner::flat_chain::PlaneConsts;
use planner::lp::{Axes, AxisBoundary, Mode, Outcome, Problem};
use planner::{Plan, PlannerConfig};
use std::sync::OnceLock;

fn scenario1() -> &'static (PlannerConfig, Plan) {
    static PLAN: OnceLock<(PlannerConfig, Plan)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let config = scenario("rest_to_rest.toml");
        let plan = plan(&config);
        (config, plan)
    })
}

#[test]
fn scenario_file_is_the_papers_problem() {
    let (config, _) = scenario1();
    assert_eq!((config.start, config.goal), ([0.0, 0.0], [5.0, 5.0]));
    assert_eq!((config.samples, config.phi_max, config.v_max), (500, 0.1, 0.3));
}

#[test]
fn dense_reference_meets_every_constraint() {
    let (config, plan) = scenario1();
    let samples = plan.trajectory.dense(PERIOD);
    assert_eq!(samples.len(), plan.samples());
    assert_constraints(config, &samples);
    // The limits are active: a time-optimal move reaches both the tilt and the speed bound.
    let peak = |f: fn(&planner::TrajectorySample) -> f64| {
        samples.iter().map(|s| f(s).abs()).fold(0.0, f64::max)
    };
    assert!(peak(|s| s.vx) > 0.99 * config.v_max && peak(|s| s.vy) > 0.99 * config.v_max);
    assert!(peak(|s| s.phi_y) > 0.9 * config.phi_max && peak(|s| s.phi_x) > 0.9 * config.phi_max);
}

#[test]
fn boundary_conditions_rest_at_start_and_goal() {
    let (config, plan) = scenario1();
    let t_end = plan.duration_s;
    for (t, pos) in [(0.0, config.start), (t_end, config.goal), (t_end + 5.0, config.goal)] {
        let s = plan.trajectory.sample(t);
        assert!((s.x - pos[0]).abs() < 1e-7 && (s.y - pos[1]).abs() < 1e-7, "{s:?}");
        for v in [s.vx, s.vy, s.phi_x, s.phi_y, s.dphi_x, s.dphi_y] {
            assert!(v.abs() < 1e-7, "not at rest at t = {t}: {s:?}");
        }
    }
    // Holding after the end: no torque, no acceleration.
    let after = plan.trajectory.sample(t_end + 1.0);
    assert_eq!((after.ax, after.tau_x, after.tau_y), (0.0, 0.0, 0.0));
}

/// The flat relation S1 x'' + S2 phi'' = g l m_a phi (Eq. 84) holds on the reference, the flat
/// output recovered from (x, phi) maps back to (x, phi) (Eq. 87, 90, 91), and every derivative
/// matches a finite difference of the quantity it derives.
#[test]
fn flat_maps_invert_and_derivatives_are_consistent() {
    let (_, plan) = scenario1();
    let p = Params::default();
    let maps = [FlatMaps::new(&p, Plane::Xz), FlatMaps::new(&p, Plane::Yz)];
    let step = plan.certificate.step_s;
    let delta = 1e-5;
    for k in (0..plan.certificate.segments).step_by(7) {
        let t = (k as f64 + 0.37) * step;
        let s = plan.trajectory.sample(t);
        let axes = [
            (maps[0], s.x, s.vx, s.ax, s.phi_y, s.ddphi_y),
            (maps[1], s.y, s.vy, s.ay, s.phi_x, s.ddphi_x),
        ];
        for (m, pos, _, acc, phi, ddphi) in axes {
            let sign = FlatMaps::tilt_sign(m.plane);
            let lhs = m.s1 * acc + m.s2 * sign * ddphi;
            let rhs = m.mgl * sign * phi;
            assert!((lhs - rhs).abs() < 1e-8 * (1.0 + rhs.abs()), "Eq. 84 at t = {t}");
            let f = m.flat_output(pos, phi);
            let f2 = m.mgl * sign * phi;
            assert!((m.position(f, f2) - pos).abs() < 1e-12);
            assert!((sign * m.flat_tilt(f2) - phi).abs() < 1e-15);
        }
        let (a, b) = (plan.trajectory.sample(t - delta), plan.trajectory.sample(t + delta));
        let d = |u: f64, v: f64| (v - u) / (2.0 * delta);
        let pairs = [
            (d(a.x, b.x), s.vx),
            (d(a.y, b.y), s.vy),
            (d(a.vx, b.vx), s.ax),
            (d(a.vy, b.vy), s.ay),
            (d(a.phi_x, b.phi_x), s.dphi_x),
            (d(a.phi_y, b.phi_y), s.dphi_y),
            (d(a.dphi_x, b.dphi_x), s.ddphi_x),
            (d(a.dphi_y, b.dphi_y), s.ddphi_y),
        ];
        for (i, (num, exact)) in pairs.iter().enumerate() {
            assert!((num - exact).abs() < 1e-5 * (1.0 + exact.abs()), "pair {i} at t = {t}");
        }
    }
}

/// Feeding the reference's feedforward torque into the nonlinear planar model (Eq. 17, 19)
/// reproduces the reference's accelerations up to the small-angle approximation behind Eq. 84.
///
/// The torque solves the plane's second row exactly. Adding `r_b` times the first row to the
/// second eliminates the torque; the flat model (Eq. 84) differs from that exact combination by
/// `e = l m_a (cos phi - 1)(x'' + r_b psi'') - r_b l m_a psi'^2 sin psi - g l m_a (sin psi - psi)`
/// (psi the flat tilt), so the first row is off by `e / r_b` and the accelerations by
/// `M^-1 [e / r_b, 0]`. The test bounds each sample's error by that, plus rounding.
#[test]
fn feedforward_torque_reproduces_the_planar_dynamics() {
    let (_, plan) = scenario1();
    let p = Params::default();
    let samples = plan.trajectory.dense(PERIOD);
    let mut worst: f64 = 0.0;
    for s in &samples {
        for (plane, phi, dphi, tau, acc, ddphi) in [
            (Plane::Xz, s.phi_y, s.dphi_y, s.tau_y, s.ax, s.ddphi_y),
            (Plane::Yz, s.phi_x, s.dphi_x, s.tau_x, s.ay, s.ddphi_x),
        ] {
            let m = PlanarModel::at(&p, plane, phi, dphi);
            let minv = m.m.try_inverse().unwrap();
            let qdd = minv * (m.j * tau - m.n);
            let sign = FlatMaps::tilt_sign(plane);
            let (psi, dpsi, ddpsi) = (sign * phi, sign * dphi, sign * ddphi);
            let lma = p.l * p.m_a;
            let e = lma * (1.0 - psi.cos()) * (acc + p.r_b * ddpsi).abs()
                + p.r_b * lma * dpsi * dpsi * psi.sin().abs()
                + p.g * lma * (psi.sin() - psi).abs();
            let want = Vector2::new(acc, ddphi);
            for i in 0..2 {
                let bound = minv[(i, 0)].abs() * e / p.r_b + 1e-9 * (1.0 + want[i].abs());
                let err = (qdd[i] - want[i]).abs();
                assert!(
                    err <= bound,
                    "{plane:?} q''[{i}] at t = {}: {} vs {}",
                    s.t,
                    qdd[i],
                    want[i]
                );
                worst = worst.max(err / (1.0 + want[i].abs()));
            }
        }
    }
    // The bound is not vacuous: the approximation error stays below 10 % even in the sharp
    // start, where tilt reaches 0.09 rad within 0.18 s (about 6 % there).
    assert!(worst < 0.1, "worst relative error {worst}");
    eprintln!("scenario 1: worst small-angle acceleration error {:.2} %", 100.0 * worst);
}

/// Scenario 1's program on `segments` steps from its start to `goal`, both at rest.
fn rest_to_rest_problem(config: &PlannerConfig, segments: usize, goal: [f64; 2]) -> Problem {
    let p = Params::default();
    let free = config.free_bounds();
    let rest = |pos: [f64; 2]| pos.map(|v| AxisBoundary { pos: v, vel: 0.0 });
    Problem {
        planes: [PlaneConsts::new(&p, Plane::Xz), PlaneConsts::new(&p, Plane::Yz)],
        segments,
        start: rest(config.start),
        end: rest(goal),
        phi_max: config.phi_max,
        v_max: config.v_max,
        bounds: [[free.x_min, free.x_max], [free.y_min, free.y_max]],
        halfplanes: vec![],
    }
}

/// The planner solves a diagonal move's y axis by translating and reflecting the x axis's
/// solution, and a resting axis not at all; each must equal what its own smoothing solve gives,
/// and a derived trajectory that would leave the map must be refused.
#[test]
fn derived_axes_equal_their_own_solves() {
    let (config, plan) = scenario1();
    // A little slower than T*: feasible on the coarser grid of 200 steps too.
    let horizon = 1.01 * plan.duration_s;
    let smooth =
        |problem: &Problem, a: usize| match problem.solve(horizon, Mode::Smooth, Axes::One(a)) {
            Ok(Outcome::Solved { axes, .. }) => axes[a].clone().unwrap(),
            other => panic!("axis {a}: {other:?}"),
        };
    // Diagonal, mirrored diagonal (the map widened to hold it) and a move along x only.
    let mut mirrored = rest_to_rest_problem(config, 200, [5.0, -5.0]);
    mirrored.bounds[1] = [-5.5, 0.5];
    for problem in [
        rest_to_rest_problem(config, 200, [5.0, 5.0]),
        mirrored,
        rest_to_rest_problem(config, 200, [5.0, 0.0]),
    ] {
        assert!(problem.derivable(1) && !problem.derivable(0));
        let x = smooth(&problem, 0);
        let derived = problem.derived_axis(1, &[Some(x), None], horizon).expect("inside the map");
        let own = smooth(&problem, 1);
        for (d, o) in derived.knots.iter().flatten().zip(own.knots.iter().flatten()) {
            assert!((d - o).abs() < 1e-6 * (1.0 + o.abs()), "{d} vs {o}");
        }
        for (d, o) in derived.snap.iter().zip(&own.snap) {
            assert!((d - o).abs() < 1e-5 * (1.0 + o.abs()), "snap {d} vs {o}");
        }
    }
    // The mirrored diagonal inside scenario 1's map: the derived y axis would leave it.
    let outside = rest_to_rest_problem(config, 200, [5.0, -5.0]);
    let x = smooth(&outside, 0);
    assert!(outside.derived_axis(1, &[Some(x), None], horizon).is_none());
    // Scenario 1's certificate counts one margin, one smoothing and one certificate solve.
    assert_eq!(plan.certificate.solves, 3);
}

/// A map edge inside the non-minimum-phase dip: the solve without map rows leaves the map, and
/// the one with them (and the position chain they need) keeps every knot inside.
#[test]
fn map_rows_keep_the_dip_inside_a_tight_map() {
    let (config, plan) = scenario1();
    let horizon = 1.2 * plan.duration_s;
    let knot_positions =
        |problem: &Problem| match problem.solve(horizon, Mode::Smooth, Axes::One(0)) {
            Ok(Outcome::Solved { axes, .. }) => {
                let k = PlaneConsts::new(&Params::default(), Plane::Xz);
                axes[0]
                    .as_ref()
                    .unwrap()
                    .knots
                    .iter()
                    .map(|z| z[0] - k.c * z[2])
                    .collect::<Vec<_>>()
            }
            other => panic!("{other:?}"),
        };
    let mut problem = rest_to_rest_problem(config, 200, [5.0, 5.0]);
    let loose = knot_positions(&problem);
    let dip = -loose.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(dip > 1e-3, "the start dips back by {dip} m");
    problem.bounds[0] = [-dip / 2.0, 5.0 + dip / 2.0];
    let tight = knot_positions(&problem);
    let [lo, hi] = problem.bounds[0];
    assert!(
        tight.iter().all(|p| (lo - 1e-7..=hi + 1e-7).contains(p)),
        "{:?}",
        tight.iter().copied().fold(f64::INFINITY, f64::min)
    );
    assert!((tight[0] - 0.0).abs() < 1e-7 && (tight[200] - 5.0).abs() < 1e-7);
}

/// The same problem rebuilt from the public LP API: solvable at T*, certified infeasible by
/// clarabel at T* (1 - 0.1 %) and below.
#[test]
fn optimality_certificate_holds_independently() {
    let (config, plan) = scenario1();
    let cert = &plan.certificate;
    assert_eq!(cert.tolerance, 1e-3);
    assert_eq!(cert.infeasible.status, "PrimalInfeasible");
    assert!(((cert.infeasible.horizon_s / cert.horizon_s) - (1.0 - 1e-3)).abs() < 1e-12);
    assert_eq!(cert.horizon_s, plan.duration_s);
    assert!((plan.trajectory.duration() - plan.duration_s).abs() < 1e-9);
    let problem = rest_to_rest_problem(config, cert.segments, config.goal);
    let solve = |t: f64| problem.solve(t, Mode::Feasibility, Axes::Both).unwrap();
    assert!(matches!(solve(cert.horizon_s), Outcome::Solved { .. }));
    for factor in [1.0 - 1e-3, 1.0 - 2e-3, 0.95] {
        assert_eq!(solve(cert.horizon_s * factor), Outcome::Infeasible, "factor {factor}");
    }
}

/// The paper reports arrival in 16.5 s. With |v| <= 0.3 m/s per axis the 5 m per axis alone take
/// 5 / 0.3 = 16.67 s, so 16.5 s cannot meet the paper's own constraints; our certified optimum
/// lies above that bound by the time needed to accelerate and brake within |phi| <= 0.1 rad.
#[test]
fn arrival_time_versus_the_paper() {
    let (config, plan) = scenario1();
    let speed_bound = 5.0 / config.v_max;
    assert!(speed_bound > 16.5);
    assert!(plan.duration_s > speed_bound, "T* = {}", plan.duration_s);
    // Accelerating to v_max takes at least v_max / (g_eff phi_max) twice, and the tilt has to be
    // built up first (non-minimum phase), so the overhead is a fraction of a second to a second.
    let g_eff = PlaneConsts::new(&Params::default(), Plane::Xz).g_eff;
    let overhead = plan.duration_s - speed_bound;
    assert!(overhead > config.v_max / (g_eff * config.phi_max), "overhead {overhead}");
    assert!(overhead < 1.5, "overhead {overhead}");
    eprintln!("scenario 1: T* = {:.4} s (paper: 16.5 s)", plan.duration_s);
}

#[test]
fn algorithm1_raises_n_until_the_step_meets_the_sample_time() {
    let mut config = scenario("rest_to_rest.toml");
    config.samples = 100;
    config.sample_time = 0.05;
    let plan = plan(&config);
    let cert = &plan.certificate;
    assert!(cert.step_s <= 0.05, "step {}", cert.step_s);
    assert!(cert.segments > 100, "N = {}", cert.segments);
    assert_constraints(&config, &plan.trajectory.dense(0.01));
}
