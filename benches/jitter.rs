//! Jitter benchmark: the executor running an SMC-DOB step at 1 kHz and 4 kHz for a fixed
//! number of cycles, printing wake-up lateness, compute time and period percentiles and
//! the overrun count.
//!
//! The step is what one controller tick does, plus a plant: push the master sample into
//! the delay line and read the delayed reference (`rt_core::DelayLine`, 0.6 s), one
//! `rt_core::SmcDob::step` on the paper's two-link arm (eq. 14 with the observer update,
//! eqs. 11-13), one forward-Euler plant step with the arm's forward dynamics (a second
//! M^-1 solve, standing in for the sensor read of a real controller), and one telemetry
//! push to the non-real-time thread.
//!
//! `cargo bench --bench jitter` (SCHED_FIFO 80 where permitted; `JITTER_PRIORITY=0` for a
//! normal thread, `JITTER_CPU=1` to pin).

use std::f64::consts::TAU;

use rt_core::{
    Controller, DelayLine, Dynamics, JointState, MasterSample, Matrix, SmcDob, SmcGains, Switching,
    TorqueLimit, TwoLinkArm, Vector,
};
use teleop::executor::{
    CycleControl, CycleHistogram, Executor, ExecutorConfig, ExecutorReport, TelemetryQueue,
};

const DELAY_NS: i64 = 600_000_000;
/// Enough for 0.6 s at 4 kHz (2400 samples) with margin.
const LINE_CAP: usize = 4096;

fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn run(rate_hz: u32, cycles: u64) -> ExecutorReport {
    let priority = match env_number::<u8>("JITTER_PRIORITY") {
        Some(0) => None,
        Some(p) => Some(p),
        None => Some(80),
    };
    let cfg = ExecutorConfig {
        priority,
        cpu: env_number("JITTER_CPU"),
        cycles: Some(cycles),
        ..ExecutorConfig::new(rate_hz)
    };
    let period_ns = cfg.period_ns();
    let dt_s = period_ns as f64 * 1e-9;
    let arm = TwoLinkArm::PAPER;
    let gains = SmcGains {
        lambda: Vector::<2>::new(150.0, 150.0),
        switching_gain: 0.2,
        switching: Switching::Saturation { boundary: 0.05 },
    };
    let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
    let mut controller = SmcDob::new(arm, gains, x, dt_s, TorqueLimit::off())
        .expect("the paper's SMC-DOB parameters are valid");
    let mut state = JointState::at_rest(Vector::<2>::zeros());
    controller.reset(&state);
    let mut line = Box::new(
        DelayLine::<MasterSample<2>, LINE_CAP>::new(
            MasterSample::at_rest(Vector::<2>::zeros()),
            DELAY_NS,
            period_ns,
        )
        .expect("LINE_CAP covers 0.6 s at 4 kHz"),
    );
    let mut queue: Box<TelemetryQueue<[f64; 4], 1024>> = Box::new(TelemetryQueue::new());
    let mut checksum = 0.0;

    let report = Executor::new(cfg)
        .expect("valid bench config")
        .run_with_telemetry(
            &mut queue,
            |sample| checksum += sample[0],
            |cycle, tx| {
                let t_ns = cycle.slot as i64 * period_ns;
                let w = TAU * 0.5;
                let t = t_ns as f64 * 1e-9;
                let (s, c) = (w * t).sin_cos();
                let master = MasterSample {
                    q: Vector::<2>::new(0.5 * s, 0.3 * c),
                    qd: Vector::<2>::new(0.5 * w * c, -0.3 * w * s),
                    qdd: Vector::<2>::new(-0.5 * w * w * s, -0.3 * w * w * c),
                };
                let _ = line.push(t_ns, master);
                let reference = line.sample_at(t_ns - DELAY_NS);
                let out = controller.step(&state, &reference);
                if let Some(qdd) = arm.acceleration(&state.q, &state.qd, &out.tau) {
                    state.qd += qdd * dt_s;
                    state.q += state.qd * dt_s;
                }
                let _ = tx.push([out.tau[0], out.tau[1], out.e[0], out.e[1]]);
                CycleControl::Continue
            },
        )
        .expect("the bench run completes");
    std::hint::black_box(checksum);
    report
}

fn line(name: &str, h: &CycleHistogram) {
    let s = h.summary_us();
    println!(
        "  {name:<18} min {:>8.2}  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  p99.99 {:>8.2}  max {:>9.2}  (us)",
        s.min, s.p50, s.p99, s.p999, s.p9999, s.max
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument selects one rate.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    for (rate_hz, cycles) in [(1_000u32, 5_000u64), (4_000, 20_000)] {
        let name = format!("jitter_{}khz", rate_hz / 1_000);
        if filter.as_deref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let r = run(rate_hz, cycles);
        println!(
            "{name}: {} cycles at {rate_hz} Hz, {}; overruns {} ({} periods skipped), \
             telemetry lost {}, clamped {}",
            r.cycles,
            r.rt.describe(),
            r.overruns,
            r.skipped_periods,
            r.telemetry_lost,
            r.clamped_samples()
        );
        line("wake-up lateness", &r.wakeup);
        line("compute (step)", &r.compute);
        line("period", &r.period);
    }
}
