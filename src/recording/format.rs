//! The recording's byte layout, version 1 (docs/recording.md gives it byte for byte).
//!
//! A recording is a header and a sequence of records, all little-endian:
//!
//! - **header**: the magic `TELEOPRC`, the format version (`u16`), the joint count `N`
//!   (`u16`), the length of the JSON text that follows (`u32`), that JSON
//!   ([`Header`]: build, scenario as resolved, tick grid), and a CRC-32 (IEEE) of all
//!   the header's bytes before it;
//! - **records**: a tag (`u8`), the payload length (`u16`), the payload, and a CRC-32 of
//!   the tag, length and payload. Each record is one [`Entry`]; `f64` values are their
//!   IEEE-754 bits, so a replay compares them exactly.
//!
//! ```
//! use teleop::recording::format::{Entry, decode_entry, encode_entry};
//! let step = Entry::<2>::Step {
//!     k: 7,
//!     t_ns: 7_000_000,
//!     publish: 1,
//!     mode: 1,
//!     tau: [0.25, -1.5],
//! };
//! let mut bytes = Vec::new();
//! encode_entry(&step, &mut bytes);
//! let (decoded, used) = decode_entry::<2>(&bytes).expect("one whole record");
//! assert_eq!((decoded, used), (step, bytes.len()));
//! ```

use rt_core::pipeline::{MasterArrival, Publish, SlaveOutput, StateArrival};
use rt_core::safety::{MasterMode, PlantTransition, SafetyEvent, StopCause};
use rt_core::{JointState, MasterSample, Vector};
use serde::{Deserialize, Serialize};

/// The first eight bytes of every recording.
pub const MAGIC: [u8; 8] = *b"TELEOPRC";
/// The format version this build writes and reads.
pub const VERSION: u16 = 1;
/// Bytes before the header's JSON: magic, version, joints, JSON length.
pub const PREAMBLE_LEN: usize = 16;
/// Bytes of a record's frame around its payload: tag, length, CRC.
pub const FRAME_LEN: usize = 7;

/// Record tags.
pub mod tag {
    /// [`Entry::Master`](super::Entry::Master).
    pub const MASTER: u8 = 1;
    /// [`Entry::State`](super::Entry::State).
    pub const STATE: u8 = 2;
    /// [`Entry::PlantBraked`](super::Entry::PlantBraked).
    pub const PLANT_BRAKED: u8 = 3;
    /// [`Entry::SafeStop`](super::Entry::SafeStop).
    pub const SAFE_STOP: u8 = 4;
    /// [`Entry::Step`](super::Entry::Step).
    pub const STEP: u8 = 5;
    /// [`Entry::Event`](super::Entry::Event).
    pub const EVENT: u8 = 6;
    /// [`Entry::End`](super::Entry::End).
    pub const END: u8 = 127;
}

/// What the recording says of itself: written once, before the first record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Always `"teleop-recording"`.
    pub format: String,
    /// The build that recorded it.
    pub build: BuildId,
    /// The scenario as the controller loaded it: its text and the overrides, so that
    /// loading them again gives the same resolved scenario.
    pub scenario: RecordedScenario,
    /// CLOCK_MONOTONIC time of tick 0, ns (the pipeline's start).
    pub t0_ns: i64,
    /// The control period, ns.
    pub period_ns: i64,
    /// Ticks planned.
    pub ticks: u64,
    /// The run's shared-memory instance.
    pub instance: String,
}

/// Which build wrote a recording.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BuildId {
    /// The `teleop` crate's version.
    pub version: String,
    /// `git describe --always --dirty` of the source tree at build time, or `unknown`.
    pub git: String,
    /// `release` or `debug`.
    pub profile: String,
}

impl BuildId {
    /// This build.
    pub fn current() -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION").into(),
            git: env!("TELEOP_GIT_DESCRIBE").into(),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            }
            .into(),
        }
    }
}

/// The scenario of a recording: what `scenario::parse` is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedScenario {
    /// The built-in name or the file path it was loaded from.
    pub origin: String,
    /// The scenario's TOML text.
    pub text: String,
    /// The directory relative trajectory files are looked up in, if it came from a file.
    pub base_dir: Option<String>,
    /// `--rate-hz`.
    pub rate_hz: Option<f64>,
    /// `--duration`.
    pub duration_s: Option<f64>,
    /// `--delay`, as given (`const:SECONDS` or `paper-piecewise`).
    pub delay: Option<String>,
    /// The safety profile the scenario resolved to (`rt` or `non-rt`).
    pub safety_profile: String,
}

