//! Jitter benchmark: the controller process's own tick, [`ControllerCycle::step`], in the
//! real executor at 1 kHz and 4 kHz for a fixed number of cycles, against in-process
//! iceoryx2 peers; prints wake-up lateness, compute time and period percentiles and the
//! overrun count.
//!
//! The cycle is the default scenario's (`teleop::sim::DEFAULT_SCENARIO`, loaded as the
//! processes load it, `--rate-hz 4000` for the second run), and then the 6-joint
//! `puma560-smc-dob`'s on its own 4 kHz, built by
//! [`ControllerCycle::new`] exactly as `teleop controller` builds it: iceoryx2 receive of
//! the master commands and the newest plant state, the slave-side safety pipeline
//! (sample guards, delay line keyed by tick time, watchdogs, torque sanitizer), the
//! scenario's SMC-DOB (its switching function and torque limit), and the publication of
//! `TorqueCommand` and `ForceFeedback`. Its ports are connected before the first cycle
//! ([`ControllerCycle::connect`]), as the process does.
//!
//! The peers run in the same thread, in each cycle just before `step(k)`: the "plant"
//! takes the newest torque, integrates the scenario's true arm with its disturbance
//! (`plant_sim::Plant`, the scenario's RK4 sub-steps) to `t_k` and publishes
//! `SlaveState(seq = k)`; the "master" publishes `MasterCommand(seq = k)` from the
//! scenario's trajectory; the force feedback is drained. One thread, because the state of
//! tick `k` must be there before the controller's cycle `k` (the processes get this from
//! the controller's quarter-period offset) and a second busy thread would compete with the
//! measured one for this machine's two cores; the price is that the executor's compute
//! time includes the peers' work, so `step(k)` is also timed on its own (`step alone`).
//! As in `teleop controller`, the step's row is pushed to the executor's telemetry queue
//! (the monitor thread counts the rows instead of writing `controller.csv`). The whole
//! cycle, peers included, allocates nothing: a counting global allocator
//! (`alloc_probe`, as in `tests/run_controller_alloc.rs`) counts the cycle thread's
//! allocations in every cycle, and the bench fails on any.
//!
//! The overrun policy is the executor's default (warn and count), not the process's
//! escalation to the safe stop, so that a host stall does not change the measured work.
//!
//! Each run uses a fresh iceoryx2 instance (`Instance::unique`: pid and time), removed at
//! the end; the bench fails if any of its files are left in `/dev/shm`.
//!
//! `cargo bench --bench jitter` (SCHED_FIFO 80 where permitted; `JITTER_PRIORITY=0` for a
//! normal thread, `JITTER_CPU=1` to pin); a filter argument (`1khz`, `4khz`, `puma`)
//! selects the runs whose name contains it.

use plant_sim::{MasterTrajectory, Plant};
use rt_core::Vector;
use shm_bridge::{
    Bridge, ForceFeedback, Instance, MasterCommand, Message, Port, Publisher, SlaveState,
    Subscriber, TorqueCommand,
};
use teleop::executor::clock::now_ns;
use teleop::executor::{
    CycleControl, CycleHistogram, Executor, ExecutorConfig, ExecutorReport, TelemetryQueue,
};
use teleop::process::Failure;
use teleop::process::controller::{ControllerCycle, Row};
use teleop::scenario::{self, ArmDynamics, Overrides, Scenario};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

/// Peers declared dead after this many periods without a sample (as in the tests).
const STALE_PERIODS: u64 = 20;

fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// The plant's and the master's ends of the controller's four streams, on their own node.
struct Peers<const N: usize> {
    state_tx: Publisher<SlaveState<N>>,
    master_tx: Publisher<MasterCommand<N>>,
    torque_rx: Subscriber<TorqueCommand<N>>,
    feedback_rx: Subscriber<ForceFeedback<N>>,
    /// Last: dropped after its ports.
    _bridge: Bridge,
}

/// Every iceoryx2 object of one run: the controller's cycle and its peers.
struct Ports<const N: usize, D> {
    cycle: ControllerCycle<N, D>,
    peers: Peers<N>,
}

/// Moves [`Ports`] onto the executor's cycle thread. iceoryx2's objects share state
/// through `Rc` and are not `Send`.
struct CycleThreadOnly<const N: usize, D>(Ports<N, D>);

