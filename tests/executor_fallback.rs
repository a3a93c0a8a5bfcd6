//! When the OS refuses real-time (simulated here), the run says what failed and how to
//! grant it, and still runs; with `require_rt` it is an error and nothing runs.

use std::fs::File;
use std::process::Command;

use teleop::executor::{
    CycleControl, Executor, ExecutorConfig, ExecutorError, RtRequest, SchedulerOps,
    SimulatedRefusal,
};

fn refused_cfg(require_rt: bool) -> ExecutorConfig {
    ExecutorConfig {
        priority: Some(80),
        cpu: Some(0),
        require_rt,
        cpu_dma_latency_us: Some(0),
        cycles: Some(20),
        print_warnings: false,
        ..ExecutorConfig::new(1_000)
    }
}

#[test]
fn refused_rt_is_explained_and_the_loop_still_runs() {
    let report = Executor::new(refused_cfg(false))
        .expect("valid config")
        .with_scheduler_ops(SimulatedRefusal)
        .run(|_| CycleControl::Continue)
        .expect("falls back and runs");
    assert_eq!(report.cycles, 20);
    assert!(!report.rt.fifo_granted && !report.rt.memory_locked && !report.rt.pinned);
    let requests: Vec<RtRequest> = report.rt.failures.iter().map(|f| f.request).collect();
    assert_eq!(
        requests,
        [
            RtRequest::LockMemory,
            RtRequest::Affinity { cpu: 0 },
            RtRequest::Fifo { priority: 80 },
            RtRequest::CpuDmaLatency { us: 0 },
        ]
    );
    let text = report.rt.explanation().expect("an explanation");
    for needle in [
        "SCHED_FIFO priority 80 refused: Operation not permitted",
        "mlockall(MCL_CURRENT | MCL_FUTURE) refused",
        "CAP_SYS_NICE",
        "rtprio",
        "LimitRTPRIO",
        "memlock",
        "running anyway as SCHED_OTHER (not real-time)",
        "--require-rt",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in:\n{text}");
    }
}

#[test]
fn require_rt_turns_the_refusal_into_an_error_and_nothing_runs() {
    let mut ran = false;
    let err = Executor::new(refused_cfg(true))
        .expect("valid config")
        .with_scheduler_ops(SimulatedRefusal)
        .run(|_| {
            ran = true;
            CycleControl::Continue
        })
        .expect_err("require_rt");
    assert!(!ran);
    assert_eq!(err.exit_code(), 2);
    let ExecutorError::RtRefused(status) = &err else {
        panic!("expected RtRefused, got {err}");
    };
    assert_eq!(status.failures.len(), 4);
    assert!(err.to_string().contains("nothing ran"));
}

/// Grants everything but SCHED_FIFO (without touching the real scheduler).
struct RefuseOnlyFifo;

impl SchedulerOps for RefuseOnlyFifo {
    fn lock_memory(&self) -> Result<(), i32> {
        Ok(())
    }
    fn set_fifo_priority(&self, _priority: u8) -> Result<(), i32> {
        Err(libc::EPERM)
    }
    fn pin_to_cpu(&self, _cpu: usize) -> Result<(), i32> {
        Ok(())
    }
    fn hold_cpu_dma_latency(&self, _us: u32) -> Result<File, i32> {
        Err(libc::ENOENT)
    }
}

#[test]
fn the_explanation_lists_exactly_what_was_refused() {
    let cfg = ExecutorConfig {
        cpu_dma_latency_us: None,
        ..refused_cfg(false)
    };
    let report = Executor::new(cfg)
        .expect("valid config")
        .with_scheduler_ops(RefuseOnlyFifo)
        .run(|_| CycleControl::Continue)
        .expect("falls back and runs");
    assert!(report.rt.memory_locked && report.rt.pinned && !report.rt.fifo_granted);
    assert_eq!(report.rt.failures.len(), 1);
    let text = report.rt.explanation().expect("an explanation");
    assert!(text.contains("SCHED_FIFO priority 80 refused"));
    assert!(!text.contains("mlockall"), "{text}");
    assert_eq!(
        report.rt.describe(),
        "SCHED_OTHER (not real-time), CPU 0, memory locked"
    );
}

#[test]
fn teleop_latency_prints_the_explanation_and_still_measures() {
    let json = std::env::temp_dir().join(format!("teleop-fallback-{}.json", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_teleop"))
        .args(["latency", "--rate-hz", "1000", "--duration", "0.2"])
        .args(["--priority", "80", "--simulate-rt-refusal", "--json"])
        .arg(&json)
        .output()
        .expect("run teleop");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stderr:\n{stderr}");
    assert!(
        stderr.contains("SCHED_FIFO priority 80 refused"),
        "{stderr}"
    );
    assert!(stderr.contains("CAP_SYS_NICE"), "{stderr}");
    assert!(stdout.contains("SCHED_OTHER (not real-time)"), "{stdout}");
    assert!(stdout.contains("wake-up lateness us"), "{stdout}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written"))
            .expect("valid JSON");
    let _ = std::fs::remove_file(&json);
    assert_eq!(doc["rate_hz"], 1000);
    assert_eq!(doc["rt"]["fifo_granted"], false);
    let cycles = doc["cycles"].as_u64().expect("cycles");
    let skipped = doc["skipped_periods"].as_u64().expect("skipped");
    assert_eq!(cycles + skipped, 200);
    for key in ["min", "p50", "p99", "p999", "p9999", "max"] {
        assert!(doc["wakeup_us"][key].is_number(), "wakeup_us.{key}");
    }
    assert!(doc["overruns"].is_u64());
}

#[test]
fn teleop_latency_with_require_rt_exits_2_when_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_teleop"))
        .args(["latency", "--duration", "0.1", "--priority", "80"])
        .args(["--require-rt", "--simulate-rt-refusal"])
        .output()
        .expect("run teleop");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("nothing ran") && stderr.contains("CAP_SYS_NICE"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn teleop_latency_rejects_bad_arguments_with_exit_2() {
    for args in [
        &["--duration", "0"][..],
        &["--duration", "-3"],
        &["--require-rt"],
        &["--priority", "100"],
        &["--rate-hz", "0"],
        &["--cpu", "4096", "--duration", "0.1"],
        &["--histogram-max-us", "0"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_teleop"))
            .arg("latency")
            .args(args)
            .output()
            .expect("run teleop");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.is_empty(), "{args:?} explains itself");
    }
}

#[test]
fn teleop_latency_help_explains_every_flag_with_defaults() {
    let out = Command::new(env!("CARGO_BIN_EXE_teleop"))
        .args(["latency", "--help"])
        .output()
        .expect("run teleop");
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "--rate-hz",
        "[default: 4000]",
        "--duration",
        "[default: 60]",
        "--priority",
        "--cpu",
        "--require-rt",
        "--hgrm",
        "--json",
        "--no-dma-latency",
        "--histogram-max-us",
        "cyclictest",
    ] {
        assert!(help.contains(needle), "missing {needle:?} in:\n{help}");
    }
    assert!(!help.contains("simulate"), "the test hook stays hidden");
}
