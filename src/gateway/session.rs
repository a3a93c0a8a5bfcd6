//! The zenoh session of one side and the key expressions of a link.
//!
//! A session is a zenoh peer that listens on or connects to the given endpoints (zenoh's
//! form, `tcp/10.0.0.2:7447`), with multicast scouting off (the two sides find each
//! other through the endpoints only, so two links on one network do not mix). A peer that
//! connects retries in the background until the other side is there.

use std::time::{Duration, Instant};

use zenoh::Wait;

/// Where a session listens and where it connects.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Endpoints {
    pub listen: Vec<String>,
    pub connect: Vec<String>,
}

impl Endpoints {
    /// Checks the form `PROTO/ADDRESS` with the protocol this build has (`tcp`).
    pub fn validate(&self) -> Result<(), String> {
        for (flag, list) in [("--listen", &self.listen), ("--connect", &self.connect)] {
            for e in list {
                let ok = e.strip_prefix("tcp/").is_some_and(|addr| {
                    addr.rsplit_once(':')
                        .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
                });
                if !ok {
                    return Err(format!(
                        "{flag} {e}: expected a zenoh TCP endpoint, tcp/HOST:PORT (e.g. tcp/10.0.0.2:7447); \
                         this build has the TCP transport only"
                    ));
                }
            }
        }
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err("give --listen ENDPOINT or --connect ENDPOINT".into());
        }
        Ok(())
    }
}

/// The key expressions of the link `name`: `teleop/<name>/<stream>`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    pub name: String,
}

impl Keys {
    /// `teleop/<name>/<leaf>`.
    pub fn key(&self, leaf: &str) -> String {
        format!("teleop/{}/{leaf}", self.name)
    }

    /// Checks that `name` makes a key expression of one chunk: A-Z a-z 0-9 '-' '_'.
    pub fn new(name: &str) -> Result<Self, String> {
        let ok = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if ok {
            Ok(Self { name: name.into() })
        } else {
            Err(format!(
                "--link {name:?}: allowed are 1 to 64 of A-Z a-z 0-9 '-' '_'"
            ))
        }
    }
}

/// Opens a zenoh peer session on `endpoints`.
pub fn open(endpoints: &Endpoints) -> Result<zenoh::Session, String> {
    let mut config = zenoh::Config::default();
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let settings = [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("listen/endpoints", json(&endpoints.listen)),
        ("connect/endpoints", json(&endpoints.connect)),
    ];
    for (key, value) in &settings {
        config
            .insert_json5(key, value)
            .map_err(|e| format!("zenoh configuration {key} = {value}: {e}"))?;
    }
    zenoh::open(config)
        .wait()
        .map_err(|e| format!("cannot open the zenoh session ({endpoints:?}): {e}"))
}

/// Puts `payload` on `teleop/<link>/<leaf>` every `every` until a message comes on
/// `<ack_leaf>`, for at most `timeout`: whether it was acknowledged. `Err` when the
/// acknowledgement's subscriber cannot be declared.
pub fn put_until_acked(
    session: &zenoh::Session,
    keys: &Keys,
    (leaf, ack_leaf): (&str, &str),
    payload: &[u8],
    every: Duration,
    timeout: Duration,
) -> Result<bool, String> {
    let ack = session
        .declare_subscriber(keys.key(ack_leaf))
        .wait()
        .map_err(|e| format!("zenoh subscriber {ack_leaf}: {e}"))?;
    // One copy of the payload; each put shares it (a `ZBytes` clone is a reference count).
    let bytes = zenoh::bytes::ZBytes::from(payload.to_vec());
    let until = Instant::now() + timeout;
    while Instant::now() < until {
        let _ = session.put(keys.key(leaf), bytes.clone()).wait();
        if let Ok(Some(_)) = ack.recv_timeout(every) {
            return Ok(true);
        }
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_names_are_checked() {
        let ok = Endpoints {
            listen: vec!["tcp/0.0.0.0:7447".into()],
            connect: vec![],
        };
        assert!(ok.validate().is_ok());
        for bad in ["udp/1.2.3.4:5", "tcp/1.2.3.4", "10.0.0.2:7447", "tcp/:7447"] {
            let e = Endpoints {
                listen: vec![],
                connect: vec![bad.into()],
            };
            assert!(e.validate().unwrap_err().contains(bad), "{bad}");
        }
        assert!(Endpoints::default().validate().is_err());
        assert_eq!(
            Keys::new("a-1").unwrap().key("master_cmd"),
            "teleop/a-1/master_cmd"
        );
        assert!(Keys::new("a/b").is_err() && Keys::new("*").is_err() && Keys::new("").is_err());
    }
}
