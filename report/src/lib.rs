//! The reports: of a comparison run, the time series of each controller's run, the paper's
//! Table 2 criteria and figures, written as a folder of Markdown, CSV, JSON, SVG and PNG; of a
//! sweep, the distribution of each metric over its runs.
//!
//! - [`trace`]: a [`sim::lockstep::SampleSink`] that keeps truth, reference, estimate and command
//!   of every step ([`RunTrace`]), and [`Tee`] to attach it beside other sinks;
//! - [`metrics`]: ISE, ITSE, IAE, ITAE (the same accumulator as `sim::metrics`), tilt, arrival
//!   and torque figures of one trace;
//! - [`table`]: Table 2 laid out as the paper's (Markdown and CSV);
//! - [`map`]: the scenario's map and obstacles (raw and inflated) for the trajectory figures;
//! - [`slow_reference`]: the non-optimal comparison reference of Figure 9;
//! - [`plot`]: figures of stacked panels drawn with plotters into SVG and PNG;
//! - [`figures`]: the paper's Figures 5 to 18 from the traces;
//! - [`movers_figure`]: the paths and movers of a movers sweep's seeds;
//! - [`folder`]: writes the whole report folder;
//! - [`quantiles`]: a metric's distribution over a sweep's runs.

pub mod figures;
pub mod folder;
pub mod map;
pub mod metrics;
pub mod movers_figure;
pub mod plot;
pub mod quantiles;
pub mod slow_reference;
pub mod table;
pub mod trace;

pub use folder::{ControllerRun, Variant, write_report};
pub use metrics::RunMetrics;
pub use quantiles::Quantiles;
pub use trace::{RunTrace, Tee};
