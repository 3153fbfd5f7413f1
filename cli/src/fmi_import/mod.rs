//! FMI 3.0 Co-Simulation FMUs as components of the lockstep (`[plant] fmu`, `[controller] fmu`),
//! through `fmi-rs` (from FMPy's authors):
//!
//! - [`archive`] unpacks an FMU and refuses, before any process starts, one that the
//!   lockstep cannot step (not a zip, not FMI 3.0, Model Exchange only, no binary for this
//!   platform, clocks or event mode needed), naming the FMU and the cause;
//! - [`variables`] finds the variables a component maps to its signals, with their causality;
//! - [`crash`] names the FMU on stderr when its code crashes the process inside an fmi3 call;
//! - [`python`] gives a pythonfmu3 FMU the libpython it needs;
//! - [`instance`] instantiates, initialises and steps a checked FMU;
//! - [`plant`] is the plant stage that steps an FMU at one control period per lockstep step;
//! - [`controller`] is a controller of the protocol that steps an FMU likewise.

pub mod archive;
pub mod controller;
pub mod crash;
pub mod instance;
pub mod plant;
pub mod python;
pub mod variables;
