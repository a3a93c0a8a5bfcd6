//! The master link over zenoh (docs/transport.md): `teleop run --master-link zenoh` end
//! to end; `teleop console` and `teleop patient` refusing mismatched scenarios; the two
//! in two network namespaces joined by a veth pair (as root: this machine and CI run the
//! tests as root, so the test fails rather than skips without it); a console killed
//! mid-run; and an outside client (examples/zenoh_watch.py, the official zenoh Python
//! API) decoding the master stream from the documented bytes.
#![cfg(feature = "zenoh")] // the master link over zenoh; on by default

#[path = "common/host_timing.rs"]
mod host_timing;
mod run_support;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rt_core::pipeline::SlaveMode;
use rt_core::safety::StopCause;
use run_support::{BIN, TestRun, alive_in_run, assert_no_panic, children_of, finish, read_json};

/// A TCP port that was free a moment ago.
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
}

/// `teleop SUBCOMMAND args`, output piped.
fn teleop(prefix: &[&str], sub: &str, args: &[&str]) -> Command {
    let (program, before) = match prefix.split_first() {
        Some((p, rest)) => (*p, rest.to_vec()),
        None => (BIN, vec![]),
    };
    let mut cmd = Command::new(program);
    cmd.args(before);
    if !prefix.is_empty() {
        cmd.arg(BIN);
    }
    cmd.arg(sub)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// `teleop SIDE` spawned (after `prefix`, e.g. `ip netns exec NS`) on the link at
/// `endpoint` (the patient listens there, the console connects) with its instance
/// `instance` and further `args`.
fn spawn_side(prefix: &[&str], side: &str, endpoint: &str, instance: &str, args: &[&str]) -> Child {
    let flag = if side == "patient" {
        "--listen"
    } else {
        "--connect"
    };
    let mut all = vec![flag, endpoint, "--instance", instance];
    all.extend_from_slice(args);
    teleop(prefix, side, &all).spawn().expect(side)
}

/// Waits (up to 10 s) until nothing of `instance` is left in /dev/shm or the iceoryx2
/// root (an orphaned process may still be finishing its cleanup).
fn assert_no_shm_left(instance: &str) {
    let i = shm_bridge::Instance::new(instance).expect("valid name");
    let until = Instant::now() + Duration::from_secs(10);
    while !i.leftover_files().is_empty() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(100));
    }
    let left = i.leftover_files();
    assert!(left.is_empty(), "files of {instance} left: {left:?}");
}

/// `value` as numbers (a number or an array of them).
fn numbers(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().filter_map(|x| x.as_f64()).collect(),
        x => x.as_f64().into_iter().collect(),
    }
}

/// The clock offset of a run on one clock is 0: the estimate must be within its own
/// bound of 0, and (the bar for one machine) within 100 us.
fn assert_offset_is_zero(summary: &serde_json::Value) {
    let o = &summary["clock_offset_us"];
    let (est, unc) = (
        o["estimate"].as_f64().expect("estimate"),
        o["uncertainty"].as_f64().expect("uncertainty"),
    );
    assert!(
        est.abs() <= unc,
        "offset {est} us outside its bound {unc} us: {o}"
    );
    assert!(est.abs() <= 100.0, "offset {est} us on one clock: {o}");
    assert_eq!(o["clock"], "monotonic");
}

/// `network_delay_us` is there and ordered.
fn assert_delay_reported(summary: &serde_json::Value) {
    let d = &summary["network_delay_us"];
    let (p50, p99, max) = (d["p50"].as_f64(), d["p99"].as_f64(), d["max"].as_f64());
    let (p50, p99, max) = (p50.expect("p50"), p99.expect("p99"), max.expect("max"));
    assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{d}");
}

