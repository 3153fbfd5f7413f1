//! The scenario's `[estimator]` table.

use crate::EstimatorError;
use serde::{Deserialize, Serialize};

/// Tuning of the ESO (Eq. 36-38) and of the yaw Kalman filter (Eq. 80). Defaults are the paper's
/// (Section 4): `gamma = (3, 3, 1)`, `eps = 0.01`, `N_x = diag(4, 4)`, `N_y = 0.007`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    /// ESO gains `(gamma1, gamma2, gamma3)`; the observer's characteristic polynomial is
    /// `s^3 + gamma1 s^2 + gamma2 s + gamma3` in the time scale `t / eps`.
    pub gamma: [f64; 3],
    /// ESO time scale `eps` \[s\]: the observer poles are the roots above divided by `eps`.
    pub eps: f64,
    /// Yaw process noise intensity `N_x = diag(n1, n2)` on `[phi_z, phi_z']` (continuous time).
    pub yaw_process_noise: [f64; 2],
    /// Yaw measurement noise intensity `N_y` (continuous time) \[rad^2 s\].
    pub yaw_measurement_noise: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            gamma: [3.0, 3.0, 1.0],
            eps: 0.01,
            yaw_process_noise: [4.0, 4.0],
            yaw_measurement_noise: 0.007,
        }
    }
}

impl EstimatorConfig {
    /// Checks that the ESO is stable (Routh-Hurwitz on `s^3 + g1 s^2 + g2 s + g3`: all
    /// positive and `g1 g2 > g3`) and the noise intensities positive.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        let invalid =
            |field, value, rule| Err(EstimatorError::InvalidConfig { field, value, rule });
        let named = [
            ("gamma[0]", self.gamma[0]),
            ("gamma[1]", self.gamma[1]),
            ("gamma[2]", self.gamma[2]),
            ("eps", self.eps),
            ("yaw_process_noise[0]", self.yaw_process_noise[0]),
            ("yaw_process_noise[1]", self.yaw_process_noise[1]),
            ("yaw_measurement_noise", self.yaw_measurement_noise),
        ];
        for (field, value) in named {
            if !value.is_finite() || value <= 0.0 {
                return invalid(field, value, "must be finite and > 0");
            }
        }
        let [g1, g2, g3] = self.gamma;
        if g1 * g2 <= g3 {
            return invalid("gamma[2]", g3, "must be < gamma[0] * gamma[1] for a stable observer");
        }
        Ok(())
    }
}