// SAFETY: as `teleop::process::CycleThreadOnly`: the wrapper holds all iceoryx2 objects
// of the run (nothing else keeps a clone), is built on the main thread before the cycle
// thread exists, is used only by that thread while it runs, and is dropped after the
// executor joined it; spawn and join order the accesses.
unsafe impl<const N: usize, D> Send for CycleThreadOnly<N, D> {}

impl<const N: usize, D> CycleThreadOnly<N, D> {
    /// A method, so that the closure captures the whole wrapper.
    fn get(&mut self) -> &mut Ports<N, D> {
        &mut self.0
    }
}

fn open<const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    instance: &Instance,
    t0_ns: i64,
) -> Ports<N, D> {
    let bridge = Bridge::open(instance, "peers").expect("peers' node");
    let cycle = ControllerCycle::new(sc, instance, t0_ns, STALE_PERIODS).expect("controller");
    let peers = Peers {
        state_tx: bridge.publisher().expect("service"),
        master_tx: bridge.publisher().expect("service"),
        torque_rx: bridge.subscriber().expect("service"),
        feedback_rx: bridge.subscriber().expect("service"),
        _bridge: bridge,
    };
    let missing = cycle
        .connect(now_ns() + 1_000_000_000)
        .expect("controller connects");
    assert!(missing.is_empty(), "no peer on {missing:?}");
    let p = &peers;
    for port in [
        &p.state_tx as &dyn Port,
        &p.master_tx,
        &p.torque_rx,
        &p.feedback_rx,
    ] {
        port.connect().expect("peer side connects");
    }
    Ports { cycle, peers }
}

/// What one run measured besides the executor's report.
struct Run {
    report: ExecutorReport,
    rate_hz: u32,
    joints: usize,
    step_alone: CycleHistogram,
    /// Rows the monitor thread received (cycles in which the pipeline commanded), and the
    /// first failure.
    rows: u64,
    /// Rows by the pipeline's mode (`rt_core::pipeline::SlaveMode::code`).
    modes: [u64; 9],
    /// Allocations on the cycle thread inside the cycles.
    allocations: u64,
    failure: Option<(u64, Failure)>,
    torque_limit_hits: u64,
}

fn run<const N: usize, D: ArmDynamics<N>>(sc: &Scenario<N, D>, cycles: u64) -> Run {
    let period_ns = sc.run.period_ns;
    let rate_hz = sc.run.rate_hz as u32;
    let priority = match env_number::<u8>("JITTER_PRIORITY") {
        Some(0) => None,
        Some(p) => Some(p),
        None => Some(80),
    };
    let instance = Instance::unique();
    // Tick 0 (the first deadline) far enough ahead for the set-up of the cycle thread.
    let t0_ns = now_ns() + 200_000_000;
    let cfg = ExecutorConfig {
        priority,
        cpu: env_number("JITTER_CPU"),
        cycles: Some(cycles),
        start_ns: Some(t0_ns),
        ..ExecutorConfig::new(rate_hz)
    };
    assert_eq!(cfg.period_ns(), period_ns, "scenario and executor agree");
    let mut plant = Plant::new(
        sc.arm.truth,
        sc.disturbance.clone(),
        sc.initial,
        sc.run.rk4_substeps,
    )
    .expect("the scenario's plant");
    let master = sc.master.clone();

    let mut step_alone = CycleHistogram::new(cfg.histogram_max_ns).expect("bounds");
    let mut rows = 0u64;
    let mut modes = [0u64; 9];
    let mut allocations = 0u64;
    let mut failure = None;
    let mut queue: Box<TelemetryQueue<Row<N>, 8192>> = Box::default();
    let mut plant_slot = 0u64;
    let mut tau = Vector::<N>::zeros();
    let (report, torque_limit_hits) = {
        let mut ports = CycleThreadOnly(open(sc, &instance, t0_ns));
        let report = Executor::new(cfg)
            .expect("valid bench config")
            .run_with_telemetry(
                &mut queue,
                |row: Row<N>| {
                    rows += 1;
                    if let Some(n) = modes.get_mut(usize::from(row.mode)) {
                        *n += 1;
                    }
                },
                |info, tx| {
                    let allocated_before = alloc_probe::allocations_on_this_thread();
                    let k = info.slot;
                    let Ports { cycle, peers } = ports.get();
                    let t_s = |slot: u64| (slot * period_ns as u64) as f64 * 1e-9;
                    // The plant: the newest torque held from its last tick to t_k.
                    while let Some(t) = peers.torque_rx.receive().expect("receive") {
                        tau = t.tau();
                    }
                    if k > plant_slot {
                        let dt_s = ((k - plant_slot) * period_ns as u64) as f64 * 1e-9;
                        plant
                            .advance(t_s(plant_slot), &tau, dt_s)
                            .expect("the plant integrates");
                        plant_slot = k;
                    }
                    let mut s = SlaveState::from_state(plant.state(), &Vector::zeros());
                    s.set_stamp(k, now_ns());
                    peers.state_tx.send_as_is(s).expect("send state");
                    // The master: its trajectory at t_k.
                    let mut m = MasterCommand::from_sample(&master.sample(t_s(k)));
                    m.set_stamp(k, now_ns());
                    peers.master_tx.send_as_is(m).expect("send master");
                    while peers.feedback_rx.receive().expect("receive").is_some() {}

                    let started = now_ns();
                    let out = cycle.step(k);
                    step_alone.record(now_ns() - started);
                    let control = match out {
                        Ok(row) => {
                            if let Some(row) = row {
                                let _ = tx.push(row);
                            }
                            CycleControl::Continue
                        }
                        Err(e) => {
                            failure = Some((k, e));
                            CycleControl::Stop
                        }
                    };
                    allocations += alloc_probe::allocations_on_this_thread() - allocated_before;
                    control
                },
            )
            .expect("the bench run completes");
        let torque_limit_hits = ports.get().cycle.torque_limit_hits();
        drop(ports);
        (report, torque_limit_hits)
    };
    instance.remove().expect("remove the instance's files");
    let left = instance.leftover_files();
    assert!(left.is_empty(), "left in shared memory: {left:?}");
    Run {
        report,
        rate_hz,
        joints: N,
        step_alone,
        rows,
        modes,
        allocations,
        failure,
        torque_limit_hits,
    }
}

