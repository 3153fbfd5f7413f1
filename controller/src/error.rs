//! Why a controller refused a configuration or an input.

use model::ParamsError;
use model::riccati::RiccatiError;

/// Errors of the controller crate: each names the offending field or input element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A field of [`crate::ControllerConfig`] holds an unusable value.
    #[error("controller config `{field}` = {value} is invalid: {rule}")]
    InvalidConfig {
        /// Name of the field, as spelled in the scenario's `[controller]` table.
        field: &'static str,
        /// The value found.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// The control period is not a finite positive number of seconds.
    #[error("control period {0} s is invalid: must be finite and > 0")]
    InvalidPeriod(f64),
    /// A gain designed in continuous time does not stabilise the loop sampled at this period.
    #[error("the {law} gain is unstable when sampled at {period} s (spectral radius {radius})")]
    PeriodTooLong {
        /// Which gain.
        law: &'static str,
        /// The control period \[s\].
        period: f64,
        /// Spectral radius of the sampled closed loop (> 1).
        radius: f64,
    },
    /// The robot parameters are invalid.
    #[error("robot parameters: {0}")]
    Params(#[from] ParamsError),
    /// An LQR gain could not be computed.
    #[error("LQR design: {0}")]
    Riccati(#[from] RiccatiError),
    /// An input element is NaN or infinite.
    #[error("{input}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which input, e.g. `estimate.dq` or `reference.tau_ff`.
        input: &'static str,
        /// Index of the element within that input.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// A reference names more obstacle half-planes than it carries.
    #[error(
        "reference.obstacle_count = {0} is more than the {rows} half-planes a reference carries",
        rows = crate::io::OBSTACLE_ROWS
    )]
    TooManyObstacles(usize),
    /// The HSMC's input gain `k_alpha g1 + k_beta g2` (Eq. 48) vanished at this estimate.
    #[error("HSMC input gain k_alpha g1 + k_beta g2 = {0} is too small at this estimate")]
    SingularInputGain(f64),
    /// Finite but huge inputs drove the command out of the floating-point range.
    #[error("the {0} command is not finite (inputs far outside the robot's range)")]
    NonFiniteCommand(&'static str),
}
