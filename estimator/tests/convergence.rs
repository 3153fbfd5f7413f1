//! The ESO and the yaw Kalman filter against the full 3D plant's true state.
//!
//! The plant is held upright by a PD on its *true* state (so the test does not depend on the
//! controller crate) plus sinusoidal excitation torques, from a 0.05 rad tilt in both planes
//! and a 0.1 rad yaw. The truth of the total disturbance is the plane's acceleration from the
//! 3D model minus `g u` (paper Eq. 22-23), `g` from the planar model at the true tilt.

use estimator::{EstimateOut, Estimator, EstimatorConfig};
use model::Params;
use model::omega::omega;
use model::planar::{PlanarModel, Plane};
use nalgebra::{Vector3, Vector5};
use plant::{NoiseConfig, Plant, PlantConfig};

const PERIOD: f64 = 1e-3;
const EPS: f64 = 0.01;

struct Sample {
    t: f64,
    est: EstimateOut,
    dq: [f64; 5],
    /// True total disturbances `[f_x, f_phi_y, f_y, f_phi_x]`.
    f: [f64; 4],
}

/// Stabilising PD on the truth (signs derived in the controller crate's `pd` module) plus
/// excitation.
fn input(t: f64, q: &Vector5<f64>, dq: &Vector5<f64>) -> [f64; 3] {
    let pd = |pos: f64, vel: f64, phi: f64, dphi: f64, mirror: f64| {
        -(mirror * (pos + 1.77 * vel) + 10.3 * phi + 2.6 * dphi)
    };
    let tau_x = pd(q[1], dq[1], q[2], dq[2], -1.0) + 0.15 * (std::f64::consts::TAU * t).cos();
    let tau_y = pd(q[0], dq[0], q[3], dq[3], 1.0) + 0.2 * (std::f64::consts::TAU * 1.5 * t).sin();
    let tau_z = 8.0 * q[4] + 8.0 * dq[4] + 0.02 * (3.0 * t).sin();
    [tau_x, tau_y, tau_z]
}

fn run(noise: Option<NoiseConfig>, seconds: f64) -> Vec<Sample> {
    let params = Params::default();
    let config =
        PlantConfig { initial_q: [0.0, 0.0, 0.05, 0.05, 0.1], noise, ..PlantConfig::default() };
    let mut plant = Plant::new(&params, config, PERIOD).expect("plant");
    let mut estimator =
        Estimator::new(&params, &EstimatorConfig::default(), PERIOD).expect("estimator");
    let omega = omega(&params);
    let mut applied = [0.0; 3];
    let mut out = Vec::new();
    let steps = (seconds / PERIOD).round() as usize;
    for k in 0..=steps {
        let state = *plant.state();
        let est = estimator.step(&plant.measurement(), &applied).expect("estimate");
        let acc = plant.dynamics().acceleration(
            &state,
            &(omega * Vector3::from(applied)),
            &Vector5::zeros(),
        );
        let g =
            |plane, phi: f64, dphi: f64| PlanarModel::at(&params, plane, phi, dphi).input_gain();
        let gxz = g(Plane::Xz, state.q[3], state.dq[3]);
        let gyz = g(Plane::Yz, state.q[2], state.dq[2]);
        let f = [
            acc[0] - gxz[0] * applied[1],
            acc[3] - gxz[1] * applied[1],
            acc[1] - gyz[0] * applied[0],
            acc[2] - gyz[1] * applied[0],
        ];
        out.push(Sample { t: k as f64 * PERIOD, est, dq: state.dq.into(), f });
        applied = input(k as f64 * PERIOD, &state.q, &state.dq);
        plant.step(&applied).expect("plant step");
    }
    out
}

