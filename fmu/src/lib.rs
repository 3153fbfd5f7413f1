//! The ballbot plant as an FMI 3.0 Co-Simulation FMU: the same `plant::Plant` the plant process
//! steps (RK4 of the 3D model, Eq. 9), behind the fmi3 C functions.
//!
//! Built as a shared library (`cdylib`, the FMU's binary) and as a Rust library (`rlib`) that
//! `ballbot fmu export` uses to write the model description from the same variable table.
//!
//! - [`variables`] has the variables (names, units, causality), one table for both sides;
//! - [`description`] writes `modelDescription.xml`;
//! - [`instance`] is the Co-Simulation state machine around the plant;
//! - [`logger`] holds the importer's logger and the log categories;
//! - [`exports`] has every fmi3 function.

pub mod description;
pub mod exports;
pub mod instance;
pub mod logger;
pub mod variables;

/// The model identifier: the binary's file name in the FMU is `<this>.so`.
pub const MODEL_IDENTIFIER: &str = "ballbot_plant";

/// The instantiation token, which ties a model description to this binary.
pub const INSTANTIATION_TOKEN: &str = concat!("{ballbot-plant-", env!("CARGO_PKG_VERSION"), "}");

/// The fixed internal step \[s\]: one RK4 step of the plant, the control period of every
/// scenario under `scenarios/` (`control_period_s = 0.001`).
pub const INTERNAL_STEP: f64 = 1e-3;
