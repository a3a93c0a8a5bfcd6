//! The master link between two hosts over zenoh: a gateway on each side relays between
//! the local iceoryx2 services and the zenoh key expressions `teleop/<link>/<stream>`.
//!
//! - the **console** side (`teleop console`, the master's host) puts the local
//!   `master_cmd` on `teleop/<link>/master_cmd` and publishes what arrives on
//!   `teleop/<link>/force_feedback` as the local `force_feedback`;
//! - the **patient** side (`teleop patient`: controller and plant) does the reverse, and
//!   probes the clock offset (`teleop/<link>/clock/ping`, answered on `clock/pong`,
//!   [`clock_sync`]).
//!
//! The RT processes stay on iceoryx2 and never see zenoh: the gateway is a normal thread
//! of the supervising process ([`relay`]), started before the RT processes and stopped
//! after them. The bytes on zenoh are [`wire`]'s (docs/transport.md). What it measured
//! (the network delay of each arriving sample, the clock offset) is its
//! [`GatewayReport`], written as `gateway.json` into the run's directory and read into
//! the run's summary.

pub mod clock_sync;
pub mod relay;
pub mod session;
pub mod summary;
pub mod wire;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use rt_core::DelayProfile;
use serde::Serialize;
use shm_bridge::Instance;

use crate::executor::{CycleHistogram, PercentileSummary};
use clock_sync::{ClockSync, Estimate};
pub use session::{Endpoints, Keys};
use wire::Clock;

/// Which host a gateway serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The surgeon's console: the master.
    Console,
    /// The patient side: controller and plant.
    Patient,
}

/// One gateway: its side, its zenoh session and link name, its local instance.
pub struct Gateway {
    pub side: Side,
    pub session: zenoh::Session,
    pub keys: Keys,
    /// The local iceoryx2 instance it relays from and to.
    pub instance: Instance,
    /// The clock of the stamps on zenoh.
    pub clock: Clock,
    /// The scenario's emulated delay `T(t)`: arrivals later than it are counted (`None`
    /// with `[delay] kind = "network"`, whose delay is the link's own).
    pub profile: Option<DelayProfile>,
}

/// What the gateway thread and its callbacks share with the supervisor.
#[derive(Default)]
pub struct Shared {
    stop: AtomicBool,
    /// `console - patient` in the wire clock, ns, and its bound (the patient's estimate;
    /// the console gets it with every probe).
    offset_ns: AtomicI64,
    uncertainty_ns: AtomicI64,
    /// Local CLOCK_MONOTONIC of tick 0, once agreed (0 before).
    t0_ns: AtomicI64,
    sync: Mutex<OffsetTrack>,
}

/// The estimator and what it reported over the run.
#[derive(Default)]
struct OffsetTrack {
    sync: ClockSync,
    last: Option<Estimate>,
    max_abs_offset_ns: i64,
}

impl Shared {
    /// `(offset, uncertainty)` now, ns.
    pub fn offset(&self) -> (i64, i64) {
        (
            self.offset_ns.load(Ordering::Relaxed),
            self.uncertainty_ns.load(Ordering::Relaxed),
        )
    }

    /// The patient's estimate now, once at least one probe was answered.
    pub fn estimate(&self) -> Option<Estimate> {
        self.sync.lock().ok().and_then(|t| t.last)
    }

    /// Sets the local time of tick 0.
    pub fn set_t0(&self, t0_ns: i64) {
        self.t0_ns.store(t0_ns, Ordering::Relaxed);
    }

    fn add_pong(&self, pong: wire::Pong, t4_ns: i64) {
        if let Ok(mut t) = self.sync.lock() {
            t.sync.add(pong, t4_ns);
        }
    }

