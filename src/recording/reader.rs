//! Reading a recording: its header, every whole record, and where reading stopped.
//!
//! A damaged recording is read up to its last good record: [`Recording::damage`] says
//! at which byte reading stopped and why, and the records before it stay usable (a
//! replay replays them, then fails).

use std::path::Path;

use super::format::{DecodeError, Entry, Header, decode_entry, decode_header};

/// Where and why reading a recording stopped before its end.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset (from the file's start) of the record that could not be read.
    pub offset: u64,
    /// Why.
    pub error: DecodeError,
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "reading stopped at byte {}: {}", self.offset, self.error)
    }
}

/// A recording as read.
#[derive(Clone, Debug)]
pub struct Recording<const N: usize> {
    /// Its header.
    pub header: Header,
    /// Its readable records, in order, without the end record.
    pub entries: Vec<Entry<N>>,
    /// The end record's counts, if the recording has one.
    pub end: Option<EndCounts>,
    /// Set when reading stopped before the end of the file.
    pub damage: Option<Damage>,
    /// The file's size, bytes.
    pub bytes: u64,
}

/// What the end record says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EndCounts {
    /// Records the controller pushed.
    pub pushed: u64,
    /// Records the telemetry queue lost.
    pub lost: u64,
    /// Steps recorded: controller cycles that stepped the pipeline.
    pub steps: u64,
}

impl<const N: usize> Recording<N> {
    /// Whether the recording holds every record the controller pushed: an end record,
    /// no loss, no damage, and as many records as were pushed.
    pub fn is_complete(&self) -> bool {
        self.damage.is_none()
            && self
                .end
                .is_some_and(|e| e.lost == 0 && e.pushed == self.entries.len() as u64)
    }

    /// Why the recording is incomplete, in words (`None` when complete).
    pub fn incompleteness(&self) -> Option<String> {
        if let Some(d) = &self.damage {
            return Some(d.to_string());
        }
        match self.end {
            None => Some(
                "no end record: the controller did not close the recording (killed, or \
                 the file was cut at a record boundary)"
                    .into(),
            ),
            Some(e) if e.lost > 0 => Some(format!(
                "{} record(s) lost: the telemetry queue was full",
                e.lost
            )),
            Some(e) if e.pushed != self.entries.len() as u64 => Some(format!(
                "the end record counts {} record(s), the file holds {}",
                e.pushed,
                self.entries.len()
            )),
            Some(_) => None,
        }
    }
}

/// Why a recording could not be read at all.
#[derive(Debug)]
pub enum ReadError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The header is missing, damaged, of another version, or for another joint count.
    Header(String),
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io(e) => write!(f, "{e}"),
            Self::Header(e) => write!(f, "header: {e}"),
        }
    }
}

/// Reads the recording at `path`.
pub fn read<const N: usize>(path: &Path) -> Result<Recording<N>, ReadError> {
    let bytes = std::fs::read(path).map_err(ReadError::Io)?;
    parse(&bytes)
}

