//! Simulator throughput: `paper-sim-smc-dob`, 20 s at 1 kHz, in-process, no trace.
//!
//! Runs the scenario repeatedly and prints the median, minimum and maximum wall time of
//! one run (the whole of `teleop::sim::run` plus the metrics of `summarize`) and the
//! x-real-time factor at the median and the minimum. Target: at least 1000x real time.
//!
//! `cargo bench --bench sim_throughput [-- RUNS]` (default 31 runs after 3 warm-ups).

use std::time::Instant;

use teleop::scenario::{self, Overrides};
use teleop::sim;

fn main() {
    let runs: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(31);
    let scenarios = [
        ("paper-sim-smc-dob", Overrides::default()),
        (
            "paper-sim-smc-dob",
            Overrides {
                rate_hz: Some(4000.0),
                ..Overrides::default()
            },
        ),
        ("paper-sim-smc-high", Overrides::default()),
        ("paper-exp-smc-dob", Overrides::default()),
    ];
    println!(
        "{:<20} {:>7} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "scenario", "rate", "sim s", "median ms", "min ms", "max ms", "x rt med", "x rt min"
    );
    for (name, overrides) in scenarios {
        let s = scenario::load(name, &overrides).expect("built-in scenario");
        let simulated_s = s.run.ticks as f64 * s.run.period_ns as f64 / 1e9;
        let once = || {
            let started = Instant::now();
            let run = sim::run(&s, None).expect("the scenario starts");
            let summary = sim::summarize(&s, &run);
            let wall = started.elapsed().as_secs_f64();
            assert!(summary.completed);
            std::hint::black_box(summary);
            wall
        };
        for _ in 0..3 {
            once();
        }
        let mut walls: Vec<f64> = (0..runs).map(|_| once()).collect();
        walls.sort_by(f64::total_cmp);
        let (min, median, max) = (walls[0], walls[walls.len() / 2], walls[walls.len() - 1]);
        println!(
            "{:<20} {:>7} {:>7} {:>10.2} {:>10.2} {:>10.2} {:>10.0} {:>10.0}",
            name,
            s.run.rate_hz,
            simulated_s,
            median * 1e3,
            min * 1e3,
            max * 1e3,
            simulated_s / median,
            simulated_s / min
        );
    }
}
