//! The in-process runner: balancing and tracking work, and a run repeats bit for bit.

use samples::Sample;
use samples::Value;
use sim::Scenario;
use sim::lockstep::{SampleSink, run_in_process};
use std::path::Path;

/// Collects every sample as (type, field bits).
#[derive(Default)]
struct Collect(Vec<(&'static str, Vec<u64>)>);

impl SampleSink for Collect {
    fn record<T: Sample>(&mut self, sample: &T) {
        let mut bits = Vec::new();
        sample.visit(&mut |_, v| match v {
            Value::U64(x) => bits.push(x),
            Value::F64(x) => bits.push(x.to_bits()),
            Value::F64s(xs) => bits.extend(xs.iter().map(|x| x.to_bits())),
            Value::U64s(xs) => bits.extend_from_slice(xs),
            Value::Text(t) => bits.extend(t.bytes().map(u64::from)),
        });
        self.0.push((T::TYPE_NAME, bits));
    }
}

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    Scenario::load(&path).unwrap()
}

#[test]
fn balance_scenario_settles_upright_in_place() {
    let mut s = scenario("balance.toml");
    s.duration_s = 10.0;
    let summary = run_in_process(&s, &mut sim::lockstep::Discard).unwrap();
    assert_eq!(summary.steps, 10_000);
    assert!(summary.max_tilt_rad < 0.08, "max tilt {}", summary.max_tilt_rad);
    assert_eq!(summary.faults, 0);
}

#[test]
fn two_in_process_runs_are_bit_identical() {
    let mut s = scenario("balance.toml");
    s.duration_s = 1.0;
    let (mut a, mut b) = (Collect::default(), Collect::default());
    run_in_process(&s, &mut a).unwrap();
    run_in_process(&s, &mut b).unwrap();
    assert_eq!(a.0.len(), b.0.len());
    assert!(a.0 == b.0, "samples differ");
    // One tick, measurement, truth, estimate, reference per step, one command per step but the last.
    let count = |name| a.0.iter().filter(|(n, _)| *n == name).count();
    assert_eq!(count("ballbot.Tick"), 1001);
    assert_eq!(count("ballbot.Command"), 1000);
}

/// Issue 27: in process a step is late by its injected delays, in simulated terms, not by the
/// wall time it took; a deadline of 1 ns, which every real step overruns, misses nothing and
/// the run repeats bit for bit. Asked for, the wall-clock deadline misses nearly every step,
/// and a slow fault sleeps.
#[test]
fn in_process_deadlines_are_simulated_unless_the_wall_clock_is_asked_for() {
    let mut s = scenario("balance.toml");
    s.duration_s = 0.2;
    s.timing.step_deadline_ms = 1e-6;
    let (mut a, mut b) = (Collect::default(), Collect::default());
    let first = run_in_process(&s, &mut a).unwrap();
    run_in_process(&s, &mut b).unwrap();
    assert_eq!((first.deadline_misses, first.faults), (0, 0));
    assert!(a.0 == b.0, "samples differ");

    let text = "[[faults]]\nstep = 50\nkind = \"slow\"\nms = 150.0\n\
                [[faults]]\nstep = 60\nkind = \"slow\"\nms = 50.0\n";
    let mut slow: Scenario = Scenario::parse(
        &format!("name = \"slow\"\nduration_s = 0.2\n[timing]\nstep_deadline_ms = 100.0\n{text}"),
        Path::new("slow.toml"),
    )
    .unwrap();
    let started = std::time::Instant::now();
    let summary = run_in_process(&slow, &mut sim::lockstep::Discard).unwrap();
    assert_eq!(summary.deadline_misses, 1, "150 ms > 100 ms at step 50, 50 ms at step 60 is in");
    assert!(started.elapsed().as_secs_f64() < 0.15, "no fault sleeps in simulated terms");

    slow.timing.in_process_wall_deadline = true;
    let started = std::time::Instant::now();
    let summary = run_in_process(&slow, &mut sim::lockstep::Discard).unwrap();
    assert!(started.elapsed().as_secs_f64() >= 0.2, "both slow faults slept");
    assert_eq!(summary.deadline_misses, 1);
    s.timing.in_process_wall_deadline = true;
    let wall = run_in_process(&s, &mut sim::lockstep::Discard).unwrap();
    assert!(wall.deadline_misses > 150, "{} of 200 steps over 1 ns", wall.deadline_misses);
}

/// A built-in law handed to [`sim::lockstep::run_hosting`] as the run's own controller runs as
/// the scenario's law does, bit for bit; one whose step fails ends the run with its error at
/// that step (nothing restarts a hosted controller), after the fault's event.
#[test]
fn a_hosted_controller_runs_as_the_scenarios_law_and_its_failure_ends_the_run() {
    use sim::lockstep::{Hosted, RunError, run_hosting};
    use sim::reference::ReferenceSource;
    use sim::stages::{ControllerStage, HostedController, StageError};
    let mut s = scenario("balance.toml");
    s.duration_s = 1.0;
    let law = s.controller.config.law;
    let stage = || ControllerStage::new(&s, law, samples::InstanceId::FIRST_CONTROLLER).unwrap();
    let plan = || ReferenceSource::plan(&s).unwrap();
    let (mut own, mut built_in) = (Collect::default(), Collect::default());
    let hosted = Hosted { controller: Box::new(stage()), describe: "own".into() };
    let summary = run_hosting(&s, plan(), Some(hosted), &mut own).unwrap();
    run_in_process(&s, &mut built_in).unwrap();
    assert_eq!(summary.controller, "own");
    assert!(own.0 == built_in.0, "samples differ");

    /// The law until step 300, then a failure.
    struct FailsAt300(ControllerStage);
    impl HostedController for FailsAt300 {
        fn instance(&self) -> samples::InstanceId {
            self.0.instance()
        }
        fn take_over(
            &mut self,
            e: &samples::Estimate,
            r: &samples::Reference,
            applied: &[f64; 3],
        ) -> Result<(), StageError> {
            self.0.take_over(e, r, applied)
        }
        fn command(
            &mut self,
            e: &samples::Estimate,
            r: &samples::Reference,
            applied: &[f64; 3],
        ) -> Result<samples::Command, StageError> {
            if e.header.step == 300 {
                return Err(StageError::Hosted("boom".into()));
            }
            HostedController::command(&mut self.0, e, r, applied)
        }
    }
    let hosted = Hosted { controller: Box::new(FailsAt300(stage())), describe: "own".into() };
    let mut failed = Collect::default();
    match run_hosting(&s, plan(), Some(hosted), &mut failed) {
        Err(RunError::Ended { summary, source }) => {
            assert!(matches!(*source, RunError::Stage { step: 300, .. }), "{source}");
            assert_eq!(summary.steps, 300);
            assert!(source.to_string().contains("boom"), "{source}");
        }
        other => panic!("expected the run to end at step 300, got {other:?}"),
    }
    assert_eq!(failed.0.last().map(|(name, _)| *name), Some("ballbot.Event"), "the fault's event");
}