/// `(max |velocity error|, max |f error|, max |f'|)` over samples with `t >= from`; velocity
/// over the four tilt-plane coordinates, yaw rate separately.
fn errors(samples: &[Sample], from: f64) -> ([f64; 4], [f64; 4], [f64; 4], f64) {
    let mut dv = [0.0f64; 4];
    let mut df = [0.0f64; 4];
    let mut fdot = [0.0f64; 4];
    let mut yaw_rate = 0.0f64;
    let coords = [0, 3, 1, 2]; // q index per disturbance slot
    for w in samples.windows(2).filter(|w| w[0].t >= from) {
        let s = &w[1];
        for (j, &i) in coords.iter().enumerate() {
            dv[j] = dv[j].max((s.est.dq[i] - s.dq[i]).abs());
            df[j] = df[j].max((s.est.disturbance[j] - s.f[j]).abs());
            fdot[j] = fdot[j].max(((s.f[j] - w[0].f[j]) / PERIOD).abs());
        }
        yaw_rate = yaw_rate.max((s.est.dq[4] - s.dq[4]).abs());
    }
    (dv, df, fdot, yaw_rate)
}

#[test]
fn eso_converges_to_the_true_velocities_and_disturbances() {
    let samples = run(None, 3.0);
    let (dv, df, fdot, yaw_rate) = errors(&samples, 0.5);
    println!("noise-free after 0.5 s: |dv| {dv:?}, |df| {df:?}, |fdot| {fdot:?}");
    for j in 0..4 {
        // A disturbance ramping at rate r leaves the steady error delta = eps r Lambda^-1 e3 =
        // -eps r (1, 3, 3) (Eq. 25 with the paper's gamma): |f_hat - f| = 3 eps r and
        // |q2_hat - q2| = 3 eps^2 r. Allow 1.5 times that at the largest rate seen.
        let tol_f = 1.5 * 3.0 * EPS * fdot[j] + 1e-3;
        let tol_v = 1.5 * 3.0 * EPS * EPS * fdot[j] + 1e-4;
        assert!(df[j] < tol_f, "f[{j}]: error {:.3e} > {tol_f:.3e}", df[j]);
        assert!(dv[j] < tol_v, "velocity[{j}]: error {:.3e} > {tol_v:.3e}", dv[j]);
    }
    // The Kalman filter models yaw as a double integrator with the coupling as noise.
    assert!(yaw_rate < 0.05, "yaw rate error {yaw_rate:.3e}");
}

/// Measurement noise through the continuous ESO (white noise of variance `s^2` sampled at `T`,
/// PSD `s^2 T`): the estimates' standard deviations are `s sqrt(1.75 T / eps^3)` (velocity,
/// from `(3 s^2/eps^2 + s/eps^3) / (s + 1/eps)^3`) and `s sqrt(3 T / (16 eps^5))` (disturbance,
/// from `s^2 / eps^3 / (s + 1/eps)^3`).
#[test]
fn eso_converges_with_measurement_noise_within_the_predicted_spread() {
    let sd = 1e-4;
    let noise = NoiseConfig { std_dev: [sd; 5], seed: 7 };
    let samples = run(Some(noise), 3.0);
    let clean = run(None, 3.0);
    let sd_v = sd * (1.75 * PERIOD / EPS.powi(3)).sqrt();
    let sd_f = sd * (3.0 * PERIOD / (16.0 * EPS.powi(5))).sqrt();
    let coords = [0, 3, 1, 2];
    let tail: Vec<_> = samples.iter().zip(&clean).filter(|(s, _)| s.t >= 0.5).collect();
    let n = tail.len() as f64;
    for (j, &i) in coords.iter().enumerate() {
        // Spread of the noisy estimate around the noise-free one: the noise's own contribution.
        let rms = |f: &dyn Fn(&Sample, &Sample) -> f64| {
            (tail.iter().map(|(s, c)| f(s, c).powi(2)).sum::<f64>() / n).sqrt()
        };
        let rv = rms(&|s, c| s.est.dq[i] - c.est.dq[i]);
        let rf = rms(&|s, c| s.est.disturbance[j] - c.est.disturbance[j]);
        println!(
            "coord {j}: velocity noise {rv:.3e} (predicted {sd_v:.3e}), f {rf:.3e} ({sd_f:.3e})"
        );
        assert!(rv > 0.5 * sd_v && rv < 2.0 * sd_v, "velocity noise {rv:.3e} vs {sd_v:.3e}");
        assert!(rf > 0.5 * sd_f && rf < 2.0 * sd_f, "f noise {rf:.3e} vs {sd_f:.3e}");
        // And against the truth: the noise-free error plus three standard deviations.
        let err_v = tail.iter().map(|(s, _)| (s.est.dq[i] - s.dq[i]).abs()).fold(0.0, f64::max);
        assert!(err_v < 3e-3 + 5.0 * sd_v, "velocity[{j}] error {err_v:.3e}");
    }
}

