//! The control step allocates nothing of its own once the controller is built: the barrier's
//! rows and the QP's data are overwritten in place (a global allocator that counts, over 1,000
//! steps with the QP active and 1,000 idle). Clarabel's solve itself allocates once (the map of
//! its timers, `clarabel::timers`, made anew per solve), so a step whose QP is solved allocates
//! exactly that once.

use controller::{Controller, ControllerConfig, Estimate, Law, Reference, flags};
use model::Params;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

/// The system allocator, counting every allocation and reallocation.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by 1,000 steps of HSMC-ESO at `est`, and whether its QP was active.
fn allocations(est: &Estimate) -> (u64, bool) {
    let config = ControllerConfig { law: Law::HsmcEso, ..ControllerConfig::default() };
    let mut c = Controller::new(&Params::default(), &config, 1e-3).expect("controller");
    let reference = Reference::default();
    let first = c.step(est, &reference).expect("step");
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..1000 {
        std::hint::black_box(c.step(std::hint::black_box(est), &reference).expect("step"));
    }
    (ALLOCATIONS.load(Ordering::Relaxed) - before, first.flags & flags::QP_ACTIVE != 0)
}

#[test]
fn a_thousand_steps_allocate_nothing_with_the_qp_active_or_idle() {
    let leaning = Estimate {
        q: [0.0, 0.0, 0.08, 0.05, 0.0],
        dq: [0.0, 0.0, 0.6, 0.5, 0.0],
        disturbance: [0.0, 4.0, 0.0, 4.0],
    };
    let (active, qp) = allocations(&leaning);
    assert!(qp, "the QP must be active at this estimate");
    let (idle, qp) = allocations(&Estimate::default());
    assert!(!qp);
    assert_eq!((active, idle), (1000, 0), "allocations over 1,000 steps: QP active, idle");
}
