//! The gateway's thread: the local iceoryx2 stream out to zenoh, the remote zenoh stream
//! in to iceoryx2, and (on the patient side) the clock probes.
//!
//! It polls: every [`POLL`] it takes everything new from its iceoryx2 subscriber and puts
//! it on zenoh, and takes everything zenoh delivered into its FIFO and publishes it on
//! iceoryx2 with [`shm_bridge::Publisher::relay`], which keeps the sample's `seq` and
//! `sent_index`, so the receiving process counts a sample lost on zenoh as lost, and its
//! guards, delay line and watchdogs see exactly what crossed. The stamp `t_send_ns` is
//! mapped into the local CLOCK_MONOTONIC on the way in (through the offset estimate,
//! slewed: [`super::clock_sync::OffsetSlew`]), so every stamp a process reads is its own
//! host's clock, in the order it was sent.
//!
//! A normal thread (never SCHED_FIFO): zenoh allocates, and the polling costs up to
//! [`POLL`] of latency per crossing (docs/transport.md has the measured cost).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use shm_bridge::{
    Bridge, ForceFeedback, MasterCommand, Message, Publisher, Subscriber, monotonic_ns,
};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;

use super::clock_sync::OffsetSlew;
use super::wire::{Clock, OnWire, Ping, Pong};
use super::{DelayStats, Gateway, Shared, Side};

/// How often the thread polls its inputs.
pub const POLL: Duration = Duration::from_micros(100);

/// How often the patient probes the clock offset.
pub const PING_EVERY_NS: i64 = 50_000_000;

/// Samples zenoh may queue for the thread.
const FIFO: usize = 16_384;

/// The ports and counters of one direction's pair of streams.
struct Streams<Out: Message, In: Message> {
    from_local: Subscriber<Out>,
    to_zenoh: zenoh::pubsub::Publisher<'static>,
    from_zenoh: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    to_local: Publisher<In>,
}

/// Runs the gateway of `g` until `shared.stop`; returns its counters.
pub(super) fn run<const N: usize>(g: &Gateway, shared: &Shared) -> Result<DelayStats, String> {
    let bridge = Bridge::open(&g.instance, "gateway").map_err(|e| e.to_string())?;
    match g.side {
        Side::Console => pump(
            g,
            shared,
            &open::<MasterCommand<N>, ForceFeedback<N>>(g, &bridge)?,
        ),
        Side::Patient => pump(
            g,
            shared,
            &open::<ForceFeedback<N>, MasterCommand<N>>(g, &bridge)?,
        ),
    }
}

/// The patient's clock answers, stamped `t4` on zenoh's thread as they arrive.
pub(super) fn take_pongs(
    g: &Gateway,
    shared: &Arc<Shared>,
) -> Result<zenoh::pubsub::Subscriber<()>, String> {
    let shared = Arc::clone(shared);
    let clock = g.clock;
    g.session
        .declare_subscriber(g.keys.key("clock/pong"))
        .callback(move |sample: Sample| {
            let t4 = monotonic_ns() + clock.minus_monotonic_ns();
            if let Ok((pong, _)) = Pong::decode(&sample.payload().to_bytes()) {
                shared.add_pong(pong, t4);
            }
        })
        .wait()
        .map_err(|e| format!("zenoh subscriber clock/pong: {e}"))
}

fn open<Out: Message + OnWire, In: Message + OnWire>(
    g: &Gateway,
    bridge: &Bridge,
) -> Result<Streams<Out, In>, String> {
    let e = |e: shm_bridge::BridgeError| e.to_string();
    let z = |what: &str| {
        let what = what.to_string();
        move |e: zenoh::Error| format!("zenoh {what}: {e}")
    };
    let to_zenoh = g
        .session
        .declare_publisher(g.keys.key(Out::STREAM))
        // Block, not Drop: zenoh's Drop gives up on a sample when its queue is not
        // served within a millisecond (measured: 26 of 2966 lost on a loaded 2-core
        // VM); blocking costs this non-RT thread the wait, and a dead link still shows
        // as silence to the receiving process's watchdogs.
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(z(Out::STREAM))?;
    let from_zenoh = g
        .session
        .declare_subscriber(g.keys.key(In::STREAM))
        .with(zenoh::handlers::FifoChannel::new(FIFO))
        .wait()
        .map_err(z(In::STREAM))?;
    Ok(Streams {
        from_local: bridge.subscriber::<Out>().map_err(e)?,
        to_zenoh,
        from_zenoh,
        to_local: bridge.publisher::<In>().map_err(e)?,
    })
}

