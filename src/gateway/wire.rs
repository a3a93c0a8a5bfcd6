//! The bytes of every sample on zenoh, documented byte for byte in docs/transport.md so a
//! client in another language can read them (examples/zenoh_watch.py does, in Python).
//!
//! Every payload starts with the same 8-byte header, then the fields of the sample in
//! the order of its `#[repr(C)]` wire type (`shm_bridge::wire`), all little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `TLZ1` |
//! | 4 | kind: 1 `master_cmd`, 2 `force_feedback`, 3 clock ping, 4 clock pong |
//! | 5 | joints `N` (0 for the clock messages) |
//! | 6 | clock of the stamps: 0 CLOCK_MONOTONIC, 1 CLOCK_REALTIME, 2 CLOCK_TAI |
//! | 7 | 0 (reserved) |
//!
//! ```
//! use teleop::gateway::wire::{Clock, OnWire};
//! use shm_bridge::MasterCommand;
//! let mut cmd = MasterCommand::<2> { seq: 7, t_send_ns: -5, sent_index: 6, q: [1.0, 2.0], qd: [0.0; 2], qdd: [0.5; 2] };
//! let bytes = cmd.encode(Clock::Monotonic);
//! assert_eq!(bytes.len(), 8 + 24 + 3 * 2 * 8);
//! assert_eq!(&bytes[..8], b"TLZ1\x01\x02\x00\x00");
//! assert_eq!(MasterCommand::<2>::decode(&bytes), Ok((cmd, Clock::Monotonic)));
//! cmd.q[0] = f64::NAN; // a NaN crosses unchanged: the receiver's guards reject it
//! assert!(MasterCommand::<2>::decode(&cmd.encode(Clock::Monotonic)).unwrap().0.q[0].is_nan());
//! assert!(MasterCommand::<3>::decode(&bytes).is_err());
//! ```

use std::fmt;

use shm_bridge::{ForceFeedback, MasterCommand};

/// The magic at the start of every payload.
pub const MAGIC: [u8; 4] = *b"TLZ1";
/// Bytes of the header.
pub const HEADER_LEN: usize = 8;

/// Which clock a payload's stamps are read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Clock {
    /// Each host's own CLOCK_MONOTONIC; the clock-offset exchange maps between them.
    Monotonic,
    /// CLOCK_REALTIME, for hosts whose system clocks are PTP-synchronised.
    Realtime,
    /// CLOCK_TAI, for hosts whose system clocks are PTP-synchronised.
    Tai,
}

impl Clock {
    fn code(self) -> u8 {
        match self {
            Self::Monotonic => 0,
            Self::Realtime => 1,
            Self::Tai => 2,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Monotonic),
            1 => Some(Self::Realtime),
            2 => Some(Self::Tai),
            _ => None,
        }
    }

    /// `monotonic`, `realtime` or `tai`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Monotonic => "monotonic",
            Self::Realtime => "realtime",
            Self::Tai => "tai",
        }
    }

    /// This clock minus CLOCK_MONOTONIC now, ns (0 for `Monotonic`): a local stamp
    /// plus this is the stamp in this clock.
    pub fn minus_monotonic_ns(self) -> i64 {
        let id = match self {
            Self::Monotonic => return 0,
            Self::Realtime => libc::CLOCK_REALTIME,
            Self::Tai => libc::CLOCK_TAI,
        };
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        let before = shm_bridge::monotonic_ns();
        // SAFETY: `ts` is a valid, writable timespec.
        unsafe { libc::clock_gettime(id, &mut ts) };
        let after = shm_bridge::monotonic_ns();
        ts.tv_sec * 1_000_000_000 + ts.tv_nsec - (before + (after - before) / 2)
    }
}

/// Why a payload was not decoded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Fewer or more bytes than the kind has.
    Length { expected: usize, got: usize },
    /// The header is not `TLZ1`, the kind or joint count differs, or the clock is unknown.
    Header(String),
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Length { expected, got } => {
                write!(f, "payload of {got} bytes, expected {expected}")
            }
            Self::Header(why) => write!(f, "bad header: {why}"),
        }
    }
}

