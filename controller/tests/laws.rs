//! The laws against the linearised planar model, the paper's LQR gain, the yaw law's bumpless
//! start, the configuration table, and the refusal of non-finite input.

use controller::config::{HsmcGains, PdGains};
use controller::hsmc::Hsmc;
use controller::lqr3d::Lqr3d;
use controller::pd::PdEso;
use controller::upright::{gain_row, poles};
use controller::{ControlError, Controller, ControllerConfig, Estimate, Law, Reference, flags};
use model::Params;
use model::planar::Plane;

#[test]
fn pd_law_stabilises_both_planes_and_the_printed_sign_does_not() {
    let params = Params::default();
    let pd = PdEso::new(&PdGains::default());
    for plane in [Plane::Xz, Plane::Yz] {
        let k = gain_row(&params, plane, |e| pd.plane_torque(plane, e));
        let ours = poles(&params, plane, &k);
        let printed = poles(&params, plane, &(-k));
        println!("{plane:?}: poles {ours:.3?}; with the printed sign {printed:.3?}");
        assert!(ours.iter().all(|p| p.0 < -0.5), "{plane:?}: {ours:?}");
        assert!(printed.iter().any(|p| p.0 > 1.0), "{plane:?}: {printed:?}");
    }
}

#[test]
fn hsmc_closed_loop_has_the_reaching_pole_and_the_sliding_poles() {
    // With eta = 0, perfect estimation and the linear model, s' = -k s exactly and on s = 0
    // the errors follow (kb + ka r) s^3 + (kb k2 + ka k1 r) s^2 + ka c s + ka k1 c with
    // x'' = c phi + r phi'' (c = 7.58, r = -0.546): roots -6.219, -0.536 +- 0.995i.
    let params = Params::default();
    let gains = HsmcGains { eta: 0.0, k: 2.5, ..HsmcGains::default() };
    let hsmc = Hsmc::new(&params, &gains).unwrap();
    let expected = [(-6.219, 0.0), (-2.5, 0.0), (-0.536, -0.995), (-0.536, 0.995)];
    for plane in [Plane::Xz, Plane::Yz] {
        let k = gain_row(&params, plane, |e| hsmc.plane_torque(plane, e).unwrap());
        let p = poles(&params, plane, &k);
        println!("{plane:?}: {p:.4?}");
        for (got, want) in p.iter().zip(&expected) {
            assert!((got.0 - want.0).abs() < 2e-3 && (got.1 - want.1).abs() < 2e-3, "{p:?}");
        }
    }
}

#[test]
fn hsmc_refuses_gains_with_unstable_sliding_dynamics() {
    let params = Params::default();
    for bad in [
        HsmcGains { k2: 0.5, ..HsmcGains::default() }, // k2 < k1
        HsmcGains { k_beta: 0.5, ..HsmcGains::default() }, // k_beta < 0.55 k_alpha
        HsmcGains { k1: -1.0, ..HsmcGains::default() },
    ] {
        assert!(Hsmc::new(&params, &bad).is_err(), "{bad:?}");
    }
}

#[test]
fn lqr_gain_matches_the_paper() {
    let paper = model::eq98::PRINTED;
    let lqr = Lqr3d::new(&Params::default(), &Default::default(), 1e-3).unwrap();
    let k = lqr.gain();
    println!("K = {k:.4}");
    for i in 0..3 {
        for j in 0..10 {
            // The paper prints two decimals, and its rows 2 and 3 disagree in the third.
            assert!(
                (k[(i, j)] - paper[i][j]).abs() < 0.03,
                "K[{i}][{j}] = {} vs {}",
                k[(i, j)],
                paper[i][j]
            );
        }
    }
}

fn estimate(phi: [f64; 2], yaw: f64) -> Estimate {
    Estimate {
        q: [0.01, -0.02, phi[0], phi[1], yaw],
        dq: [0.05, 0.02, 0.1, -0.1, 0.3],
        disturbance: [0.1, 0.5, -0.1, 0.4],
    }
}

#[test]
fn reset_makes_the_yaw_torque_continue_the_applied_one() {
    let params = Params::default();
    for law in [Law::HsmcEso, Law::PdEso] {
        let mut c = Controller::new(&params, &ControllerConfig { law, ..Default::default() }, 1e-3)
            .unwrap();
        let est = estimate([0.01, 0.02], 0.2);
        let r = Reference::rest_at([0.0; 5]);
        let applied = [0.1, -0.2, 0.037];
        c.reset(&est, &r, &applied).unwrap();
        let cmd = c.step(&est, &r).unwrap();
        assert!((cmd.nominal_tau_v[2] - applied[2]).abs() < 1e-12, "{law:?}: {cmd:?}");
        // Without the reset the same step commands a different yaw torque.
        let mut fresh =
            Controller::new(&params, &ControllerConfig { law, ..Default::default() }, 1e-3)
                .unwrap();
        assert!((fresh.step(&est, &r).unwrap().nominal_tau_v[2] - applied[2]).abs() > 0.1);
    }
}

