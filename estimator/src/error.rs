//! Why the estimator refused a configuration or an input.

use model::ParamsError;

/// Errors of the estimator crate: each names the offending field or input element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    /// A field of [`crate::EstimatorConfig`] holds an unusable value.
    #[error("estimator config `{field}` = {value} is invalid: {rule}")]
    InvalidConfig {
        /// Name of the field, as spelled in the scenario's `[estimator]` table.
        field: &'static str,
        /// The value found.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// The control period is not a finite positive number of seconds.
    #[error("control period {0} s is invalid: must be finite and > 0")]
    InvalidPeriod(f64),
    /// The robot parameters are invalid.
    #[error("robot parameters: {0}")]
    Params(#[from] ParamsError),
    /// An input element is NaN or infinite.
    #[error("{input}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which input: `measurement` or `applied_tau_v`.
        input: &'static str,
        /// Index of the element within that input.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// Finite but huge inputs drove an estimate out of the floating-point range.
    #[error("the estimate of {0} became non-finite (inputs far outside the robot's range)")]
    Diverged(&'static str),
}

/// Checks that every element of `values` is finite, naming the first that is not.
pub(crate) fn check_finite(input: &'static str, values: &[f64]) -> Result<(), EstimatorError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EstimatorError::NonFinite { input, index, value: values[index] }),
        None => Ok(()),
    }
}
