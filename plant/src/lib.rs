//! The ballbot plant: integrates the full 3D model (`model::eom`) with fixed-step RK4, holds the
//! true state, produces measurements (with optional seeded noise and quantisation) and applies
//! the scenario's disturbances (pushes on the body, viscous friction).

mod config;
mod disturbance;
pub mod fmu_config;
mod integrator;
mod sensor;

pub use config::{Friction, NoiseConfig, PlantConfig, Push};
pub use disturbance::generalized_disturbance;
pub use fmu_config::FmuConfig;
pub use integrator::{rk4_step, rk4_step_from};
pub use sensor::Sensor;

use model::Params;
use model::eom::{Dynamics, State, Terms};
use model::omega::omega;
use nalgebra::{Matrix3, Vector3, Vector5};

/// Why the plant refused to advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A torque was NaN or infinite; the state is left untouched.
    #[error("non-finite virtual torque command {0:?} at step {1}")]
    NonFiniteTorque([f64; 3], u64),
    /// The integration produced a non-finite state (the step is rolled back).
    #[error("integration diverged at step {0} (t = {1} s): state would not be finite")]
    Diverged(u64, f64),
    /// The configuration is invalid.
    #[error("invalid plant configuration: {0}")]
    Config(String),
}

/// The simulated robot: true state, clock, sensor and disturbances.
#[derive(Clone, Debug)]
pub struct Plant {
    dynamics: Dynamics,
    omega: Matrix3<f64>,
    config: PlantConfig,
    state: State,
    /// `M`, `N` and `J` at `state`: the truth's accelerations and the next step's first RK4
    /// stage both need them.
    terms: Terms,
    step: u64,
    period: f64,
    sensor: Sensor,
    last_tau: Vector3<f64>,
    last_push: Vector3<f64>,
}

impl Plant {
    /// A plant at the configured initial state, advancing `control_period` seconds per step in
    /// `config.substeps` RK4 steps.
    pub fn new(
        params: &Params,
        config: PlantConfig,
        control_period: f64,
    ) -> Result<Self, PlantError> {
        config.validate(control_period)?;
        let state =
            State { q: Vector5::from(config.initial_q), dq: Vector5::from(config.initial_dq) };
        let dynamics = Dynamics::new(params);
        Ok(Self {
            terms: dynamics.terms(&state),
            dynamics,
            omega: omega(params),
            sensor: Sensor::new(config.noise.clone(), config.quantization),
            config,
            state,
            step: 0,
            period: control_period,
            last_tau: Vector3::zeros(),
            last_push: Vector3::zeros(),
        })
    }

    /// The true state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// `M`, `N` and `J` at the true state (Eq. 9).
    pub fn terms(&self) -> &Terms {
        &self.terms
    }

    /// Number of control periods integrated so far.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.step as f64 * self.period
    }

    /// The plant's configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The model the plant integrates.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// Wheel torques applied over the last step \[N m\].
    pub fn last_wheel_torques(&self) -> Vector3<f64> {
        self.last_tau
    }

    /// Push force (world axes) acting at the end of the last step \[N\].
    pub fn last_push(&self) -> Vector3<f64> {
        self.last_push
    }

    /// Total mechanical energy of the true state \[J\].
    pub fn energy(&self) -> f64 {
        self.dynamics.energy(&self.state)
    }

    /// The sensor reading `[x, y, phi_x, phi_y, phi_z]` of the current state.
    pub fn measurement(&mut self) -> [f64; 5] {
        self.sensor.read(&self.state.q)
    }

    /// Replaces the scenario's pushes by one force `force` \[N\] (world axes) at `height` \[m\]
    /// above the ball centre, acting from now on until the next call; a zero force removes
    /// every push. What an input that is held over each step needs (the FMU's push input):
    /// the pushes of a scenario act over their own time windows instead.
    pub fn hold_push(&mut self, force: [f64; 3], height: f64) {
        self.config.pushes = if force == [0.0; 3] {
            Vec::new()
        } else {
            // Plant time starts at 0 and only grows: this window holds every stage from now on.
            vec![Push { force, height, start: 0.0, duration: f64::INFINITY }]
        };
    }

    /// Advances one control period with virtual torques `tau_v = [tau_x, tau_y, tau_z]`, applied
    /// to the wheels as `tau = Omega tau_v` (Eq. 13) and held constant over the period.
    pub fn step(&mut self, tau_v: &[f64; 3]) -> Result<(), PlantError> {
        if tau_v.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NonFiniteTorque(*tau_v, self.step));
        }
        self.step_wheel_torques(&(self.omega * Vector3::from(*tau_v)))
    }

    /// Advances one control period with wheel torques `tau` held constant.
    pub fn step_wheel_torques(&mut self, tau: &Vector3<f64>) -> Result<(), PlantError> {
        if tau.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NonFiniteTorque([tau[0], tau[1], tau[2]], self.step));
        }
        let h = self.period / f64::from(self.config.substeps);
        let t0 = self.time();
        let (mut state, mut terms) = (self.state, self.terms);
        for i in 0..self.config.substeps {
            let t = t0 + f64::from(i) * h;
            state = rk4_step_from(&self.dynamics, &state, &terms, tau, h, |s, stage_t| {
                generalized_disturbance(&self.dynamics, &self.config, s, t + stage_t)
            });
            terms = self.dynamics.terms(&state);
        }
        if state.q.iter().chain(state.dq.iter()).any(|v| !v.is_finite()) {
            return Err(PlantError::Diverged(self.step, t0));
        }
        (self.state, self.terms) = (state, terms);
        self.step += 1;
        self.last_tau = *tau;
        self.last_push = self.config.push_force_at(self.time());
        Ok(())
    }
}