/// A sample with a zenoh encoding.
pub trait OnWire: Sized {
    /// The header's kind byte.
    const KIND: u8;
    /// The bytes of the sample, header first.
    fn encode(&self, clock: Clock) -> Vec<u8>;
    /// The sample and the clock of its stamps.
    fn decode(bytes: &[u8]) -> Result<(Self, Clock), WireError>;
}

/// Writes the header and returns the buffer to append the fields to.
fn header(kind: u8, joints: usize, clock: Clock, body: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(HEADER_LEN + body);
    v.extend_from_slice(&MAGIC);
    v.extend_from_slice(&[kind, joints as u8, clock.code(), 0]);
    v
}

/// Reads `bytes` as header and `words` 8-byte little-endian words.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn open(
        bytes: &'a [u8],
        kind: u8,
        joints: usize,
        words: usize,
    ) -> Result<(Self, Clock), WireError> {
        let expected = HEADER_LEN + 8 * words;
        if bytes.len() != expected {
            return Err(WireError::Length {
                expected,
                got: bytes.len(),
            });
        }
        if bytes[..4] != MAGIC {
            return Err(WireError::Header(format!("magic {:?}", &bytes[..4])));
        }
        if bytes[4] != kind || bytes[5] as usize != joints {
            return Err(WireError::Header(format!(
                "kind {} with {} joints, expected kind {kind} with {joints}",
                bytes[4], bytes[5]
            )));
        }
        let clock = Clock::from_code(bytes[6])
            .ok_or_else(|| WireError::Header(format!("clock code {}", bytes[6])))?;
        Ok((
            Self {
                bytes,
                at: HEADER_LEN,
            },
            clock,
        ))
    }

    fn word(&mut self) -> [u8; 8] {
        let mut w = [0u8; 8];
        w.copy_from_slice(&self.bytes[self.at..self.at + 8]);
        self.at += 8;
        w
    }

    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.word())
    }

    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.word())
    }

    fn f64s<const N: usize>(&mut self) -> [f64; N] {
        core::array::from_fn(|_| f64::from_le_bytes(self.word()))
    }
}

fn put_f64s(v: &mut Vec<u8>, xs: &[f64]) {
    for x in xs {
        v.extend_from_slice(&x.to_le_bytes());
    }
}

fn put_stamps(v: &mut Vec<u8>, seq: u64, t_send_ns: i64, sent_index: u64) {
    v.extend_from_slice(&seq.to_le_bytes());
    v.extend_from_slice(&t_send_ns.to_le_bytes());
    v.extend_from_slice(&sent_index.to_le_bytes());
}

impl<const N: usize> OnWire for MasterCommand<N> {
    const KIND: u8 = 1;

    fn encode(&self, clock: Clock) -> Vec<u8> {
        let mut v = header(Self::KIND, N, clock, 24 + 24 * N);
        put_stamps(&mut v, self.seq, self.t_send_ns, self.sent_index);
        for xs in [&self.q, &self.qd, &self.qdd] {
            put_f64s(&mut v, xs);
        }
        v
    }

    fn decode(bytes: &[u8]) -> Result<(Self, Clock), WireError> {
        let (mut r, clock) = Reader::open(bytes, Self::KIND, N, 3 + 3 * N)?;
        let cmd = Self {
            seq: r.u64(),
            t_send_ns: r.i64(),
            sent_index: r.u64(),
            q: r.f64s(),
            qd: r.f64s(),
            qdd: r.f64s(),
        };
        Ok((cmd, clock))
    }
}

impl<const N: usize> OnWire for ForceFeedback<N> {
    const KIND: u8 = 2;

