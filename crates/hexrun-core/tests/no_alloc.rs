//! No heap allocation inside a step: a counting global allocator watches `Simulator::step`.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{Impulse, ModelParams, SimConfig, Simulator, Terrain};
use std::alloc::{GlobalAlloc, Layout, System};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_does_not_allocate() {
    let mut p = ModelParams::with(0.5, 0.175 * PI, 0.1);
    p.slip.enabled = true;
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let terrain = Terrain::Steps { edges: vec![3.0, 6.0], heights: vec![0.2, 0.0] };
    let mut sim = Simulator::with_config(p, terrain, SimConfig::default()).unwrap();
    sim.add_impulse(Impulse { magnitude: 0.5, direction: 1.0, start: 2.0, duration: 0.3 }).unwrap();
    sim.restore(&o.state);
    let mut events = 0;
    let ff = sim.params().feedforward();
    let before = ALLOCS.load(Ordering::SeqCst);
    // 10 time units: over both edges and through the impulse (this jittering controller, with
    // the friction cone enforced, falls soon after).
    for k in 0..200 {
        // A controller changing the pattern every step.
        let mut f = ff;
        f.frequency += 0.01 * (k % 3) as f64;
        f.phi0 += 0.02 * (k % 2) as f64;
        sim.set_feedforward(f).unwrap();
        sim.step(0.05);
        events += sim.events().len();
        let snap = sim.snapshot();
        sim.restore(&snap);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(events > 50, "events were located ({events}; {:?} at {})", sim.failure(), sim.time());
    assert!(sim.failure().is_none(), "{:?} at t = {}", sim.failure(), sim.time());
    assert_eq!(after - before, 0, "heap allocations while stepping");
}
