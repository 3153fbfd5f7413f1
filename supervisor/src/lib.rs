//! The `ballbot` supervisor: the multi-process lockstep (`cosim`), the component processes'
//! roles (`role`; the `cli` crate's `ballbot node` runs them), the plant's actuation and the
//! catch-up of a restarted process, deadlines, faults and hot-swap. It records and shows nothing itself: a
//! run's samples go to the caller's [`sim::lockstep::SampleSink`] (the `cli` crate's MCAP and
//! Rerun sinks).

pub use bus::affinity;
pub mod actuation;
pub mod catch_up;
pub mod cosim;
pub mod role;
