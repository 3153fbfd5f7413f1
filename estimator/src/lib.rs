//! Extended state observers per tilt plane and the yaw Kalman filter (paper Eq. 22-38 and 80).
//!
//! [`Estimator`] is the component: each control step it takes the measured
//! `[x, y, phi_x, phi_y, phi_z]` and the virtual torques applied over the last period, and returns
//! the estimated `q`, `q'` and the planes' total disturbances ([`EstimateOut`]).
//!
//! - [`eso`]: the ESO of Eq. 36-38, one 3-state chain per measured coordinate, two per plane;
//! - [`hold`]: its exact discretisation over a control period;
//! - [`kalman`]: the steady-state Kalman filter of the yaw plane (Eq. 20, Eq. 80).

#![warn(missing_docs)]

pub mod config;
pub mod error;
pub mod eso;
pub mod estimator;
pub mod hold;
pub mod kalman;

pub use config::EstimatorConfig;
pub use error::EstimatorError;
pub use estimator::{EstimateOut, Estimator};
