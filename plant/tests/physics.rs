//! Physics invariants of the integrated plant: energy conservation, work-energy balance,
//! refusal of non-finite torques, push response and determinism of the noise.

use model::Params;
use model::eom::State;
use nalgebra::{Vector3, Vector5};
use plant::{NoiseConfig, Plant, PlantConfig, PlantError, Push};

fn tilted_moving() -> PlantConfig {
    PlantConfig {
        initial_q: [0.2, -0.1, 0.08, -0.05, 0.3],
        initial_dq: [0.3, -0.2, 0.1, 0.15, 0.4],
        ..PlantConfig::default()
    }
}

/// Worst relative energy drift over 10 s without torque, and the largest tilt reached.
fn energy_drift(config: PlantConfig, substeps: u32) -> (f64, f64) {
    let config = PlantConfig { substeps, ..config };
    let mut plant = Plant::new(&Params::default(), config, 1e-3).unwrap();
    let e0 = plant.energy();
    let (mut worst, mut max_tilt) = (0.0f64, 0.0f64);
    for _ in 0..10_000 {
        plant.step(&[0.0; 3]).unwrap();
        worst = worst.max(((plant.energy() - e0) / e0).abs());
        max_tilt = max_tilt.max(plant.state().q[2].abs()).max(plant.state().q[3].abs());
    }
    (worst, max_tilt)
}

#[test]
fn energy_is_conserved_without_torque_or_friction() {
    // Tilted in roll, moving in x, y, roll and yaw: the unactuated robot falls and spins through
    // the floor (there is no floor contact in the model), coupling every coordinate.
    let start = PlantConfig {
        initial_q: [0.2, -0.1, 0.08, 0.0, 0.0],
        initial_dq: [0.3, -0.2, 0.1, 0.0, 0.4],
        ..PlantConfig::default()
    };
    let (drift, max_tilt) = energy_drift(start, 1);
    assert!(max_tilt > 1.0, "the body should have fallen: max tilt {max_tilt}");
    assert!(drift < 1e-7, "relative energy drift {drift:e} at h = 1 ms");
}

#[test]
fn energy_drift_is_rk4_truncation_only() {
    // A start that passes close to the Euler-angle singularity (phi_y -> 87 deg, |q'| ~ 150)
    // drifts more at 1 ms, but the drift falls as h^4: the model itself conserves energy.
    let (h1, _) = energy_drift(tilted_moving(), 1);
    let (h2, _) = energy_drift(tilted_moving(), 2);
    let ratio = h1 / h2;
    assert!((12.0..20.0).contains(&ratio), "halving h cut the drift by {ratio}, not ~16");
}

#[test]
fn energy_gained_equals_the_work_of_the_wheel_torques() {
    let params = Params::default();
    let mut plant = Plant::new(&params, tilted_moving(), 1e-3).unwrap();
    let tau = Vector3::new(0.4, -0.25, 0.1);
    let e0 = plant.energy();
    // Power tau . xi' = tau^T J(q) q', integrated with Simpson's rule on the step grid.
    let power = |s: &State, plant: &Plant| {
        let j = plant.dynamics().terms(s).j;
        tau.dot(&(j * s.dq))
    };
    let mut work = 0.0;
    let h = 1e-3;
    let mut p_prev = power(plant.state(), &plant);
    for _ in 0..500 {
        // Simpson over [t, t + h] with the midpoint from two half steps of a twin plant would
        // double the cost; the trapezoid on a 1 ms grid is O(h^2) ~ 1e-7 relative here.
        plant.step_wheel_torques(&tau).unwrap();
        let p = power(plant.state(), &plant);
        work += 0.5 * (p_prev + p) * h;
        p_prev = p;
    }
    let gained = plant.energy() - e0;
    assert!(gained.abs() > 0.1, "torques should change the energy noticeably: {gained}");
    assert!((gained - work).abs() < 1e-5 * gained.abs().max(1.0), "gained {gained} vs work {work}");
}

#[test]
fn non_finite_torques_are_refused_and_the_state_kept() {
    let mut plant = Plant::new(&Params::default(), tilted_moving(), 1e-3).unwrap();
    let before = *plant.state();
    for bad in [[f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0], [0.0, 0.0, f64::NEG_INFINITY]] {
        assert!(matches!(plant.step(&bad), Err(PlantError::NonFiniteTorque(..))));
    }
    assert_eq!(*plant.state(), before);
    assert_eq!(plant.step_count(), 0);
}

#[test]
fn a_push_towards_plus_x_leans_the_body_towards_plus_x() {
    let config = PlantConfig {
        pushes: vec![Push { force: [20.0, 0.0, 0.0], height: 0.5, start: 0.0, duration: 0.05 }],
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&Params::default(), config, 1e-3).unwrap();
    for _ in 0..50 {
        plant.step(&[0.0; 3]).unwrap();
    }
    let s = plant.state();
    assert!(s.dq[3] > 0.1, "pitch rate {}", s.dq[3]);
    assert!(s.q[2].abs() < 1e-12 && s.q[1].abs() < 1e-12, "push in x must not move y/roll");
    // The push did work F . v_point: energy rose.
    assert!(
        plant.energy()
            > Plant::new(&Params::default(), PlantConfig::default(), 1e-3).unwrap().energy()
    );
}