#[test]
fn a_command_inside_every_constraint_is_the_nominal_bit_for_bit() {
    let params = Params::default();
    for law in [Law::HsmcEso, Law::PdEso, Law::Lqr3d] {
        let mut cfg = ControllerConfig { law, ..Default::default() };
        cfg.ecbf.enabled = Some(true);
        let mut c = Controller::new(&params, &cfg, 1e-3).unwrap();
        // Nearly at rest upright: inside the cone's and the polygon's rows alike.
        let est = Estimate {
            q: [0.001, -0.002, 0.002, 0.001, 0.0],
            dq: [0.0, 0.0, 0.0, 0.0, 0.3],
            disturbance: [0.1, 0.0, -0.1, 0.0],
        };
        let cmd = c.step(&est, &Reference::default()).unwrap();
        assert_eq!(cmd.flags, 0, "{law:?}");
        assert_eq!(cmd.tau_v, cmd.nominal_tau_v, "{law:?}");
        let omega = model::omega::omega(&params);
        let tau = omega * nalgebra::Vector3::from(cmd.tau_v);
        assert_eq!(cmd.tau, [tau[0], tau[1], tau[2]]);
        assert!((cmd.barrier - (0.01 - 4e-6 - 1e-6)).abs() < 1e-15);
    }
}

#[test]
fn saturation_clips_wheel_torques_and_flags_it() {
    let params = Params::default();
    let cfg = ControllerConfig { law: Law::PdEso, tau_max: 0.05, ..Default::default() };
    let mut c = Controller::new(&params, &cfg, 1e-3).unwrap();
    let cmd = c.step(&estimate([0.05, 0.06], 0.0), &Reference::default()).unwrap();
    assert_eq!(cmd.flags, flags::SATURATED);
    assert!(cmd.tau.iter().all(|t| t.abs() <= 0.05 + 1e-15), "{cmd:?}");
    assert!(cmd.tau.iter().any(|t| (t.abs() - 0.05).abs() < 1e-15));
    let omega = model::omega::omega(&params);
    let tau = omega * nalgebra::Vector3::from(cmd.tau_v);
    assert!((0..3).all(|i| (tau[i] - cmd.tau[i]).abs() < 1e-12));
}

#[test]
fn config_table_parses_with_paper_defaults_and_rejects_typos() {
    let cfg: ControllerConfig = toml::from_str(
        "law = \"lqr-3d\"\ntau_max = 4.0\n[ecbf]\nrobust_margin = true\n[pd]\nkp1 = 2.0\n",
    )
    .unwrap();
    assert_eq!(cfg.law, Law::Lqr3d);
    assert_eq!(cfg.tau_max, 4.0);
    assert!(cfg.ecbf.robust_margin && !cfg.ecbf_enabled());
    assert_eq!((cfg.pd.kp1, cfg.pd.kd1, cfg.pd.kp2, cfg.pd.kd2), (2.0, 1.77, 10.3, 2.6));
    assert_eq!(cfg.theta_max, 0.1);
    assert_eq!(cfg.ecbf.k, [10.0, 10.0]);
    assert_eq!(cfg.lqr.r, [3.0; 3]);
    assert_eq!((cfg.yaw.q, cfg.yaw.r, cfg.yaw.k_i), ([0.7, 0.7], 0.01, 30.0));
    for law in Law::ALL {
        let cfg: ControllerConfig = toml::from_str(&format!("law = \"{}\"", law.name())).unwrap();
        assert_eq!(cfg.law, law, "serde and Law::name agree");
        assert_eq!(Law::from_name(law.name()), Some(law));
        assert_eq!(cfg.ecbf_enabled(), law == Law::HsmcEso);
    }
    assert_eq!(Law::from_name("lqr"), None);
    assert!(toml::from_str::<ControllerConfig>("law = \"lqr\"").is_err());
    assert!(toml::from_str::<ControllerConfig>("tau_maxx = 1.0").is_err());
    assert!(toml::from_str::<ControllerConfig>("[hsmc]\nk8 = 1.0").is_err());
    let params = Params::default();
    let bad = ControllerConfig { tau_max: -1.0, ..Default::default() };
    let err = Controller::new(&params, &bad, 1e-3).unwrap_err();
    assert_eq!(
        err.to_string(),
        "controller config `tau_max` = -1 is invalid: must be finite and > 0"
    );
    assert!(matches!(
        Controller::new(&params, &ControllerConfig::default(), 0.0),
        Err(ControlError::InvalidPeriod(_))
    ));
}