    /// Takes the estimator's estimate at `now_ns` (wire clock) as the current one.
    fn refresh(&self, now_ns: i64) {
        let Ok(mut t) = self.sync.lock() else { return };
        if let Some(e) = t.sync.estimate(now_ns) {
            self.offset_ns.store(e.offset_ns, Ordering::Relaxed);
            self.uncertainty_ns
                .store(e.uncertainty_ns, Ordering::Relaxed);
            t.max_abs_offset_ns = t.max_abs_offset_ns.max(e.offset_ns.abs());
            t.last = Some(e);
        }
    }
}

impl Gateway {
    /// A stamp of the other host (wire clock) in the local CLOCK_MONOTONIC. With
    /// `Monotonic` through the offset estimate, slewed by `slew` (so that the stamps of
    /// one stream keep their order); with `Realtime`/`Tai` the two clocks are taken as
    /// synchronised (PTP), and the estimate is only reported.
    fn to_local_ns(
        &self,
        wire_ns: i64,
        shared: &Shared,
        slew: &mut clock_sync::OffsetSlew,
        to_wire: i64,
    ) -> i64 {
        let offset = match self.clock {
            Clock::Monotonic => slew.offset_for(wire_ns, shared.offset().0),
            Clock::Realtime | Clock::Tai => 0,
        };
        match self.side {
            Side::Console => wire_ns + offset - to_wire,
            Side::Patient => wire_ns - offset - to_wire,
        }
    }

    /// `T` at the local send time `local_ns`, once tick 0 is known.
    fn profile_delay_ns(&self, local_ns: i64, shared: &Shared) -> Option<i64> {
        let t0 = shared.t0_ns.load(Ordering::Relaxed);
        let profile = self.profile.as_ref()?;
        (t0 != 0).then(|| profile.delay_ns(local_ns - t0))
    }
}

/// What a gateway's thread counts besides the network delay (in `gateway.json` as they
/// are named here).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct LinkCounters {
    /// Samples whose network delay alone was above the scenario's `T(t)`: delivered late
    /// and used as they arrived.
    pub later_than_profile: u64,
    /// Payloads that were not a sample of this link (bad header, length, clock).
    pub malformed: u64,
    /// zenoh puts that failed.
    pub put_errors: u64,
    /// Local samples put on zenoh.
    pub sent_out: u64,
    /// Local samples lost before the gateway read them (its iceoryx2 buffer).
    pub lost_locally: u64,
    /// Samples from zenoh published locally.
    pub relayed_in: u64,
}

/// The network delay of the samples that arrived, and what else the thread counted.
pub struct DelayStats {
    hist: CycleHistogram,
    /// The thread's counts.
    pub counters: LinkCounters,
}

impl DelayStats {
    fn new() -> Self {
        Self {
            // Bounded at 60 s: a larger one-way delay is clamped and counted.
            hist: CycleHistogram::new(60_000_000_000).expect("a 60 s bound is valid"),
            counters: LinkCounters::default(),
        }
    }

    fn record(&mut self, delay_ns: i64, profile_ns: Option<i64>) {
        self.hist.record(delay_ns);
        if profile_ns.is_some_and(|t| delay_ns > t) {
            self.counters.later_than_profile += 1;
        }
    }
}

/// What one gateway measured: `gateway.json`.
#[derive(Clone, Debug, Serialize)]
pub struct GatewayReport {
    pub side: Side,
    pub link: String,
    pub clock: Clock,
    /// The stream it received from zenoh.
    pub stream_in: &'static str,
    /// One-way network delay of the received samples (arrival minus the send stamp
    /// mapped into the local clock), µs; `None` if nothing arrived.
    pub network_delay_us: Option<PercentileSummary>,
    /// Arrivals mapped to before their send time (an offset error larger than the delay).
    pub negative_delays: u64,
    /// The thread's counts, each a key of its own.
    #[serde(flatten)]
    pub counters: LinkCounters,
    /// `console - patient`, µs: `{estimate, uncertainty, rtt, samples, max_abs_estimate}`.
    pub clock_offset_us: Option<OffsetReport>,
    /// Why the thread stopped early, if it did.
    pub error: Option<String>,
}

