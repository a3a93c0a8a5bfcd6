//! What the two hosts agree on before tick 0, over zenoh (JSON payloads, non-RT):
//!
//! 1. **hello** (`teleop/<link>/hello/console`, `.../hello/patient`, every 100 ms from
//!    the session's start until tick 0 is agreed): the scenario's name and digest (of the whole resolved
//!    scenario, overrides included: `--duration`, `--rate-hz`, `--delay`, the safety
//!    thresholds), its ticks and rate, the joint count and the stamp clock. If they
//!    differ, both refuse to start (exit 2), each naming both sides' scenarios; each
//!    goes on sending its hello for a second so the other side sees the mismatch too.
//! 2. **clock**: the patient waits for [`MIN_PROBES`] answered clock probes.
//! 3. **start** (`teleop/<link>/start`, patient to console, until `start/ack`): tick 0 in
//!    the patient's clock and the offset estimate; the console maps it into its own
//!    clock. Both tick grids then start at the same instant, to within the estimate's
//!    uncertainty.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use zenoh::Wait;

use crate::gateway::session::put_until_acked;
use crate::gateway::{Keys, Shared, Side, side_name, wire::Clock};
use crate::scenario::{ArmDynamics, Scenario};

/// Clock probes answered before the patient picks tick 0.
pub const MIN_PROBES: u64 = 8;

/// Bumped when the handshake or the wire format changes.
pub const PROTOCOL_VERSION: u32 = 1;

/// One side's hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub version: u32,
    pub side: String,
    pub scenario: String,
    pub digest: String,
    pub ticks: u64,
    pub rate_hz: f64,
    pub joints: usize,
    pub clock: String,
}

impl Hello {
    /// This build's hello for `sc`.
    pub fn new<const N: usize, D: ArmDynamics<N>>(
        sc: &Scenario<N, D>,
        side: Side,
        clock: Clock,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            side: side_name(side).into(),
            scenario: sc.name.clone(),
            digest: digest(sc),
            ticks: sc.run.ticks,
            rate_hz: sc.run.rate_hz,
            joints: N,
            clock: clock.name().into(),
        }
    }

    fn describe(&self) -> String {
        format!(
            "scenario {} (digest {}, {} ticks at {} Hz, {} joints, clock {}, protocol {})",
            self.scenario,
            self.digest,
            self.ticks,
            self.rate_hz,
            self.joints,
            self.clock,
            self.version
        )
    }

    /// Whether the two runs are the same.
    fn agrees(&self, other: &Self) -> bool {
        (&self.digest, self.version, self.joints, &self.clock)
            == (&other.digest, other.version, other.joints, &other.clock)
    }
}