#[test]
fn teleop_run_over_zenoh_completes_and_reports_the_link() {
    let t = TestRun::new("zrun");
    let json = t.path("run.json");
    let mut cmd = t.command(&["--master-link", "zenoh", "--duration", "3", "--json"]);
    cmd.arg(&json);
    let (out, stdout, stderr) = finish(cmd.spawn().expect("spawn"));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert_no_panic(&stderr);
    assert!(
        stdout.contains("master link (zenoh), patient gateway"),
        "{stdout}"
    );
    assert_no_shm_left(&t.instance);
    assert_no_shm_left(&format!("{}-c", t.instance));
    let s = read_json(&json);
    assert_eq!(s["outcome"]["ok"], true, "{}", s["outcome"]);
    assert_eq!(s["master_link"]["transport"], "zenoh");
    assert_delay_reported(&s);
    assert_offset_is_zero(&s);
    // Everything the master sent crossed (the gateways keep `sent_index`, so a sample
    // lost on zenoh would count here).
    let streams = s["streams"].as_array().expect("streams");
    let master = streams
        .iter()
        .find(|x| x["stream"] == "master_cmd")
        .expect("master_cmd");
    assert_eq!(master["lost"], 0, "{master}");
    let patient = &s["master_link"]["gateways"]["patient"];
    assert!(
        patient["relayed_in"].as_u64().expect("relayed_in") > 2000,
        "{patient}"
    );
    assert_eq!(patient["malformed"], 0);
}

#[test]
fn console_and_patient_with_different_scenarios_both_refuse() {
    let t = TestRun::new("zmismatch");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let (pi, ci) = (format!("{}-p", t.instance), format!("{}-c", t.instance));
    let side = |side, instance, duration| {
        let args = ["--duration", duration, "--handshake-timeout", "20"];
        spawn_side(&[], side, &ep, instance, &args)
    };
    let patient = side("patient", &pi, "2");
    let console = side("console", &ci, "3");
    for (side, child) in [("console", console), ("patient", patient)] {
        let (out, stdout, stderr) = finish(child);
        assert_eq!(out.status.code(), Some(2), "{side}: {stdout}\n{stderr}");
        assert!(
            stderr.contains("refusing to start: the two sides run different scenarios")
                && stderr.contains("2000 ticks")
                && stderr.contains("3000 ticks"),
            "{side}: {stderr}"
        );
    }
    assert_no_shm_left(&pi);
    assert_no_shm_left(&ci);
}

/// Two network namespaces joined by a veth pair, removed on drop.
struct Namespaces {
    names: [String; 2],
}

impl Namespaces {
    fn new(tag: &str) -> Self {
        let names = [format!("{tag}c"), format!("{tag}p")];
        let ip = |args: &[&str]| {
            let st = Command::new("ip").args(args).status().expect("ip(8) runs");
            assert!(st.success(), "ip {args:?}: {st} (the test needs root)");
        };
        for n in &names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
            ip(&["netns", "add", n]);
        }
        let (vc, vp) = (format!("{tag}vc"), format!("{tag}vp"));
        ip(&["link", "add", &vc, "type", "veth", "peer", "name", &vp]);
        for (n, dev, addr) in [
            (&names[0], &vc, "10.77.0.1/24"),
            (&names[1], &vp, "10.77.0.2/24"),
        ] {
            ip(&["link", "set", dev, "netns", n]);
            ip(&["netns", "exec", n, "ip", "addr", "add", addr, "dev", dev]);
            ip(&["netns", "exec", n, "ip", "link", "set", dev, "up"]);
            ip(&["netns", "exec", n, "ip", "link", "set", "lo", "up"]);
        }
        Self { names }
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
        }
    }
}