/// The clock offset in the report, µs.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct OffsetReport {
    pub estimate: f64,
    pub uncertainty: f64,
    /// The probe's round trip (`None` on the console, which only answers probes).
    pub rtt: Option<f64>,
    pub samples: u64,
    pub max_abs_estimate: f64,
}

/// A started gateway.
pub struct Running {
    pub shared: Arc<Shared>,
    side: Side,
    link: String,
    clock: Clock,
    thread: JoinHandle<Result<DelayStats, String>>,
    _callbacks: Option<zenoh::pubsub::Subscriber<()>>,
}

/// Starts `g`'s thread (and its clock callback) for `N` joints.
pub fn start<const N: usize>(g: Gateway) -> Result<Running, String> {
    let shared = Arc::new(Shared::default());
    let callbacks = match g.side {
        Side::Console => relay::answer_pings(&g, &shared)?,
        Side::Patient => relay::take_pongs(&g, &shared)?,
    };
    let (side, link, clock) = (g.side, g.keys.name.clone(), g.clock);
    let thread_shared = Arc::clone(&shared);
    let thread = std::thread::Builder::new()
        .name(format!("gateway-{}", link))
        .spawn(move || relay::run::<N>(&g, &thread_shared))
        .map_err(|e| format!("cannot start the gateway thread: {e}"))?;
    Ok(Running {
        shared,
        side,
        link,
        clock,
        thread,
        _callbacks: Some(callbacks),
    })
}

impl Running {
    /// Whether the thread has stopped by itself (an error).
    pub fn has_stopped(&self) -> bool {
        self.thread.is_finished()
    }

    /// Stops the thread and returns what it measured.
    pub fn stop(self) -> GatewayReport {
        self.shared.stop.store(true, Ordering::Relaxed);
        let result = self
            .thread
            .join()
            .unwrap_or_else(|_| Err("the gateway thread panicked".into()));
        let offset = match self.side {
            Side::Patient => self.shared.sync.lock().ok().and_then(|t| {
                let e = t.last?;
                Some(OffsetReport {
                    estimate: e.offset_ns as f64 * 1e-3,
                    uncertainty: e.uncertainty_ns as f64 * 1e-3,
                    rtt: Some(e.rtt_ns as f64 * 1e-3),
                    samples: e.samples,
                    max_abs_estimate: t.max_abs_offset_ns as f64 * 1e-3,
                })
            }),
            // The console has the patient's last estimate, from its probes.
            Side::Console => {
                let (offset, uncertainty) = self.shared.offset();
                Some(OffsetReport {
                    estimate: offset as f64 * 1e-3,
                    uncertainty: uncertainty as f64 * 1e-3,
                    rtt: None,
                    samples: 0,
                    max_abs_estimate: offset.abs() as f64 * 1e-3,
                })
            }
        };
        let stream_in = match self.side {
            Side::Console => "force_feedback",
            Side::Patient => "master_cmd",
        };
        let mut report = GatewayReport {
            side: self.side,
            link: self.link,
            clock: self.clock,
            stream_in,
            network_delay_us: None,
            negative_delays: 0,
            counters: LinkCounters::default(),
            clock_offset_us: offset,
            error: None,
        };
        match result {
            Ok(s) => {
                report.network_delay_us = (!s.hist.is_empty()).then(|| s.hist.summary_us());
                report.negative_delays = s.hist.clamped_low();
                report.counters = s.counters;
            }
            Err(e) => report.error = Some(e),
        }
        report
    }
}

impl GatewayReport {
    /// Writes `dir/gateway-SIDE.json`.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        let name = format!("gateway-{}.json", side_name(self.side));
        crate::atomic_file::write_json(&dir.join(&name), self)
            .map_err(|e| format!("cannot write {name}: {e}"))
    }
}

/// `console` or `patient`.
pub fn side_name(side: Side) -> &'static str {
    match side {
        Side::Console => "console",
        Side::Patient => "patient",
    }
}