/// One record: an input the controller's pipeline was given, or what it gave back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Entry<const N: usize> {
    /// A master sample offered at tick `k` with the clock reading `now_ns`.
    Master {
        /// The controller tick.
        k: u64,
        /// The clock reading the pipeline's guards were given, ns.
        now_ns: i64,
        /// The sample.
        arrival: MasterArrival<N>,
    },
    /// A plant state offered at tick `k`.
    State {
        /// The controller tick.
        k: u64,
        /// The clock reading the pipeline's guards were given, ns.
        now_ns: i64,
        /// The state.
        arrival: StateArrival<N>,
    },
    /// The plant reported its brake engaged (`SlavePipeline::plant_braked`).
    PlantBraked {
        /// The controller tick.
        k: u64,
        /// The tick time given, ns.
        t_ns: i64,
        /// The plant's tick of the brake.
        plant_tick: u64,
    },
    /// The shell asked for the safe stop (`SlavePipeline::request_safe_stop`), before
    /// the step of tick `k`.
    SafeStop {
        /// The controller tick.
        k: u64,
        /// Why.
        cause: StopCause,
    },
    /// The step of tick `k` and what it decided: the value a replay must reproduce.
    Step {
        /// The controller tick.
        k: u64,
        /// The tick time the pipeline was stepped at, ns.
        t_ns: i64,
        /// 0 nothing, 1 torque, 2 brake request ([`publish_code`]).
        publish: u8,
        /// `SlaveMode::code`.
        mode: u8,
        /// The torque published (zero unless `publish` is 1), N m.
        tau: [f64; N],
    },
    /// A safety event of the step of tick `k`.
    Event {
        /// The controller tick.
        k: u64,
        /// The event.
        event: SafetyEvent,
    },
    /// The last record of a recording the controller closed: what it pushed and what the
    /// telemetry queue lost. A recording without one is incomplete.
    End {
        /// Records pushed by the controller's cycle (this one not counted).
        pushed: u64,
        /// Records the telemetry queue dropped because it was full.
        lost: u64,
        /// Steps recorded: controller cycles that stepped the pipeline.
        steps: u64,
    },
}

impl<const N: usize> Entry<N> {
    /// The controller tick of the record (`None` for [`Entry::End`]).
    pub fn tick(&self) -> Option<u64> {
        match *self {
            Self::Master { k, .. }
            | Self::State { k, .. }
            | Self::PlantBraked { k, .. }
            | Self::SafeStop { k, .. }
            | Self::Step { k, .. }
            | Self::Event { k, .. } => Some(k),
            Self::End { .. } => None,
        }
    }

    /// The record of one step's result.
    pub fn step(k: u64, out: &SlaveOutput<N>) -> Self {
        Self::Step {
            k,
            t_ns: out.t_ns,
            publish: publish_code(out.publish),
            mode: out.mode.code(),
            tau: out.tau.into(),
        }
    }
}

/// The numeric code of what a step publishes: 0 nothing, 1 torque, 2 brake request.
pub const fn publish_code(p: Publish) -> u8 {
    match p {
        Publish::Nothing => 0,
        Publish::Torque => 1,
        Publish::Brake => 2,
    }
}

const fn stop_code(c: StopCause) -> u8 {
    match c {
        StopCause::MasterLost => 0,
        StopCause::DeadlineOverruns => 1,
        StopCause::Requested => 2,
        StopCause::FollowingError => 3,
    }
}

fn stop_of(code: u8) -> Option<StopCause> {
    Some(match code {
        0 => StopCause::MasterLost,
        1 => StopCause::DeadlineOverruns,
        2 => StopCause::Requested,
        3 => StopCause::FollowingError,
        _ => return None,
    })
}

const fn master_mode_code(m: MasterMode) -> u8 {
    match m {
        MasterMode::Live => 0,
        MasterMode::Holding => 1,
        MasterMode::SafeStop => 2,
        MasterMode::Resuming => 3,
    }
}

fn master_mode_of(code: u8) -> Option<MasterMode> {
    Some(match code {
        0 => MasterMode::Live,
        1 => MasterMode::Holding,
        2 => MasterMode::SafeStop,
        3 => MasterMode::Resuming,
        _ => return None,
    })
}

