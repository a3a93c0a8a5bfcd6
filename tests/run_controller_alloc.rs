//! The controller process's cycle allocates nothing in steady state: receiving the
//! master and plant streams from shared memory, the delay emulation, the SMC-DOB step and
//! publishing the torque and the force feedback, counted by a per-thread counting
//! allocator over 3000 ticks with real iceoryx2 peers in the same process.
//!
//! Its own test binary: the global allocator below counts for this file only.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rt_core::{JointState, MasterSample, Vector};
use shm_bridge::{Bridge, Instance, MasterCommand, Message, SlaveState, TorqueCommand};
use teleop::process::controller::ControllerCycle;
use teleop::scenario::{self, Overrides};

struct CountingAllocator;

thread_local! {
    // const-initialised, no destructor: touching it from inside the allocator is safe.
    static ALLOCATIONS_ON_THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

fn count_one() {
    let _ = ALLOCATIONS_ON_THIS_THREAD.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator; counting has no effect on the memory.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count_one();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations_on_this_thread() -> u64 {
    ALLOCATIONS_ON_THIS_THREAD.with(Cell::get)
}

#[test]
fn the_counter_sees_an_allocation() {
    let before = allocations_on_this_thread();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations_on_this_thread() > before);
    drop(v);
}

#[test]
fn the_controller_cycle_allocates_nothing_in_steady_state() {
    // The pipeline's delay line (16384 slots, about 1 MB) is built on the stack before it
    // is boxed; unoptimised builds copy it more than once, more than a test thread's 2 MB.
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(steady_state)
        .expect("test thread")
        .join()
        .expect("no panic");
}

fn steady_state() {
    let sc = scenario::load("paper-sim-smc-dob", &Overrides::default()).expect("built-in");
    let name = format!("t-ctl-alloc-{}", std::process::id());
    let instance = Instance::new(&name).expect("valid name");
    let period = sc.run.period_ns;
    {
        // The plant's and the master's ends of the streams, in this process.
        let peers = Bridge::open(&instance, "peers").expect("node");
        let mut cycle = ControllerCycle::new(&sc, &instance, 0, 20).expect("controller cycle");
        let state_tx = peers.publisher::<SlaveState<2>>().expect("service");
        let master_tx = peers.publisher::<MasterCommand<2>>().expect("service");
        let torque_rx = peers.subscriber::<TorqueCommand<2>>().expect("service");

        let mut run = |k: u64| {
            let t_s = k as f64 * period as f64 * 1e-9;
            let q = Vector::<2>::new(0.5 * t_s.sin(), 0.5 * t_s.sin());
            let mut m = MasterCommand::from_sample(&MasterSample::at_rest(q));
            m.set_stamp(k, k as i64 * period);
            master_tx.send_as_is(m).expect("send");
            let mut s = SlaveState::from_state(&JointState::at_rest(q * 0.99), &Vector::zeros());
            s.set_stamp(k, k as i64 * period);
            state_tx.send_as_is(s).expect("send");
            let before = allocations_on_this_thread();
            let row = cycle.step(k).expect("fresh peers");
            let allocated = allocations_on_this_thread() - before;
            let tau = torque_rx.receive().expect("receive").expect("a torque");
            assert_eq!(tau.answers_seq, k);
            (row.expect("a state").k, allocated)
        };
        // Warm-up: the first ticks may touch lazily initialised iceoryx2 state.
        for k in 0..100 {
            run(k);
        }
        // Past the 1 s delay, so the delay line wraps and evicts as in a long run.
        let mut total = 0;
        for k in 100..3000 {
            let (row_k, allocated) = run(k);
            assert_eq!(row_k, k);
            total += allocated;
        }
        assert_eq!(
            total, 0,
            "the controller cycle allocated {total} times in 2900 ticks"
        );
        assert_eq!(cycle.stale_states(), 0);
        assert_eq!(cycle.master_link().1, 0);
    }
    instance.remove().expect("cleanup");
    assert!(instance.leftover_files().is_empty());
}