/// One console-and-patient run across the namespaces, on the default scenario: the
/// patient's JSON and results directory, or `Err` when the host's timing escalated the
/// patient to the safe stop (checked: the verdict FAILED and the escalation recorded; see
/// [`host_timing`]). Any other failure fails here.
fn netns_attempt(
    t: &TestRun,
    ns: &Namespaces,
    attempt: usize,
) -> Result<(serde_json::Value, std::path::PathBuf), ()> {
    let (pi, ci) = (
        format!("{}-p{attempt}", t.instance),
        format!("{}-c{attempt}", t.instance),
    );
    let pjson = t.path(&format!("patient-{attempt}.json"));
    let cjson = t.path(&format!("console-{attempt}.json"));
    let pout = t.path(&format!("pout-{attempt}"));
    let cout = t.path(&format!("cout-{attempt}"));
    let side = |n: usize, side, instance, json: &Path, out: &Path| {
        spawn_side(
            &["ip", "netns", "exec", &ns.names[n]],
            side,
            "tcp/10.77.0.2:7447",
            instance,
            &[
                "--json",
                json.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        )
    };
    let patient = side(1, "patient", &pi, &pjson, &pout);
    let console = side(0, "console", &ci, &cjson, &cout);
    let (cst, cstdout, cstderr) = finish(console);
    let (pst, pstdout, pstderr) = finish(patient);
    assert_no_panic(&cstderr);
    assert_no_panic(&pstderr);
    assert_no_shm_left(&pi);
    assert_no_shm_left(&ci);
    let s = read_json(&pjson);
    if pst.status.code() != Some(0) && !s["escalation"].is_null() {
        assert_eq!(s["outcome"]["ok"], false, "{}", s["outcome"]);
        assert_eq!(pst.status.code(), Some(1), "patient:\n{pstdout}\n{pstderr}");
        eprintln!(
            "attempt {attempt}: the host's timing escalated the patient to the safe stop ({})",
            s["escalation"]
        );
        return Err(());
    }
    assert_eq!(cst.status.code(), Some(0), "console:\n{cstdout}\n{cstderr}");
    assert_eq!(pst.status.code(), Some(0), "patient:\n{pstdout}\n{pstderr}");
    assert_eq!(s["outcome"]["ok"], true, "{}", s["outcome"]);
    assert_delay_reported(&s);
    assert_offset_is_zero(&s);
    assert_eq!(read_json(&cjson)["outcome"]["ok"], true);
    Ok((s, pout))
}

#[test]
fn console_and_patient_in_two_network_namespaces_run_the_default_scenario() {
    let t = TestRun::new("znetns");
    let ns = Namespaces::new(&format!("tz{}", std::process::id() % 10000));
    let Ok((s, pout)) = host_timing::retried(|attempt| netns_attempt(&t, &ns, attempt)) else {
        // As tests/arm_run.rs does: each attempt's safe stop was checked (verdict FAILED,
        // escalation recorded, nothing left behind); the link's numbers cannot be checked
        // on a machine that cannot hold the deadlines now.
        eprintln!(
            "every one of {} attempts was stopped by the host's timing: checked their safe \
             stops, not the link's numbers",
            host_timing::ATTEMPTS
        );
        return;
    };

    // Tracking within 1.5x of the simulator's (the bar), the simulator run under
    // the timing this run realised (`--timing-of`: its late torques, stale states and
    // skipped cycles). Against the plain `teleop sim` the bar measures the machine, not
    // the link: under the parallel test load of CI's 2 cores one run skipped 108
    // controller cycles and had 1722 late torques, and joint 2's RMS, 5.5e-6 rad in the
    // simulator, was 9.2e-5 in the run and in its timing replay alike. The replay must
    // also find the patient's record bit-identical: the link delivered what the master
    // sent, on the agreed tick grid.
    let sim_json = t.path("sim.json");
    let st = Command::new(BIN)
        .args(["sim", "--json"])
        .arg(&sim_json)
        .arg("--timing-of")
        .arg(&pout)
        .output()
        .expect("sim");
    assert!(
        st.status.success(),
        "the timing replay diverges:\n{}\n{}",
        String::from_utf8_lossy(&st.stdout),
        String::from_utf8_lossy(&st.stderr)
    );
    let sim = read_json(&sim_json);
    assert_eq!(
        sim["timing_replay"]["identical"], true,
        "{}",
        sim["timing_replay"]
    );
    for (run, sim) in numbers(&s["tracking_rms_rad"])
        .iter()
        .zip(numbers(&sim["tracking_rms_rad"]))
    {
        assert!(
            *run <= 1.5 * sim,
            "tracking RMS {run} against the simulator's {sim} under the run's timing"
        );
    }
    drop(ns);
}

/// Waits until `parent` has a child process and returns its pid.
fn child_of(parent: &Child) -> u32 {
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(pid) = children_of(parent.id()).first() {
            return *pid;
        }
        assert!(Instant::now() < until, "no child of {}", parent.id());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_console_killed_mid_run_makes_the_patient_hold_then_safe_stop() {
    let t = TestRun::new("zkill");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let (pi, ci) = (format!("{}-p", t.instance), format!("{}-c", t.instance));
    let pout = t.path("pout");
    let cout = t.path("cout");
    let side = |side, instance, out: &Path| {
        let args = ["--duration", "8", "--out", out.to_str().unwrap()];
        spawn_side(&[], side, &ep, instance, &args)
    };
    let patient = side("patient", &pi, &pout);
    let mut console = side("console", &ci, &cout);
    let master = child_of(&console);
    // The master starts 1.5 s before tick 0: this is about 2.5 s into the 8 s run.
    std::thread::sleep(Duration::from_secs(4));
    run_support::signal(console.id(), libc::SIGKILL);
    let _ = console.wait();
    let (out, stdout, stderr) = finish(patient);
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    assert_no_panic(&stderr);
    let verdict: Vec<&str> = stdout.lines().take(4).collect();
    assert!(
        verdict[0].starts_with("teleop run: FAILED")
            && verdict[1].contains("master_cmd stale")
            && verdict[1].contains("the master process is dead or stalled"),
        "{stdout}"
    );
    assert!(
        stdout.contains("safe stop engaged (MasterLost)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("the master's results did not arrive from the console"),
        "{stdout}"
    );
    // The arm was held, then safe-stopped: the controller's modes in the trace.
    let trace = std::fs::read_to_string(pout.join("trace.csv")).expect("trace");
    let modes = trace_modes(&trace);
    let hold = modes.iter().position(|&m| m == SlaveMode::Holding.code());
    let stop = modes
        .iter()
        .position(|&m| m == SlaveMode::SafeStop(StopCause::MasterLost).code());
    assert!(
        hold.is_some() && stop.is_some() && hold < stop,
        "held (from tick {hold:?}), then safe-stopped (from tick {stop:?})"
    );
    // Nothing of either side left: the orphaned master stopped and cleaned up.
    let until = Instant::now() + Duration::from_secs(10);
    while alive_in_run(master, &ci) && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(
        !alive_in_run(master, &ci),
        "the console's master is still running"
    );
    assert_no_shm_left(&pi);
    assert_no_shm_left(&ci);
}

/// The trace's `mode` column, tick by tick.
fn trace_modes(trace: &str) -> Vec<u8> {
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "mode")
        .expect("a mode column");
    lines
        .map(|l| {
            l.split(',')
                .nth(col)
                .and_then(|m| m.parse().ok())
                .expect("a mode code")
        })
        .collect()
}

/// Whether the official zenoh Python API is importable here.
fn python_zenoh() -> bool {
    Command::new("python3")
        .args(["-c", "import zenoh"])
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn an_outside_python_client_decodes_the_master_stream() {
    if !python_zenoh() {
        eprintln!(
            "SKIPPED: the Python package eclipse-zenoh is not installed (pip install eclipse-zenoh; .ci/run installs it)"
        );
        return;
    }
    let t = TestRun::new("zpy");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let mut cmd = t.command(&[
        "--master-link",
        "zenoh",
        "--zenoh-listen",
        &ep,
        "--duration",
        "4",
    ]);
    let run = cmd.spawn().expect("teleop run");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/zenoh_watch.py");
    let watch = Command::new("python3")
        .arg(&script)
        .args([
            "--connect",
            &ep,
            "--count",
            "300",
            "--json",
            "--timeout",
            "20",
        ])
        .output()
        .expect("python3 runs");
    let (out, stdout, stderr) = finish(run);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    let text = String::from_utf8_lossy(&watch.stdout);
    assert!(
        watch.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&watch.stderr)
    );
    // Every decoded sample is the master's own record of that tick, bit for bit.
    let csv = std::fs::read_to_string(t.path("out").join("master.csv")).expect("master.csv");
    let rows: std::collections::HashMap<u64, Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[0].parse().unwrap(),
                v[1..3].iter().map(|x| x.parse().unwrap()).collect(),
            )
        })
        .collect();
    let samples: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(samples.len(), 300);
    for (i, s) in samples.iter().enumerate() {
        let seq = s["seq"].as_u64().unwrap();
        let bits: Vec<u64> = s["q_bits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_u64().unwrap())
            .collect();
        let q: Vec<f64> = bits.into_iter().map(f64::from_bits).collect();
        assert_eq!(q, rows[&seq], "q of seq {seq}");
        assert_eq!(s["clock"], "monotonic");
        if i > 0 {
            let prev = samples[i - 1]["sent_index"].as_u64().unwrap();
            assert_eq!(
                s["sent_index"].as_u64().unwrap(),
                prev + 1,
                "nothing missed in order"
            );
        }
    }
    assert_no_shm_left(&t.instance);
}