/// Reads a recording from its bytes.
pub fn parse<const N: usize>(bytes: &[u8]) -> Result<Recording<N>, ReadError> {
    let (header, joints, mut at) = decode_header(bytes).map_err(ReadError::Header)?;
    if usize::from(joints) != N {
        return Err(ReadError::Header(format!(
            "a recording of {joints} joints; this build's shell runs {N}"
        )));
    }
    let mut entries = Vec::new();
    let mut end = None;
    let mut damage = None;
    while at < bytes.len() {
        match decode_entry::<N>(&bytes[at..]) {
            Ok((
                Entry::End {
                    pushed,
                    lost,
                    steps,
                },
                used,
            )) => {
                end = Some(EndCounts {
                    pushed,
                    lost,
                    steps,
                });
                at += used;
                if at < bytes.len() {
                    damage = Some(Damage {
                        offset: at as u64,
                        error: DecodeError::AfterEnd,
                    });
                }
                break;
            }
            Ok((entry, used)) => {
                entries.push(entry);
                at += used;
            }
            Err(error) => {
                damage = Some(Damage {
                    offset: at as u64,
                    error,
                });
                break;
            }
        }
    }
    Ok(Recording {
        header,
        entries,
        end,
        damage,
        bytes: bytes.len() as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::format::{BuildId, RecordedScenario, encode_entry, encode_header};
    use rt_core::pipeline::StateArrival;
    use rt_core::safety::{SafetyEvent, StopCause};
    use rt_core::{JointState, Vector};

    fn header() -> Header {
        Header {
            format: "teleop-recording".into(),
            build: BuildId::current(),
            scenario: RecordedScenario {
                origin: "paper-sim-smc-dob".into(),
                text: "name = \"x\"\n".into(),
                base_dir: None,
                rate_hz: None,
                duration_s: Some(3.0),
                delay: Some("const:0.1".into()),
                safety_profile: "rt".into(),
            },
            t0_ns: 123,
            period_ns: 1_000_000,
            ticks: 3000,
            instance: "t".into(),
        }
    }

    /// One of every kind of record, with values whose bits matter (-0.0, subnormal).
    fn entries() -> Vec<Entry<2>> {
        vec![
            Entry::SafeStop {
                k: 1,
                cause: StopCause::DeadlineOverruns,
            },
            Entry::State {
                k: 2,
                now_ns: -5,
                arrival: StateArrival {
                    seq: 2,
                    t_send_ns: 7,
                    t_tick_ns: 8,
                    state: JointState {
                        q: Vector::<2>::new(-0.0, f64::MIN_POSITIVE / 2.0),
                        qd: Vector::<2>::new(1e300, -3.5),
                    },
                    force_n: 4.25,
                },
            },
            Entry::PlantBraked {
                k: 3,
                t_ns: 3_000_000,
                plant_tick: 2,
            },
            Entry::Step {
                k: 3,
                t_ns: 3_000_000,
                publish: 2,
                mode: 8,
                tau: [0.0, -0.0],
            },
            Entry::Event {
                k: 3,
                event: SafetyEvent::SafeStopEngaged {
                    t_ns: 3_000_000,
                    cause: StopCause::MasterLost,
                },
            },
        ]
    }

    fn file(with_end: bool) -> (Vec<u8>, Vec<usize>) {
        let mut bytes = encode_header(&header(), 2);
        let mut starts = Vec::new();
        for e in entries() {
            starts.push(bytes.len());
            encode_entry(&e, &mut bytes);
        }
        if with_end {
            starts.push(bytes.len());
            encode_entry::<2>(
                &Entry::End {
                    pushed: 5,
                    lost: 0,
                    steps: 4,
                },
                &mut bytes,
            );
        }
        (bytes, starts)
    }

    #[test]
    fn a_whole_recording_reads_back_bit_for_bit_and_complete() {
        let (bytes, _) = file(true);
        let rec = parse::<2>(&bytes).expect("reads");
        assert_eq!(rec.header, header());
        assert_eq!(rec.entries.len(), 5);
        for (a, b) in rec.entries.iter().zip(entries()) {
            // PartialEq on f64 would let -0.0 == 0.0 pass: compare the encodings.
            let (mut x, mut y) = (Vec::new(), Vec::new());
            encode_entry(a, &mut x);
            encode_entry(&b, &mut y);
            assert_eq!(x, y);
        }
        assert!(rec.is_complete(), "{:?}", rec.incompleteness());
    }

    #[test]
    fn a_truncated_recording_keeps_its_whole_records_and_names_the_offset() {
        let (bytes, starts) = file(true);
        // Cut inside the fourth record.
        let cut = starts[3] + 5;
        let rec = parse::<2>(&bytes[..cut]).expect("the header is whole");
        assert_eq!(rec.entries.len(), 3);
        assert!(!rec.is_complete());
        let d = rec.damage.expect("damaged");
        assert_eq!(d.offset, starts[3] as u64);
        assert_eq!(d.error, DecodeError::Truncated);
        assert!(d.to_string().contains(&format!("byte {}", starts[3])));
    }

    #[test]
    fn a_flipped_bit_is_caught_by_the_record_crc() {
        let (mut bytes, starts) = file(true);
        bytes[starts[1] + 20] ^= 0x10;
        let rec = parse::<2>(&bytes).expect("the header is whole");
        assert_eq!(rec.entries.len(), 1);
        let d = rec.damage.expect("damaged");
        assert_eq!(
            (d.offset, d.error),
            (starts[1] as u64, DecodeError::Checksum)
        );
    }

    #[test]
    fn without_its_end_record_a_recording_is_incomplete() {
        let (bytes, _) = file(false);
        let rec = parse::<2>(&bytes).expect("reads");
        assert_eq!(rec.entries.len(), 5);
        assert!(rec.damage.is_none());
        assert!(
            rec.incompleteness()
                .expect("incomplete")
                .contains("no end record")
        );
    }

    #[test]
    fn a_damaged_header_or_another_joint_count_is_refused() {
        let (mut bytes, _) = file(true);
        assert!(matches!(parse::<6>(&bytes), Err(ReadError::Header(e)) if e.contains("2 joints")));
        bytes[20] ^= 1;
        assert!(matches!(parse::<2>(&bytes), Err(ReadError::Header(e)) if e.contains("CRC")));
        assert!(matches!(parse::<2>(b"TELEOP"), Err(ReadError::Header(_))));
    }
}