/// FNV-1a (64 bit) of the scenario's full `Debug` form, in hex.
pub fn digest<const N: usize, D: ArmDynamics<N>>(sc: &Scenario<N, D>) -> String {
    let text = format!("{sc:?}");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Tick 0 as the patient proposes it.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Start {
    /// Tick 0 in the patient's stamp clock, ns.
    pub t0_ns: i64,
    /// `console - patient`, ns, and its bound.
    pub offset_ns: i64,
    pub uncertainty_ns: i64,
}

fn put_json(session: &zenoh::Session, key: &str, value: &impl Serialize) {
    if let Ok(bytes) = serde_json::to_vec(value) {
        let _ = session.put(key, bytes).wait();
    }
}

/// A side's hello, said every 100 ms from a thread of its own until dropped (the start
/// of the run): whenever the other side comes, and whatever step it is at, it hears it.
pub struct Beacon {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Beacon {
    pub fn start(session: &zenoh::Session, keys: &Keys, hello: &Hello) -> Result<Self, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let (session, key, hello) = (session.clone(), hello_key(keys, hello), hello.clone());
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("hello".into())
            .spawn(move || {
                while !flag.load(Ordering::Relaxed) {
                    put_json(&session, &key, &hello);
                    std::thread::sleep(Duration::from_millis(100));
                }
            })
            .map_err(|e| format!("cannot start the hello thread: {e}"))?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Beacon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Waits for the other side's hello (or `timeout`; `ours` is said by a [`Beacon`]), and
/// compares.
pub fn exchange_hello(
    session: &zenoh::Session,
    keys: &Keys,
    ours: &Hello,
    timeout: Duration,
) -> Result<Hello, (String, u8)> {
    let peer_side = if ours.side == "console" {
        "patient"
    } else {
        "console"
    };
    let sub = session
        .declare_subscriber(keys.key(&format!("hello/{peer_side}")))
        .wait()
        .map_err(|e| (format!("zenoh subscriber hello: {e}"), 1))?;
    let until = Instant::now() + timeout;
    let theirs = loop {
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(100))
            && let Ok(h) = serde_json::from_slice::<Hello>(&s.payload().to_bytes())
        {
            break h;
        }
        if Instant::now() >= until {
            return Err((
                format!(
                    "no {peer_side} answered on zenoh link {:?} within {:.0} s (is it started, and are the endpoints right?)",
                    keys.name,
                    timeout.as_secs_f64()
                ),
                1,
            ));
        }
    };
    if !ours.agrees(&theirs) {
        // The beacon goes on a little, so the other side sees the mismatch too.
        std::thread::sleep(Duration::from_secs(1));
        return Err((
            format!(
                "refusing to start: the two sides run different scenarios: this {} runs {}; the {peer_side} runs {}",
                ours.side,
                ours.describe(),
                theirs.describe()
            ),
            2,
        ));
    }
    Ok(theirs)
}

/// Waits until the patient has answered clock probes ([`MIN_PROBES`], or at least one by
/// 0.3 s before `t0_ns`).
pub fn wait_for_offset(shared: &Shared, t0_ns: i64) -> Result<(), String> {
    loop {
        let e = shared.estimate();
        let now = crate::executor::clock::now_ns();
        if e.is_some_and(|e| e.samples >= MIN_PROBES) || (e.is_some() && now > t0_ns - 300_000_000)
        {
            return Ok(());
        }
        if now > t0_ns - 300_000_000 {
            return Err(
                "no clock probe was answered over zenoh before tick 0: the console side is not reachable"
                    .into(),
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The key of `hello`'s side.
fn hello_key(keys: &Keys, hello: &Hello) -> String {
    keys.key(&format!("hello/{}", hello.side))
}

/// The patient: sends `start` until the console acknowledges it.
pub fn send_start(
    session: &zenoh::Session,
    keys: &Keys,
    start: &Start,
    timeout: Duration,
) -> Result<(), String> {
    let payload = serde_json::to_vec(start).map_err(|e| format!("cannot encode start: {e}"))?;
    let every = Duration::from_millis(50);
    if put_until_acked(
        session,
        keys,
        ("start", "start/ack"),
        &payload,
        every,
        timeout,
    )? {
        Ok(())
    } else {
        Err(format!(
            "the console did not acknowledge tick 0 within {:.1} s",
            timeout.as_secs_f64()
        ))
    }
}

/// The console: waits for `start` and acknowledges it.
pub fn receive_start(
    session: &zenoh::Session,
    keys: &Keys,
    timeout: Duration,
) -> Result<Start, String> {
    let sub = session
        .declare_subscriber(keys.key("start"))
        .wait()
        .map_err(|e| format!("zenoh subscriber start: {e}"))?;
    let until = Instant::now() + timeout;
    let start = loop {
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(100)) {
            break serde_json::from_slice::<Start>(&s.payload().to_bytes())
                .map_err(|e| format!("a malformed start message: {e}"))?;
        }
        if Instant::now() >= until {
            return Err(format!(
                "the patient side did not send tick 0 within {:.0} s",
                timeout.as_secs_f64()
            ));
        }
    };
    for _ in 0..3 {
        let _ = session.put(keys.key("start/ack"), b"ok".to_vec()).wait();
    }
    Ok(start)
}
