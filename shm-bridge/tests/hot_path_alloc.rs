//! probe
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use iceoryx2::prelude::*;

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! { static ON: Cell<bool> = const { Cell::new(false) }; }
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.with(|c| c.get()) { ALLOCS.fetch_add(1, Ordering::Relaxed); }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) { unsafe { System.dealloc(p, l) } }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.with(|c| c.get()) { ALLOCS.fetch_add(1, Ordering::Relaxed); }
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static A: Counting = Counting;

fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCS.load(Ordering::Relaxed);
    ON.with(|c| c.set(true));
    let r = f();
    ON.with(|c| c.set(false));
    (r, ALLOCS.load(Ordering::Relaxed) - before)
}

#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("probe.Payload")]
struct Payload { seq: u64, t: i64, q: [f64; 6] }

#[test]
fn probe() {
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let name: ServiceName = format!("probe/{}", std::process::id()).as_str().try_into().unwrap();
    let svc = node.service_builder(&name).publish_subscribe::<Payload>().open_or_create().unwrap();
    let publisher = svc.publisher_builder().create().unwrap();
    let subscriber = svc.subscriber_builder().create().unwrap();
    let p = Payload { seq: 0, t: 0, q: [1.0; 6] };
    const K: u64 = 1000;
    for _ in 0..100 {
        publisher.loan_uninit().unwrap().write_payload(p).send().unwrap();
        while subscriber.receive().unwrap().is_some() {}
    }
    let (_, a_loan_uninit) = count(|| for _ in 0..K { let s = publisher.loan_uninit().unwrap(); drop(s); });
    let (_, a_write_send) = count(|| for _ in 0..K { publisher.loan_uninit().unwrap().write_payload(p).send().unwrap(); while subscriber.receive().unwrap().is_some() {} });
    let (_, a_send_copy) = count(|| for _ in 0..K { publisher.send_copy(p).unwrap(); });
    let (_, a_recv) = count(|| for _ in 0..K { let _ = subscriber.receive().unwrap(); });
    let (_, a_recv_empty) = count(|| for _ in 0..K { let _ = subscriber.receive().unwrap(); });
    println!("hash={}", iceoryx2::service::port_factory::PortFactory::service_hash(&svc).as_str());
    std::process::Command::new("sh").arg("-c").arg("ls -la /dev/shm; ls -laR /tmp/iceoryx2").status().unwrap();
    println!("per {K}: loan_uninit(drop)={a_loan_uninit} loan_uninit+write+send+receive={a_write_send} send_copy={a_send_copy} receive={a_recv} receive_empty={a_recv_empty}");
}
