//! The control step allocates nothing once the controller is built: the barrier's rows and the
//! QP's data are overwritten in place and the exact solver (`controller::qp`) works in
//! fixed-size arrays (a global allocator that counts, over 1,000 steps with the QP active and
//! 1,000 idle, and 1,000 steps of HSMC-ESO under `[safety] filter = "tilt+obstacles"` with the
//! obstacle rows binding). Clarabel, asked only when the exact solver finds no answer (an
//! infeasible QP), allocates once per solve: its timers' map (`clarabel::timers`, the
//! "IP iteration" timer's sub-timers re-made by `Timers::reset_timer("solve")`).

use controller::config::{SafetyConfig, SafetyMode};
use controller::io::HalfPlane;
use controller::safety::TiltFilter;
use controller::{Controller, ControllerConfig, Estimate, Law, Reference, flags};
use model::Params;
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;
use std::sync::Mutex;

/// The system allocator, counting every allocation and reallocation.
#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Held by each test while it counts: the count is the whole process's, and tests run on
/// threads of their own.
static COUNTING: Mutex<()> = Mutex::new(());

/// Allocations and reallocations since `region` began.
fn allocated(region: &Region<'_, System>) -> u64 {
    let change = region.change();
    (change.allocations + change.reallocations) as u64
}

/// Allocations made by 1,000 steps of HSMC-ESO at `est`, and whether its QP was active.
fn allocations(est: &Estimate) -> (u64, bool) {
    let config = ControllerConfig { law: Law::HsmcEso, ..ControllerConfig::default() };
    let mut c = Controller::new(&Params::default(), &config, 1e-3).expect("controller");
    let reference = Reference::default();
    let first = c.step(est, &reference).expect("step");
    let region = Region::new(GLOBAL);
    for _ in 0..1000 {
        std::hint::black_box(c.step(std::hint::black_box(est), &reference).expect("step"));
    }
    (allocated(&region), first.flags & flags::QP_ACTIVE != 0)
}

#[test]
fn a_thousand_steps_allocate_nothing_with_the_qp_active_or_idle() {
    let _alone = COUNTING.lock().unwrap();
    let leaning = Estimate {
        q: [0.0, 0.0, 0.08, 0.05, 0.0],
        dq: [0.0, 0.0, 0.6, 0.5, 0.0],
        disturbance: [0.0, 4.0, 0.0, 4.0],
    };
    let (active, qp) = allocations(&leaning);
    assert!(qp, "the QP must be active at this estimate");
    let (idle, qp) = allocations(&Estimate::default());
    assert!(!qp);
    assert_eq!((active, idle), (0, 0), "allocations over 1,000 steps: QP active, idle");
}

#[test]
fn a_thousand_steps_under_the_tilt_and_obstacle_filter_allocate_nothing() {
    let _alone = COUNTING.lock().unwrap();
    let config = ControllerConfig { law: Law::HsmcEso, ..ControllerConfig::default() };
    let params = Params::default();
    let safety = SafetyConfig { filter: SafetyMode::TiltObstacles, ..SafetyConfig::default() };
    let mut filter = TiltFilter::of_run(&params, &config, &safety).unwrap().expect("a filter");
    let mut c = Controller::new(&params, &config, 1e-3).expect("controller");
    let walls = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]].map(|normal| HalfPlane {
        normal,
        offset: 0.1,
        speed: 0.0,
    });
    // Leaning out of the cone and moving at a wall: tilt and obstacle rows bind.
    let est = Estimate {
        q: [0.0, 0.0, 0.08, 0.05, 0.0],
        dq: [0.3, 0.0, 0.6, 0.5, 0.0],
        disturbance: [0.0, 4.0, 0.0, 4.0],
    };
    let reference = Reference::default();
    let mut step = || {
        let command = c.step(&est, &reference).expect("step");
        filter.filter_command(&est, &walls, &command.tau_v)
    };
    let first = step();
    assert!(first.flags & flags::SAFETY_FILTERED != 0, "{first:?}");
    assert!(first.rows.mask >> 32 != 0, "an obstacle row binds: {:?}", first.rows);
    let region = Region::new(GLOBAL);
    for _ in 0..1000 {
        std::hint::black_box(step());
    }
    assert_eq!(allocated(&region), 0, "allocations over 1,000 steps");
}