#[test]
fn stable_and_unbiased_at_long_control_periods() {
    // A constant total disturbance (the body held still at a tilt by nothing but gravity is
    // not constant, so drive the ESO directly with a constant-acceleration measurement) is
    // estimated without bias at any period, thanks to the exact quadratic-hold discretisation.
    let params = Params::default();
    for period in [1e-4, 1e-3, 5e-3, 2e-2, 5e-2] {
        let mut est = Estimator::new(&params, &EstimatorConfig::default(), period).unwrap();
        let (ax, aphi) = (0.3, -0.2);
        let mut last = EstimateOut::default();
        for k in 0..=(2.0 / period) as usize {
            let t = k as f64 * period;
            let y = [0.5 * ax * t * t, 0.0, 0.0, 0.5 * aphi * t * t, 0.0];
            last = est.step(&y, &[0.0; 3]).unwrap();
        }
        let t = (2.0 / period).floor() * period;
        assert!((last.disturbance[0] - ax).abs() < 1e-6, "period {period}: {last:?}");
        assert!((last.disturbance[1] - aphi).abs() < 1e-6, "period {period}: {last:?}");
        assert!((last.dq[0] - ax * t).abs() < 1e-6, "period {period}: {last:?}");
    }
}

#[test]
fn non_finite_input_is_an_error_naming_the_element() {
    let params = Params::default();
    let mut est = Estimator::new(&params, &EstimatorConfig::default(), 1e-3).unwrap();
    est.step(&[0.0; 5], &[0.0; 3]).unwrap();
    let err = est.step(&[0.0, 0.0, f64::NAN, 0.0, 0.0], &[0.0; 3]).unwrap_err();
    assert_eq!(err.to_string(), "measurement[2] = NaN is not finite");
    let err = est.step(&[0.0; 5], &[0.0, 0.0, f64::INFINITY]).unwrap_err();
    assert_eq!(err.to_string(), "applied_tau_v[2] = inf is not finite");
    // The refused steps did not disturb the state.
    let ok = est.step(&[0.0; 5], &[0.0; 3]).unwrap();
    assert!(ok.q.iter().chain(&ok.dq).chain(&ok.disturbance).all(|v| v.abs() < 1e-12));
    // Finite but absurd input whose differences overflow: an error, not an infinite estimate.
    let err = est.step(&[1e308; 5], &[0.0; 3]).unwrap_err();
    assert!(matches!(err, estimator::EstimatorError::Diverged(_)), "{err}");
    // After divergence the estimator starts afresh from the next measurement.
    assert_eq!(est.step(&[0.5; 5], &[0.0; 3]).unwrap().q, [0.5; 5]);
}

#[test]
fn config_parses_with_paper_defaults_and_rejects_bad_fields() {
    let config: EstimatorConfig = toml::from_str("eps = 0.02").unwrap();
    assert_eq!(config.eps, 0.02);
    assert_eq!(config.gamma, [3.0, 3.0, 1.0]);
    assert_eq!(config.yaw_process_noise, [4.0, 4.0]);
    assert_eq!(config.yaw_measurement_noise, 0.007);
    assert!(toml::from_str::<EstimatorConfig>("epsilon = 0.02").is_err());
    let params = Params::default();
    let unstable = EstimatorConfig { gamma: [1.0, 1.0, 2.0], ..EstimatorConfig::default() };
    let err = Estimator::new(&params, &unstable, 1e-3).unwrap_err();
    assert!(err.to_string().contains("gamma[2]"), "{err}");
    assert!(Estimator::new(&params, &EstimatorConfig::default(), 0.0).is_err());
    assert!(Estimator::new(&params, &EstimatorConfig::default(), f64::NAN).is_err());
}