fn line(name: &str, h: &CycleHistogram) {
    let s = h.summary_us();
    println!(
        "  {name:<18} min {:>8.2}  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  p99.99 {:>8.2}  max {:>9.2}  (us)",
        s.min, s.p50, s.p99, s.p999, s.p9999, s.max
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument selects runs by name.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let runs = [
        (
            "jitter_1khz",
            teleop::sim::DEFAULT_SCENARIO,
            Some(1_000.0),
            5_000u64,
        ),
        (
            "jitter_4khz",
            teleop::sim::DEFAULT_SCENARIO,
            Some(4_000.0),
            20_000,
        ),
        // The 6-joint PUMA 560 on its own defaults (4 kHz).
        ("jitter_puma560_4khz", "puma560-smc-dob", None, 20_000),
    ];
    for (name, scenario_name, rate_hz, cycles) in runs {
        if filter.as_deref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let overrides = Overrides {
            rate_hz,
            ..Overrides::default()
        };
        let any = scenario::load_any(scenario_name, &overrides).expect("built-in");
        teleop::with_scenario!(&any, sc => report(name, scenario_name, &run(sc, cycles)));
    }
}

/// Prints one run's lines; fails on an allocation in the measured cycles.
fn report(name: &str, scenario_name: &str, run: &Run) {
    let r = &run.report;
    println!(
        "{name}: {} cycles of ControllerCycle::step ({scenario_name}, {} joints) at {} Hz, {}; \
         overruns {} ({} periods skipped), clamped {}; commanded {} cycles \
         (telemetry lost {}), torque limit hit {}, allocations in the cycles {}",
        r.cycles,
        run.joints,
        run.rate_hz,
        r.rt.describe(),
        r.overruns,
        r.skipped_periods,
        r.clamped_samples(),
        run.rows,
        r.telemetry_lost,
        run.torque_limit_hits,
        run.allocations,
    );
    let by_mode: Vec<String> = (0..run.modes.len())
        .filter(|&m| run.modes[m] > 0)
        .map(|m| format!("{}: {}", m, run.modes[m]))
        .collect();
    println!(
        "  rows by pipeline mode (SlaveMode::code; 0 waiting, 1 live, 2 holding): {}",
        by_mode.join(", ")
    );
    if let Some((k, f)) = &run.failure {
        println!("  the controller stopped at tick {k}: {f}");
    }
    line("wake-up lateness", &r.wakeup);
    line("compute (cycle)", &r.compute);
    line("step alone", &run.step_alone);
    line("period", &r.period);
    assert_eq!(run.allocations, 0, "the measured cycles allocated");
}
