//! The run's `[safety]` filter in a controller's own process: the admission carries the robot
//! and the barrier's settings, and [`serve`](crate::serve) projects every command of the
//! controller's `step` through the same filter as a built-in law's
//! (`controller::safety::TiltFilter`), before the command is sent.

use bus::samples::Admission;
use controller::config::{BarrierForm, ControllerConfig, EcbfConfig, SafetyConfig, SafetyMode};
use controller::io::{Disc, HalfPlane};
use controller::safety::TiltFilter;
use controller::{ControlError, Estimate, Reference};
use model::Params;

/// An admission with the robot, the barrier's settings and the run's `[safety]` table
/// `safety` (every other field default), for the supervisor to complete.
pub fn admission_fields(
    params: &Params,
    config: &ControllerConfig,
    safety: &SafetyConfig,
) -> Admission {
    let ecbf = &config.ecbf;
    Admission {
        params: params.to_array(),
        safety_filter: match safety.filter {
            SafetyMode::Off => 0,
            SafetyMode::Tilt => 1,
            SafetyMode::TiltObstacles => 2,
        },
        safety_obstacle_rate: safety.obstacle_rate,
        ecbf_form: match ecbf.form {
            BarrierForm::Polygon => 0,
            BarrierForm::Paper => 1,
        },
        ecbf_sides: u64::from(ecbf.sides),
        ecbf_k: ecbf.k,
        ecbf_relaxation_weight: ecbf.relaxation_weight.unwrap_or(0.0),
        ecbf_robust_margin: u64::from(ecbf.robust_margin),
        ecbf_fdot_max: ecbf.fdot_max,
        ecbf_observer_gamma: ecbf.observer_gamma,
        ecbf_observer_eps: ecbf.observer_eps,
        ..Admission::default()
    }
}

/// The admission of every controller of a run, all but the fields of the one instance it
/// admits: the protocol version, the control period, the limits, `Omega` (Eq. 13), the step
/// deadline \[s\], the robot and the `[safety]` filter.
pub fn run_admission(
    params: &Params,
    config: &ControllerConfig,
    safety: &SafetyConfig,
    period: f64,
    step_deadline: f64,
) -> Admission {
    let omega = model::omega::omega(params);
    Admission {
        protocol_version: bus::samples::PROTOCOL_VERSION,
        control_period: period,
        theta_max: config.theta_max,
        tau_max: config.tau_max,
        omega: std::array::from_fn(|i| omega[(i / 3, i % 3)]),
        step_deadline,
        ..admission_fields(params, config, safety)
    }
}

/// The robot an admission carries (Table 1 with the run's `[params]`).
pub fn params_of(admission: &Admission) -> Params {
    Params::from_array(admission.params)
}

/// The filter an admission asks for, if any (the supervisor validated its settings).
pub fn filter_of(admission: &Admission) -> Result<Option<TiltFilter>, ControlError> {
    let safety = SafetyConfig {
        filter: match admission.safety_filter {
            0 => SafetyMode::Off,
            1 => SafetyMode::Tilt,
            _ => SafetyMode::TiltObstacles,
        },
        obstacle_rate: admission.safety_obstacle_rate,
    };
    if safety.filter == SafetyMode::Off {
        return Ok(None);
    }
    let ecbf = EcbfConfig {
        enabled: Some(true),
        form: if admission.ecbf_form == 1 { BarrierForm::Paper } else { BarrierForm::Polygon },
        sides: u32::try_from(admission.ecbf_sides).unwrap_or(u32::MAX),
        k: admission.ecbf_k,
        robust_margin: admission.ecbf_robust_margin != 0,
        fdot_max: admission.ecbf_fdot_max,
        relaxation_weight: Some(admission.ecbf_relaxation_weight).filter(|w| *w > 0.0),
        observer_gamma: admission.ecbf_observer_gamma,
        observer_eps: admission.ecbf_observer_eps,
    };
    ecbf.validate()?;
    let config = ControllerConfig {
        theta_max: admission.theta_max,
        tau_max: admission.tau_max,
        ecbf,
        ..ControllerConfig::default()
    };
    let params = params_of(admission);
    params.validate()?;
    TiltFilter::of_run(&params, &config, &safety)
}

/// The controller's estimate of a bus estimate.
pub fn estimate_of(e: &bus::samples::Estimate) -> Estimate {
    Estimate { q: e.q, dq: e.dq, disturbance: e.disturbance }
}

/// The obstacle half-planes of a bus reference (for the filter; the rest of the reference is
/// the controller's own business).
pub fn obstacles_of(r: &bus::samples::Reference) -> Reference {
    let (obstacles, obstacle_count) = HalfPlane::rows_of(
        r.obstacle_count,
        &r.obstacle_normal,
        &r.obstacle_offset,
        &r.obstacle_speed,
    );
    let discs = Disc::rows_of(&r.obstacle_disc);
    Reference { obstacles, obstacle_count, discs, ..Reference::default() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_admission_carries_the_runs_filter_whole() {
        let params = Params { m_a: 5.5, ..Params::default() };
        let mut config = ControllerConfig::default();
        config.ecbf.sides = 12;
        config.ecbf.k = [400.0, 40.0];
        config.ecbf.relaxation_weight = Some(50.0);
        let wall = HalfPlane { normal: [1.0, 0.0], offset: 0.3, speed: 0.0 };
        let est = Estimate {
            q: [0.2, 0.0, 0.05, -0.02, 0.0],
            dq: [0.5, 0.0, 0.4, 0.3, 0.0],
            ..Estimate::default()
        };
        let nominal = [2.0, -1.0, 0.1];
        for filter in [SafetyMode::Tilt, SafetyMode::TiltObstacles] {
            let safety = SafetyConfig { filter, obstacle_rate: 3.0 };
            let admission = Admission {
                theta_max: config.theta_max,
                tau_max: config.tau_max,
                ..admission_fields(&params, &config, &safety)
            };
            assert_eq!(params_of(&admission), params);
            let mut sent = filter_of(&admission).unwrap().expect("on");
            let mut direct = TiltFilter::of_run(&params, &config, &safety).unwrap().expect("on");
            assert_eq!(
                sent.filter_command(&est, &[wall], &nominal),
                direct.filter_command(&est, &[wall], &nominal),
                "{filter:?}"
            );
        }
        let off = SafetyConfig { filter: SafetyMode::Off, ..SafetyConfig::default() };
        assert!(filter_of(&admission_fields(&params, &config, &off)).unwrap().is_none());
    }
}