#[test]
fn gains_too_slow_for_the_period_are_refused() {
    // The yaw LQR's fast pole (-325 rad/s) cannot be sampled at 10 ms.
    let params = Params::default();
    let err = Controller::new(&params, &ControllerConfig::default(), 0.01).unwrap_err();
    assert!(matches!(err, ControlError::PeriodTooLong { law: "LQG yaw", .. }), "{err}");
    assert!(Controller::new(&params, &ControllerConfig::default(), 2e-3).is_ok());
}

#[test]
fn non_finite_input_is_an_error_for_every_law() {
    let params = Params::default();
    for law in [Law::HsmcEso, Law::PdEso, Law::Lqr3d] {
        let mut c = Controller::new(&params, &ControllerConfig { law, ..Default::default() }, 1e-3)
            .unwrap();
        let good = estimate([0.01, 0.02], 0.0);
        let r = Reference::default();
        for bad_value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for slot in 0..14 {
                let mut est = good;
                match slot {
                    0..5 => est.q[slot] = bad_value,
                    5..10 => est.dq[slot - 5] = bad_value,
                    _ => est.disturbance[slot - 10] = bad_value,
                }
                let err = c.step(&est, &r).unwrap_err();
                assert!(matches!(err, ControlError::NonFinite { .. }), "{law:?}: {err}");
            }
            for slot in 0..18 {
                let mut rr = r;
                match slot {
                    0..5 => rr.q[slot] = bad_value,
                    5..10 => rr.dq[slot - 5] = bad_value,
                    10..15 => rr.ddq[slot - 10] = bad_value,
                    _ => rr.tau_ff[slot - 15] = bad_value,
                }
                let err = c.step(&good, &rr).unwrap_err();
                assert!(matches!(err, ControlError::NonFinite { .. }), "{law:?}: {err}");
            }
            assert!(c.reset(&good, &r, &[0.0, bad_value, 0.0]).is_err());
        }
        let mut est = good;
        est.dq[3] = f64::NAN;
        assert_eq!(c.step(&est, &r).unwrap_err().to_string(), "estimate.dq[3] = NaN is not finite");
        // Finite but absurd input: an error, not a non-finite command.
        let mut huge = good;
        huge.disturbance = [1e308; 4];
        huge.dq = [1e308; 5];
        assert!(c.step(&huge, &r).is_err(), "{law:?}");
    }
}

#[test]
fn yaw_lqr_gain_is_the_closed_form_double_integrator_solution() {
    // x'' = b u with Q = diag(q1, q2), R = r: K = sgn(b) [sqrt(q1/r), sqrt((q2 + 2 p12)/r)],
    // p12 = sqrt(q1 r) / |b| (from the CARE's (1,1) and (2,2) entries).
    let params = Params::default();
    let yaw = model::planar::YawModel::new(&params);
    let b = yaw.gain / yaw.inertia;
    let law = controller::yaw::LqgYaw::new(&params, &Default::default(), 1e-3).unwrap();
    let (q1, q2, r): (f64, f64, f64) = (0.7, 0.7, 0.01);
    let p12 = (q1 * r).sqrt() / b.abs();
    let k = [b.signum() * (q1 / r).sqrt(), b.signum() * ((q2 + 2.0 * p12) / r).sqrt()];
    let got = law.gain();
    assert!((got[0] - k[0]).abs() < 1e-9 && (got[1] - k[1]).abs() < 1e-9, "{got:?} vs {k:?}");
}

#[test]
fn yaw_integral_rejects_a_constant_disturbance_torque() {
    // phi_z'' = b (tau_z + d) with the true state as the estimate: without the integral the
    // yaw would settle at -d / K1; with it, at the reference.
    let params = Params::default();
    let yaw = model::planar::YawModel::new(&params);
    let b = yaw.gain / yaw.inertia;
    let period = 1e-3;
    let mut law = controller::yaw::LqgYaw::new(&params, &Default::default(), period).unwrap();
    let (mut phi, mut dphi) = (0.2, 0.0);
    let d = 0.02;
    let r = Reference::rest_at([0.0; 5]);
    for _ in 0..30_000 {
        let est = Estimate {
            q: [0.0, 0.0, 0.0, 0.0, phi],
            dq: [0.0, 0.0, 0.0, 0.0, dphi],
            ..Default::default()
        };
        let acc = b * (law.torque(&est, &r) + d);
        phi += dphi * period + 0.5 * acc * period * period;
        dphi += acc * period;
    }
    let offset_without = d / law.gain()[0].abs();
    println!("yaw after 30 s: {phi:.2e} (a P-only law would sit at {offset_without:.2e})");
    assert!(phi.abs() < 1e-2 * offset_without, "{phi}");
}
