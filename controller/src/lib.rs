//! HSMC-ESO with the ECBF-QP safety filter, LQG yaw, PD-ESO and LQR-3D (paper Sections 3.2-3.4
//! and 4).
//!
//! [`Controller`] is the component: built from a [`ControllerConfig`] (the scenario's
//! `[controller]` table), it maps an [`Estimate`] and a [`Reference`] to a [`Command`] each
//! step. The modules, one job each:
//! - [`hsmc`]: hierarchical sliding mode control per plane (Eq. 39-50);
//! - [`pd`]: the PD-ESO baseline (Eq. 95-96);
//! - [`lqr3d`]: the LQR-3D baseline (Eq. 97-98);
//! - [`yaw`]: LQG yaw with integral action (Eq. 79-81);
//! - [`ecbf`]: the exponential CBFs on the tilt (the paper's cone, our polygon with braking)
//!   and the robust margin (Eq. 58-78);
//! - [`qp`]: the safety filter QP over the three virtual torques (Eq. 59-60);
//! - `active_set`: that QP solved exactly by the dual active-set method;
//! - [`safety`]: the barrier and its QP as one filter of any command;
//! - [`torque`]: `tau = Omega tau_v` (Eq. 13) and the wheel torque limit;
//! - [`plane`]: each tilt plane's errors and sign convention;
//! - [`sampled`]: checks that continuous-time gains survive the control period;
//! - [`upright`]: a plane law's linearised closed loop at upright and its poles.

#![warn(missing_docs)]

mod active_set;
pub mod config;
pub mod controller;
pub mod ecbf;
pub mod error;
pub mod hsmc;
pub mod io;
pub mod lqr3d;
pub mod pd;
pub mod plane;
pub mod qp;
pub mod safety;
pub mod sampled;
pub mod torque;
pub mod upright;
pub mod yaw;

pub use config::{ControllerConfig, Law};
pub use controller::Controller;
pub use error::ControlError;
pub use io::{Command, Estimate, Reference, flags};
