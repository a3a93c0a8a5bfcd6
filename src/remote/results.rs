//! The master's result files, from the console to the patient after the run, so the
//! patient's summary joins the three processes' results as `teleop run` does.
//!
//! The console puts one payload on `teleop/<link>/results/master` every 0.5 s until the
//! patient acknowledges it on `results/ack` (at most [`SEND_FOR`]): a little-endian `u32`
//! length of `master.json`, its bytes, then the bytes of `master.csv` (or of the
//! `master.csv.tmp` a killed master left). The patient writes them into its results
//! directory; when nothing comes (the console was lost), its summary says the master left
//! no results, beside the controller's own account of the lost master.

use std::path::Path;
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;

use crate::gateway::Keys;
use crate::gateway::session::put_until_acked;

/// How long the console offers the results.
pub const SEND_FOR: Duration = Duration::from_secs(10);

/// How long the patient waits for them after its own processes ended.
pub const WAIT_FOR: Duration = Duration::from_secs(10);

/// The patient's subscription, declared before the run so nothing is missed.
pub struct Receiver {
    sub: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
}

impl Receiver {
    pub fn declare(session: &zenoh::Session, keys: &Keys) -> Result<Self, String> {
        let sub = session
            .declare_subscriber(keys.key("results/master"))
            .wait()
            .map_err(|e| format!("zenoh subscriber results/master: {e}"))?;
        Ok(Self { sub })
    }

    /// Waits for the files (while the console is connected), writes them into `dir`.
    pub fn take(self, session: &zenoh::Session, keys: &Keys, dir: &Path) -> Result<(), String> {
        let until = Instant::now() + WAIT_FOR;
        let mut alone_since: Option<Instant> = None;
        while Instant::now() < until {
            if let Ok(Some(s)) = self.sub.recv_timeout(Duration::from_millis(100)) {
                let bytes = s.payload().to_bytes();
                let (json, csv) = split(&bytes)?;
                let write = |name: &str, data: &[u8]| {
                    crate::atomic_file::write_atomic(&dir.join(name), data)
                        .map_err(|e| format!("cannot write {name}: {e}"))
                };
                write("master.json", json)?;
                write("master.csv", csv)?;
                let _ = session.put(keys.key("results/ack"), b"ok".to_vec()).wait();
                return Ok(());
            }
            // A console that is gone will not send them.
            let peers = session.info().peers_zid().wait().count();
            match (peers, alone_since) {
                (0, None) => alone_since = Some(Instant::now()),
                (0, Some(t)) if t.elapsed() > Duration::from_secs(2) => break,
                (0, Some(_)) => {}
                _ => alone_since = None,
            }
        }
        Err("the master's results did not arrive from the console (the console was lost or stopped early)".into())
    }
}

fn split(bytes: &[u8]) -> Result<(&[u8], &[u8]), String> {
    let bad = || "a malformed results payload from the console".to_string();
    let len = u32::from_le_bytes(
        bytes
            .get(..4)
            .ok_or_else(bad)?
            .try_into()
            .map_err(|_| bad())?,
    ) as usize;
    let json = bytes.get(4..4 + len).ok_or_else(bad)?;
    Ok((json, &bytes[4 + len..]))
}

/// The console: offers `dir`'s master files until acknowledged.
pub fn send(session: &zenoh::Session, keys: &Keys, dir: &Path) -> Result<(), String> {
    let json = std::fs::read(dir.join("master.json"))
        .map_err(|e| format!("the master left no master.json: {e}"))?;
    let csv = std::fs::read(dir.join("master.csv"))
        .or_else(|_| std::fs::read(dir.join("master.csv.tmp")))
        .map_err(|e| format!("the master left no master.csv: {e}"))?;
    let mut payload = Vec::with_capacity(4 + json.len() + csv.len());
    payload.extend_from_slice(&(json.len() as u32).to_le_bytes());
    payload.extend_from_slice(&json);
    payload.extend_from_slice(&csv);
    let leaves = ("results/master", "results/ack");
    let every = Duration::from_millis(500);
    if put_until_acked(session, keys, leaves, &payload, every, SEND_FOR)? {
        Ok(())
    } else {
        Err(format!(
            "the patient did not take the master's results within {} s",
            SEND_FOR.as_secs()
        ))
    }
}