    fn encode(&self, clock: Clock) -> Vec<u8> {
        let mut v = header(Self::KIND, N, clock, 24 + 8 * N);
        put_stamps(&mut v, self.seq, self.t_send_ns, self.sent_index);
        put_f64s(&mut v, &self.force);
        v
    }

    fn decode(bytes: &[u8]) -> Result<(Self, Clock), WireError> {
        let (mut r, clock) = Reader::open(bytes, Self::KIND, N, 3 + N)?;
        let fb = Self {
            seq: r.u64(),
            t_send_ns: r.i64(),
            sent_index: r.u64(),
            force: r.f64s(),
        };
        Ok((fb, clock))
    }
}

/// The patient's clock probe: its send time `t1` (patient clock), and its current
/// estimate of `console clock - patient clock` and its uncertainty (both 0 before the
/// first estimate), which the console reports and maps its feedback stamps with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ping {
    pub t1_ns: i64,
    pub offset_ns: i64,
    pub uncertainty_ns: i64,
}

/// The console's answer: the probe's `t1`, its arrival `t2` and the answer's send time
/// `t3` (console clock).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pong {
    pub t1_ns: i64,
    pub t2_ns: i64,
    pub t3_ns: i64,
}

fn three_words(kind: u8, clock: Clock, w: [i64; 3]) -> Vec<u8> {
    let mut v = header(kind, 0, clock, 24);
    for x in w {
        v.extend_from_slice(&x.to_le_bytes());
    }
    v
}

fn read_three(bytes: &[u8], kind: u8) -> Result<([i64; 3], Clock), WireError> {
    let (mut r, clock) = Reader::open(bytes, kind, 0, 3)?;
    Ok(([r.i64(), r.i64(), r.i64()], clock))
}

impl OnWire for Ping {
    const KIND: u8 = 3;

    fn encode(&self, clock: Clock) -> Vec<u8> {
        three_words(
            Self::KIND,
            clock,
            [self.t1_ns, self.offset_ns, self.uncertainty_ns],
        )
    }

    fn decode(bytes: &[u8]) -> Result<(Self, Clock), WireError> {
        let ([t1_ns, offset_ns, uncertainty_ns], clock) = read_three(bytes, Self::KIND)?;
        Ok((
            Self {
                t1_ns,
                offset_ns,
                uncertainty_ns,
            },
            clock,
        ))
    }
}

impl OnWire for Pong {
    const KIND: u8 = 4;

    fn encode(&self, clock: Clock) -> Vec<u8> {
        three_words(Self::KIND, clock, [self.t1_ns, self.t2_ns, self.t3_ns])
    }

    fn decode(bytes: &[u8]) -> Result<(Self, Clock), WireError> {
        let ([t1_ns, t2_ns, t3_ns], clock) = read_three(bytes, Self::KIND)?;
        Ok((
            Self {
                t1_ns,
                t2_ns,
                t3_ns,
            },
            clock,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feedback_and_clock_messages_round_trip_and_reject_other_kinds() {
        let fb = ForceFeedback::<2> {
            seq: u64::MAX,
            t_send_ns: i64::MIN,
            sent_index: 3,
            force: [-0.0, 1e300],
        };
        let bytes = fb.encode(Clock::Tai);
        assert_eq!(bytes.len(), 8 + 24 + 16);
        assert_eq!(ForceFeedback::decode(&bytes), Ok((fb, Clock::Tai)));
        assert!(MasterCommand::<2>::decode(&bytes).is_err());
        let ping = Ping {
            t1_ns: 1,
            offset_ns: -2,
            uncertainty_ns: 3,
        };
        assert_eq!(
            Ping::decode(&ping.encode(Clock::Monotonic)),
            Ok((ping, Clock::Monotonic))
        );
        assert!(Pong::decode(&ping.encode(Clock::Monotonic)).is_err());
        let mut bad = bytes.clone();
        bad[6] = 9;
        assert!(ForceFeedback::<2>::decode(&bad).is_err());
        assert!(ForceFeedback::<2>::decode(&bytes[..20]).is_err());
    }
}