/// Appends little-endian fields to a payload.
struct Put<'a>(&'a mut Vec<u8>);

impl Put<'_> {
    fn u8(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn i64(&mut self, v: i64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// An arrival's first fields: the tick it was offered at, the clock reading, and the
    /// sample's `seq`, `t_send_ns` and `t_tick_ns`.
    fn head(&mut self, k: u64, now_ns: i64, (seq, sent, tick): (u64, i64, i64)) -> &mut Self {
        self.u64(k).i64(now_ns).u64(seq).i64(sent).i64(tick)
    }
    fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.0.extend_from_slice(&x.to_bits().to_le_bytes());
        }
        self
    }
}

/// Reads little-endian fields from a payload; `None` past its end.
struct Take<'a>(&'a [u8]);

impl Take<'_> {
    fn bytes<const K: usize>(&mut self) -> Option<[u8; K]> {
        let (head, rest) = self.0.split_first_chunk::<K>()?;
        self.0 = rest;
        Some(*head)
    }
    fn u8(&mut self) -> Option<u8> {
        self.bytes::<1>().map(|b| b[0])
    }
    fn u64(&mut self) -> Option<u64> {
        self.bytes().map(u64::from_le_bytes)
    }
    fn i64(&mut self) -> Option<i64> {
        self.bytes().map(i64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    /// A sample's `seq`, `t_send_ns` and `t_tick_ns`.
    fn stamps(&mut self) -> Option<(u64, i64, i64)> {
        Some((self.u64()?, self.i64()?, self.i64()?))
    }
    fn vector<const N: usize>(&mut self) -> Option<Vector<N>> {
        let mut v = Vector::<N>::zeros();
        for x in v.iter_mut() {
            *x = self.f64()?;
        }
        Some(v)
    }
}

/// Event kinds in an [`Entry::Event`] payload.
mod event_kind {
    pub const MASTER: u8 = 1;
    pub const PLANT_STARTED: u8 = 2;
    pub const PLANT_LOST: u8 = 3;
    pub const SAFE_STOP: u8 = 4;
    pub const PLANT_BRAKED: u8 = 5;
}

/// An event's payload after `k`: kind, `t_ns`, then two fields whose meaning the kind
/// gives (docs/recording.md).
fn put_event(p: &mut Put<'_>, e: &SafetyEvent) {
    match *e {
        SafetyEvent::Master(m) => p
            .u8(event_kind::MASTER)
            .i64(m.t_ns)
            .u64(u64::from(master_mode_code(m.from)))
            .u64(u64::from(master_mode_code(m.to))),
        SafetyEvent::PlantState(PlantTransition::Started { t_ns }) => {
            p.u8(event_kind::PLANT_STARTED).i64(t_ns).u64(0).u64(0)
        }
        SafetyEvent::PlantState(PlantTransition::Lost {
            t_ns,
            missed_periods,
            last_stamp_ns,
        }) => p
            .u8(event_kind::PLANT_LOST)
            .i64(t_ns)
            .u64(u64::from(missed_periods))
            .i64(last_stamp_ns),
        SafetyEvent::SafeStopEngaged { t_ns, cause } => p
            .u8(event_kind::SAFE_STOP)
            .i64(t_ns)
            .u64(u64::from(stop_code(cause)))
            .u64(0),
        SafetyEvent::PlantBraked { t_ns, plant_tick } => p
            .u8(event_kind::PLANT_BRAKED)
            .i64(t_ns)
            .u64(plant_tick)
            .u64(0),
    };
}

fn take_event(t: &mut Take<'_>) -> Option<SafetyEvent> {
    let kind = t.u8()?;
    let t_ns = t.i64()?;
    let a = t.u64()?;
    let b = t.u64()?;
    let small = |v: u64| u8::try_from(v).ok();
    Some(match kind {
        event_kind::MASTER => SafetyEvent::Master(rt_core::safety::MasterTransition {
            t_ns,
            from: master_mode_of(small(a)?)?,
            to: master_mode_of(small(b)?)?,
        }),
        event_kind::PLANT_STARTED => SafetyEvent::PlantState(PlantTransition::Started { t_ns }),
        event_kind::PLANT_LOST => SafetyEvent::PlantState(PlantTransition::Lost {
            t_ns,
            missed_periods: u32::try_from(a).ok()?,
            last_stamp_ns: b as i64,
        }),
        event_kind::SAFE_STOP => SafetyEvent::SafeStopEngaged {
            t_ns,
            cause: stop_of(small(a)?)?,
        },
        event_kind::PLANT_BRAKED => SafetyEvent::PlantBraked {
            t_ns,
            plant_tick: a,
        },
        _ => return None,
    })
}

/// Appends `entry`, framed (tag, length, payload, CRC-32), to `out`.
pub fn encode_entry<const N: usize>(entry: &Entry<N>, out: &mut Vec<u8>) {
    let start = out.len();
    out.extend_from_slice(&[0, 0, 0]);
    let mut p = Put(out);
    let tag = match entry {
        Entry::Master { k, now_ns, arrival } => {
            let s = &arrival.sample;
            p.head(
                *k,
                *now_ns,
                (arrival.seq, arrival.t_send_ns, arrival.t_tick_ns),
            );
            p.f64s(s.q.as_slice()).f64s(s.qd.as_slice());
            p.f64s(s.qdd.as_slice());
            tag::MASTER
        }
        Entry::State { k, now_ns, arrival } => {
            let s = &arrival.state;
            p.head(
                *k,
                *now_ns,
                (arrival.seq, arrival.t_send_ns, arrival.t_tick_ns),
            );
            p.f64s(s.q.as_slice()).f64s(s.qd.as_slice());
            p.f64s(&[arrival.force_n]);
            tag::STATE
        }
        Entry::PlantBraked {
            k,
            t_ns,
            plant_tick,
        } => {
            p.u64(*k).i64(*t_ns).u64(*plant_tick);
            tag::PLANT_BRAKED
        }
        Entry::SafeStop { k, cause } => {
            p.u64(*k).u8(stop_code(*cause));
            tag::SAFE_STOP
        }
        Entry::Step {
            k,
            t_ns,
            publish,
            mode,
            tau,
        } => {
            p.u64(*k).i64(*t_ns).u8(*publish).u8(*mode).f64s(tau);
            tag::STEP
        }
        Entry::Event { k, event } => {
            p.u64(*k);
            put_event(&mut p, event);
            tag::EVENT
        }
        Entry::End {
            pushed,
            lost,
            steps,
        } => {
            p.u64(*pushed).u64(*lost).u64(*steps);
            tag::END
        }
    };
    let len = u16::try_from(out.len() - start - 3).expect("records are far below 64 KiB");
    out[start] = tag;
    out[start + 1..start + 3].copy_from_slice(&len.to_le_bytes());
    let crc = crc32fast::hash(&out[start..]);
    Put(out).u32(crc);
}

/// Why a record could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// The bytes end inside the record (a truncated recording).
    Truncated,
    /// The CRC does not match the bytes (a corrupted recording).
    Checksum,
    /// A tag this version does not know.
    UnknownTag(u8),
    /// The payload's length or a field's value does not fit the tag.
    Malformed(u8),
    /// Bytes follow the end record.
    AfterEnd,
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated => write!(f, "the file ends inside a record (truncated)"),
            Self::Checksum => write!(f, "the record's CRC-32 does not match (corrupted)"),
            Self::UnknownTag(t) => write!(f, "unknown record tag {t}"),
            Self::Malformed(t) => write!(f, "record tag {t}: payload does not fit the tag"),
            Self::AfterEnd => write!(f, "bytes follow the end record"),
        }
    }
}