/// The loop: out, in, and the clock, until stopped.
fn pump<Out: Message + OnWire, In: Message + OnWire>(
    g: &Gateway,
    shared: &Shared,
    s: &Streams<Out, In>,
) -> Result<DelayStats, String> {
    let mut stats = DelayStats::new();
    let mut slew = OffsetSlew::default();
    let mut next_ping = 0;
    let mut next_connect = 0;
    let ping_pub = match g.side {
        Side::Patient => Some(
            g.session
                .declare_publisher(g.keys.key("clock/ping"))
                .express(true)
                .wait()
                .map_err(|e| format!("zenoh publisher clock/ping: {e}"))?,
        ),
        Side::Console => None,
    };
    while !shared.stop.load(Ordering::Relaxed) {
        let now = monotonic_ns();
        if now >= next_connect {
            // New local peers (the RT processes start after the gateway).
            let _ = s.from_local.connect();
            let _ = s.to_local.connect();
            next_connect = now + 100_000_000;
        }
        let to_wire = g.clock.minus_monotonic_ns();
        while let Some(mut m) = s.from_local.receive().map_err(|e| e.to_string())? {
            let (seq, t) = (m.seq(), m.t_send_ns());
            m.set_stamp(seq, t + to_wire);
            if s.to_zenoh.put(m.encode(g.clock)).wait().is_err() {
                stats.counters.put_errors += 1;
            }
        }
        while let Ok(Some(sample)) = s.from_zenoh.try_recv() {
            let arrival = monotonic_ns();
            match In::decode(&sample.payload().to_bytes()) {
                Ok((mut m, clock)) if clock == g.clock => {
                    let local = g.to_local_ns(m.t_send_ns(), shared, &mut slew, to_wire);
                    let seq = m.seq();
                    m.set_stamp(seq, local);
                    stats.record(arrival - local, g.profile_delay_ns(local, shared));
                    s.to_local.relay(m).map_err(|e| e.to_string())?;
                }
                _ => stats.counters.malformed += 1,
            }
        }
        if let Some(ping) = &ping_pub
            && now >= next_ping
        {
            let (offset_ns, uncertainty_ns) = shared.offset();
            let p = Ping {
                t1_ns: monotonic_ns() + to_wire,
                offset_ns,
                uncertainty_ns,
            };
            let _ = ping.put(p.encode(g.clock)).wait();
            next_ping = now + PING_EVERY_NS;
            shared.refresh(now + to_wire);
        }
        std::thread::sleep(POLL);
    }
    stats.counters.sent_out = s.from_local.stats().received;
    stats.counters.lost_locally = s.from_local.stats().lost;
    stats.counters.relayed_in = s.to_local.sent();
    Ok(stats)
}

/// The console's answer to the patient's probes, from zenoh's own thread (so `t2` and
/// `t3` are taken as the probe arrives, not at the relay's next poll). It also keeps the
/// patient's estimate, which the console maps its incoming stamps with.
pub(super) fn answer_pings(
    g: &Gateway,
    shared: &Arc<Shared>,
) -> Result<zenoh::pubsub::Subscriber<()>, String> {
    let session = g.session.clone();
    let pong_key = g.keys.key("clock/pong");
    let clock: Clock = g.clock;
    let shared = Arc::clone(shared);
    g.session
        .declare_subscriber(g.keys.key("clock/ping"))
        .callback(move |sample: Sample| {
            let t2 = monotonic_ns() + clock.minus_monotonic_ns();
            let Ok((ping, _)) = Ping::decode(&sample.payload().to_bytes()) else {
                return;
            };
            shared.offset_ns.store(ping.offset_ns, Ordering::Relaxed);
            shared
                .uncertainty_ns
                .store(ping.uncertainty_ns, Ordering::Relaxed);
            let t3 = monotonic_ns() + clock.minus_monotonic_ns();
            let pong = Pong {
                t1_ns: ping.t1_ns,
                t2_ns: t2,
                t3_ns: t3,
            };
            let _ = session
                .put(&pong_key, pong.encode(clock))
                .express(true)
                .wait();
        })
        .wait()
        .map_err(|e| format!("zenoh subscriber clock/ping: {e}"))
}
