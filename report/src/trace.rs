//! The time series of one run, collected through the lockstep's [`SampleSink`].

use samples::Sample;
use samples::{Command, Estimate, Event, PlantTruth, Reference};
use sim::lockstep::SampleSink;
use std::any::Any;

/// Every truth, reference, estimate, command and event sample of one run, in lockstep order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunTrace {
    /// Plant truth of each step (`q`, `q'`, applied wheel torques, push, true disturbance).
    pub truth: Vec<PlantTruth>,
    /// Reference of each step.
    pub reference: Vec<Reference>,
    /// Estimate of each step (the ESO's states and total-disturbance estimates).
    pub estimate: Vec<Estimate>,
    /// Command of each step (none for the last step, which only measures).
    pub command: Vec<Command>,
    /// Events (refusals, fallbacks, swaps, deadline misses).
    pub events: Vec<Event>,
}

impl RunTrace {
    /// An empty trace.
    pub fn new() -> Self {
        Self::default()
    }

    /// For each truth sample, the reference the supervisor scored it against: the one of the
    /// same step, or else the latest earlier one (a deadline miss in the co-simulation, where the
    /// supervisor holds the last reference likewise, starting from the default sample).
    pub fn scored_pairs(&self) -> impl Iterator<Item = (&PlantTruth, Reference)> {
        let mut next = 0;
        let mut held = Reference::default();
        self.truth.iter().map(move |truth| {
            while let Some(r) = self.reference.get(next) {
                if r.header.step > truth.header.step {
                    break;
                }
                held = *r;
                next += 1;
            }
            (truth, held)
        })
    }

    /// How many commands carry any of the bits of `flag` (`bus::samples::command_flags`).
    pub fn commands_flagged(&self, flag: u64) -> usize {
        self.command.iter().filter(|c| c.flags & flag != 0).count()
    }

    /// The least clearance of the ball's footprint from the movers' discs alone over the run
    /// (ball centre to disc, footprint subtracted; `min_clearance_m` also counts the furniture)
    /// \[m\]: infinite without movers.
    pub fn mover_clearance(&self, scenario: &sim::Scenario) -> f64 {
        let Some(config) = &scenario.planner else { return f64::INFINITY };
        let mut least = f64::INFINITY;
        for truth in &self.truth {
            for m in &config.movers {
                let c = m.at(truth.header.sim_time, &config.map).centre;
                let d = (truth.q[0] - c[0]).hypot(truth.q[1] - c[1]) - m.radius;
                least = least.min(d - config.footprint_radius);
            }
        }
        least
    }

    /// Simulated time of the last truth sample \[s\] (0 for an empty trace).
    pub fn end_time(&self) -> f64 {
        self.truth.last().map_or(0.0, |t| t.header.sim_time)
    }
}

impl SampleSink for RunTrace {
    fn record<T: Sample>(&mut self, sample: &T) {
        let any = sample as &dyn Any;
        if let Some(s) = any.downcast_ref::<PlantTruth>() {
            self.truth.push(*s);
        } else if let Some(s) = any.downcast_ref::<Reference>() {
            self.reference.push(*s);
        } else if let Some(s) = any.downcast_ref::<Estimate>() {
            self.estimate.push(*s);
        } else if let Some(s) = any.downcast_ref::<Command>() {
            self.command.push(*s);
        } else if let Some(s) = any.downcast_ref::<Event>() {
            self.events.push(*s);
        }
    }
}

/// Two sinks fed the same samples in the same order (`first` before `second`), e.g. the
/// report's [`RunTrace`] beside the MCAP recorder or a progress bar. Nest for more.
#[derive(Clone, Debug, Default)]
pub struct Tee<A, B> {
    /// Receives each sample first.
    pub first: A,
    /// Receives each sample second.
    pub second: B,
}

impl<A, B> Tee<A, B> {
    /// Both sinks.
    pub fn new(first: A, second: B) -> Self {
        Self { first, second }
    }
}

impl<A: SampleSink, B: SampleSink> SampleSink for Tee<A, B> {
    fn record<T: Sample>(&mut self, sample: &T) {
        self.first.record(sample);
        self.second.record(sample);
    }
}