/// Reads the record at the start of `bytes`: the entry and the bytes it took.
pub fn decode_entry<const N: usize>(bytes: &[u8]) -> Result<(Entry<N>, usize), DecodeError> {
    let [tag, l0, l1] = *bytes.first_chunk::<3>().ok_or(DecodeError::Truncated)?;
    let len = usize::from(u16::from_le_bytes([l0, l1]));
    let total = FRAME_LEN + len;
    let frame = bytes.get(..total).ok_or(DecodeError::Truncated)?;
    let crc = u32::from_le_bytes(frame[3 + len..].try_into().expect("4 bytes"));
    if crc32fast::hash(&frame[..3 + len]) != crc {
        return Err(DecodeError::Checksum);
    }
    let mut t = Take(&frame[3..3 + len]);
    let entry = decode_payload::<N>(tag, &mut t)?;
    if !t.0.is_empty() {
        return Err(DecodeError::Malformed(tag));
    }
    Ok((entry, total))
}

fn decode_payload<const N: usize>(tag: u8, t: &mut Take<'_>) -> Result<Entry<N>, DecodeError> {
    let bad = DecodeError::Malformed(tag);
    let entry = match tag {
        tag::MASTER => (|| {
            let (k, now_ns, (seq, t_send_ns, t_tick_ns)) = (t.u64()?, t.i64()?, t.stamps()?);
            let sample = MasterSample {
                q: t.vector()?,
                qd: t.vector()?,
                qdd: t.vector()?,
            };
            let arrival = MasterArrival {
                seq,
                t_send_ns,
                t_tick_ns,
                sample,
            };
            Some(Entry::Master { k, now_ns, arrival })
        })(),
        tag::STATE => (|| {
            let (k, now_ns, (seq, t_send_ns, t_tick_ns)) = (t.u64()?, t.i64()?, t.stamps()?);
            let state = JointState {
                q: t.vector()?,
                qd: t.vector()?,
            };
            let force_n = t.f64()?;
            let arrival = StateArrival {
                seq,
                t_send_ns,
                t_tick_ns,
                state,
                force_n,
            };
            Some(Entry::State { k, now_ns, arrival })
        })(),
        tag::PLANT_BRAKED => (|| {
            Some(Entry::PlantBraked {
                k: t.u64()?,
                t_ns: t.i64()?,
                plant_tick: t.u64()?,
            })
        })(),
        tag::SAFE_STOP => (|| {
            Some(Entry::SafeStop {
                k: t.u64()?,
                cause: stop_of(t.u8()?)?,
            })
        })(),
        tag::STEP => (|| {
            let (k, t_ns, publish, mode) = (t.u64()?, t.i64()?, t.u8()?, t.u8()?);
            let tau: [f64; N] = t.vector::<N>()?.into();
            Some(Entry::Step {
                k,
                t_ns,
                publish,
                mode,
                tau,
            })
        })(),
        tag::EVENT => (|| {
            Some(Entry::Event {
                k: t.u64()?,
                event: take_event(t)?,
            })
        })(),
        tag::END => (|| {
            Some(Entry::End {
                pushed: t.u64()?,
                lost: t.u64()?,
                steps: t.u64()?,
            })
        })(),
        other => return Err(DecodeError::UnknownTag(other)),
    };
    entry.ok_or(bad)
}

