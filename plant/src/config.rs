//! The plant's scenario settings (the `[plant]` table of a scenario file).

use crate::PlantError;
use crate::fmu_config::{FmuConfig, PLANT_INPUTS, PLANT_OUTPUTS, deserialize_fmu};
use serde::{Deserialize, Serialize};

/// The most RK4 steps per control period: 1000 take about 2 ms of a step, past which a finer
/// integration buys nothing the deadline could afford.
pub const MAX_SUBSTEPS: u32 = 1000;

/// Plant settings: integration, initial state, sensor and disturbances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantConfig {
    /// RK4 steps per control period.
    pub substeps: u32,
    /// Initial `q = [x, y, phi_x, phi_y, phi_z]`.
    pub initial_q: [f64; 5],
    /// Initial `q'`.
    pub initial_dq: [f64; 5],
    /// Gaussian measurement noise; none when absent.
    pub noise: Option<NoiseConfig>,
    /// Quantisation step per measured output (0 = none).
    pub quantization: [f64; 5],
    /// Pushes on the body.
    pub pushes: Vec<Push>,
    /// Viscous friction (0 by default, as in the paper).
    pub friction: Friction,
    /// An FMI 3.0 Co-Simulation FMU that the plant process steps instead of the built-in
    /// plant (see [`crate::fmu_config`]).
    #[serde(deserialize_with = "deserialize_fmu", skip_serializing_if = "Option::is_none")]
    pub fmu: Option<FmuConfig>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            substeps: 1,
            initial_q: [0.0; 5],
            initial_dq: [0.0; 5],
            noise: None,
            quantization: [0.0; 5],
            pushes: Vec::new(),
            friction: Friction::default(),
            fmu: None,
        }
    }
}

/// Seeded Gaussian measurement noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Standard deviation per output `[x, y, phi_x, phi_y, phi_z]` \[m, rad\].
    pub std_dev: [f64; 5],
    /// Seed of the noise generator.
    pub seed: u64,
}

/// A force on the body, constant over a time window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// Force in world axes \[N\].
    pub force: [f64; 3],
    /// Height above the ball centre along the body's axis where it acts \[m\].
    pub height: f64,
    /// Start time \[s\].
    pub start: f64,
    /// Duration \[s\].
    pub duration: f64,
}

impl Push {
    /// Whether the push acts at time `t` (start inclusive, end exclusive).
    pub fn is_active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }
}

/// Viscous friction coefficients.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Friction {
    /// Ball translation \[N s/m\].
    pub ball: f64,
    /// Body rotation \[N m s/rad\].
    pub body: f64,
}

impl PlantConfig {
    /// The push force acting at time `t` (zero if none).
    pub fn push_force_at(&self, t: f64) -> nalgebra::Vector3<f64> {
        self.pushes
            .iter()
            .find(|p| p.is_active(t))
            .map_or(nalgebra::Vector3::zeros(), |p| nalgebra::Vector3::from(p.force))
    }

    /// Checks every value, naming the offending field.
    pub fn validate(&self, control_period: f64) -> Result<(), PlantError> {
        let bad = |what: String| Err(PlantError::Config(what));
        if !(control_period.is_finite() && control_period > 0.0) {
            return bad(format!("control period {control_period} s must be finite and > 0"));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return bad(format!(
                "plant.substeps = {} must be at least 1 and at most {MAX_SUBSTEPS}",
                self.substeps
            ));
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.initial_q) || !finite(&self.initial_dq) {
            return bad("plant.initial_q / plant.initial_dq must be finite".into());
        }
        if self.initial_q[2].abs() >= std::f64::consts::FRAC_PI_2
            || self.initial_q[3].abs() >= std::f64::consts::FRAC_PI_2
        {
            return bad("plant.initial_q tilt angles must be within (-90, 90) degrees".into());
        }
        if let Some(noise) = &self.noise
            && noise.std_dev.iter().any(|s| !(s.is_finite() && *s >= 0.0))
        {
            return bad(format!(
                "plant.noise.std_dev = {:?} must be finite and >= 0",
                noise.std_dev
            ));
        }
        if self.quantization.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return bad(format!(
                "plant.quantization = {:?} must be finite and >= 0",
                self.quantization
            ));
        }
        for (i, push) in self.pushes.iter().enumerate() {
            if !finite(&push.force) || !push.height.is_finite() || !push.start.is_finite() {
                return bad(format!("plant.pushes[{i}] must have finite force, height and start"));
            }
            if !(push.duration.is_finite() && push.duration > 0.0) {
                return bad(format!("plant.pushes[{i}].duration {} must be > 0", push.duration));
            }
        }
        for (field, c) in [("ball", self.friction.ball), ("body", self.friction.body)] {
            if !(c.is_finite() && c >= 0.0) {
                return bad(format!("plant.friction.{field} = {c} must be finite and >= 0"));
            }
        }
        if let Some(fmu) = &self.fmu {
            fmu.validate("plant.fmu", &PLANT_INPUTS, &PLANT_OUTPUTS).map_err(PlantError::Config)?;
            // The FMU integrates itself: the built-in plant's integration and friction would
            // silently not apply to it.
            if self.substeps != 1 || self.friction != Friction::default() {
                return bad(format!(
                    "plant.substeps and plant.friction are the built-in plant's; the FMU {} \
                     integrates itself (set its parameters in [plant.fmu.parameters])",
                    fmu.path.display()
                ));
            }
        }
        Ok(())
    }
}
