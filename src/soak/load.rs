//! The soak's CPU load: busy threads at normal priority (SCHED_OTHER), floating-point
//! work touching a 4 MiB buffer each, so that caches and the memory bus are contended too.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// The CPU-load generator: busy threads at normal priority until dropped.
pub struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<u64>>,
}

impl Load {
    /// Starts `n` busy threads.
    ///
    /// # Errors
    /// The OS error if a thread cannot be started (the ones already started are stopped).
    pub fn start(n: usize) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let mut load = Load {
            stop: stop.clone(),
            threads: Vec::with_capacity(n),
        };
        for i in 0..n {
            let stop = stop.clone();
            let t = std::thread::Builder::new()
                .name(format!("soak-load-{i}"))
                .spawn(move || burn(&stop))?;
            load.threads.push(t);
        }
        Ok(load)
    }

    /// Stops and joins the threads; returns the work units they did.
    pub fn stop(mut self) -> u64 {
        self.join()
    }

    fn join(&mut self) -> u64 {
        self.stop.store(true, Ordering::SeqCst);
        self.threads.drain(..).map(|t| t.join().unwrap_or(0)).sum()
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.join();
    }
}

/// Floating-point work over a 4 MiB buffer until `stop`.
fn burn(stop: &AtomicBool) -> u64 {
    let mut buf = vec![1.0f64; 512 * 1024];
    let mut units = 0u64;
    let mut x = 1.000_001f64;
    while !stop.load(Ordering::Relaxed) {
        for v in buf.iter_mut() {
            x = (x * 1.000_000_1).sin().abs() + 1.0;
            *v = *v * 0.5 + x;
        }
        units += 1;
    }
    std::hint::black_box(&buf);
    units
}