/// The header's bytes: preamble, JSON, CRC-32.
pub fn encode_header(header: &Header, joints: u16) -> Vec<u8> {
    let json = serde_json::to_vec(header).expect("the header serializes");
    let mut out = Vec::with_capacity(PREAMBLE_LEN + json.len() + 4);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&joints.to_le_bytes());
    let len = u32::try_from(json.len()).expect("a header below 4 GiB");
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&json);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Reads the header at the start of `bytes`: it, the joint count, and the bytes it took.
pub fn decode_header(bytes: &[u8]) -> Result<(Header, u16, usize), String> {
    let pre = bytes
        .first_chunk::<PREAMBLE_LEN>()
        .ok_or("the file is shorter than the 16-byte preamble")?;
    if pre[..8] != MAGIC {
        return Err("not a teleop recording (the first 8 bytes are not `TELEOPRC`)".into());
    }
    let version = u16::from_le_bytes([pre[8], pre[9]]);
    if version != VERSION {
        return Err(format!(
            "format version {version}; this build reads version {VERSION}"
        ));
    }
    let joints = u16::from_le_bytes([pre[10], pre[11]]);
    let len = u32::from_le_bytes([pre[12], pre[13], pre[14], pre[15]]) as usize;
    let end = PREAMBLE_LEN + len;
    let crc_bytes = bytes
        .get(end..end + 4)
        .ok_or("the file ends inside the header (truncated)")?;
    let crc = u32::from_le_bytes(crc_bytes.try_into().expect("4 bytes"));
    if crc32fast::hash(&bytes[..end]) != crc {
        return Err("the header's CRC-32 does not match (corrupted)".into());
    }
    let header: Header = serde_json::from_slice(&bytes[PREAMBLE_LEN..end])
        .map_err(|e| format!("the header's JSON: {e}"))?;
    Ok((header, joints, end + 4))
}