#[test]
fn friction_dissipates_the_work_of_its_forces() {
    // Rolling and spinning upright without torque. Viscous friction's generalised force is
    // `-c_ball [x', y', 0, 0, 0] - c_body Jw^T Jw q'`, so the energy falls at the rate
    // `c_ball (x'^2 + y'^2) + c_body |w_body|^2` (w_body = Jw q'), integrated here with the
    // trapezoid rule on the 1 ms grid (O(h^2), about 1e-7 relative). The same start without
    // friction keeps its energy, so a plant that ignored either coefficient would fail.
    let friction = plant::Friction { ball: 0.5, body: 0.05 };
    let start = PlantConfig {
        initial_q: [0.0; 5],
        initial_dq: [0.5, 0.3, 0.0, 0.0, 1.0],
        ..PlantConfig::default()
    };
    let h = 1e-3;
    let params = Params::default();
    let mut free = Plant::new(&params, start.clone(), h).unwrap();
    let mut damped = Plant::new(&params, PlantConfig { friction, ..start }, h).unwrap();
    let power = |plant: &Plant| {
        let s = plant.state();
        let w_body = plant.dynamics().body_jacobians(&s.q).angular * s.dq;
        [friction.ball * (s.dq[0].powi(2) + s.dq[1].powi(2)), friction.body * w_body.norm_squared()]
    };
    let e0 = damped.energy();
    assert_eq!(free.energy(), e0, "same start");
    let (mut dissipated, mut p_prev) = ([0.0; 2], power(&damped));
    let mut e = e0;
    for _ in 0..1000 {
        free.step(&[0.0; 3]).unwrap();
        damped.step(&[0.0; 3]).unwrap();
        let p = power(&damped);
        for i in 0..2 {
            dissipated[i] += 0.5 * (p_prev[i] + p[i]) * h;
        }
        p_prev = p;
        let next = damped.energy();
        assert!(next <= e + 1e-12, "energy rose under friction: {e} -> {next}");
        e = next;
    }
    let drift = (free.energy() - e0).abs();
    assert!(drift < 1e-9 * e0, "without friction the energy stays: drift {drift:e} of {e0}");
    let [ball, body] = dissipated;
    let expected = ball + body;
    let tolerance = 1e-5 * expected;
    let lost = e0 - damped.energy();
    // Each coefficient's share is far above the tolerance: dropping either one fails.
    assert!(ball.min(body) > 1000.0 * tolerance, "shares {ball} J (ball), {body} J (body)");
    assert!(
        (lost - expected).abs() < tolerance,
        "energy lost {lost} J, friction's work {expected} J (ball {ball}, body {body})"
    );
}

#[test]
fn substeps_converge_to_the_same_trajectory() {
    let run = |substeps| {
        let config = PlantConfig { substeps, ..tilted_moving() };
        let mut plant = Plant::new(&Params::default(), config, 4e-3).unwrap();
        for _ in 0..100 {
            plant.step(&[0.1, 0.2, 0.0]).unwrap();
        }
        *plant.state()
    };
    let (coarse, fine, finer) = (run(1), run(4), run(8));
    let e1 = (coarse.q - finer.q).norm();
    let e4 = (fine.q - finer.q).norm();
    assert!(e4 < e1 / 50.0, "RK4 must converge at 4th order: {e1:e} vs {e4:e}");
}

#[test]
fn noise_is_seeded_and_quantisation_applies() {
    let config = PlantConfig {
        noise: Some(NoiseConfig { std_dev: [1e-3, 1e-3, 1e-4, 1e-4, 1e-4], seed: 7 }),
        quantization: [0.0, 0.0, 0.0, 0.0, 1e-3],
        ..PlantConfig::default()
    };
    let readings = |cfg: PlantConfig| {
        let mut plant = Plant::new(&Params::default(), cfg, 1e-3).unwrap();
        (0..100).map(|_| plant.measurement()).collect::<Vec<_>>()
    };
    let (a, b) = (readings(config.clone()), readings(config.clone()));
    assert_eq!(a, b, "same seed, same readings");
    assert!(a.iter().any(|y| y[0] != 0.0), "noise must be present");
    assert!(a.iter().all(|y| (y[4] / 1e-3 - (y[4] / 1e-3).round()).abs() < 1e-9));
    let other = readings(PlantConfig {
        noise: Some(NoiseConfig { seed: 8, ..config.noise.clone().unwrap() }),
        ..config
    });
    assert_ne!(a, other);
}

#[test]
fn bad_configuration_names_the_field() {
    let cases = [
        (PlantConfig { substeps: 0, ..PlantConfig::default() }, "substeps"),
        (
            PlantConfig { initial_q: [0.0, 0.0, 2.0, 0.0, 0.0], ..PlantConfig::default() },
            "initial_q",
        ),
        (
            PlantConfig {
                pushes: vec![Push {
                    force: [1.0, 0.0, 0.0],
                    height: 0.3,
                    start: 1.0,
                    duration: 0.0,
                }],
                ..PlantConfig::default()
            },
            "pushes[0].duration",
        ),
        (
            PlantConfig {
                friction: plant::Friction { ball: 0.1, body: -1.0 },
                ..PlantConfig::default()
            },
            "plant.friction.body = -1 must be finite and >= 0",
        ),
    ];
    for (config, field) in cases {
        let err = Plant::new(&Params::default(), config, 1e-3).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    let _ = Vector5::<f64>::zeros();
}
