//! The master link in a run's summary: the gateways' `gateway-SIDE.json`, read back from
//! the run's directory (nothing when the run had no gateway).
//!
//! The summary JSON gets `master_link` (`transport` and both reports as written),
//! `network_delay_us` {`p50`, `p99`, `max`} of the master commands that arrived on the
//! patient side, and `clock_offset_us` {`estimate`, `uncertainty`, `rtt`, `clock`}: the
//! patient's last estimate of `console - patient`.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Map, Value, json};

/// The reports in `dir`: `(side, report)`.
fn reports(dir: &Path) -> Vec<(&'static str, Value)> {
    ["console", "patient"]
        .into_iter()
        .filter_map(|side| {
            let text = std::fs::read_to_string(dir.join(format!("gateway-{side}.json"))).ok()?;
            Some((side, serde_json::from_str(&text).ok()?))
        })
        .collect()
}

/// `pick(v)`, or null where `v` is null.
fn unless_null(v: &Value, pick: impl FnOnce(&Value) -> Value) -> Value {
    if v.is_null() { Value::Null } else { pick(v) }
}

/// The summary JSON's keys for the link (empty without gateways).
pub fn json_fields(dir: &Path) -> Map<String, Value> {
    let reports = reports(dir);
    let mut out = Map::new();
    if reports.is_empty() {
        return out;
    }
    let patient = reports
        .iter()
        .find(|(s, _)| *s == "patient")
        .map(|(_, r)| r);
    if let Some(r) = patient {
        out.insert(
            "network_delay_us".into(),
            unless_null(
                &r["network_delay_us"],
                |d| json!({"p50": d["p50"], "p99": d["p99"], "max": d["max"]}),
            ),
        );
        out.insert(
            "clock_offset_us".into(),
            unless_null(&r["clock_offset_us"], |o| {
                json!({"estimate": o["estimate"], "uncertainty": o["uncertainty"],
                       "rtt": o["rtt"], "clock": r["clock"]})
            }),
        );
    }
    let gateways: Map<String, Value> = reports.into_iter().map(|(s, r)| (s.into(), r)).collect();
    out.insert(
        "master_link".into(),
        json!({"transport": "zenoh", "gateways": gateways}),
    );
    out
}

/// A number of a report, to one decimal ("-" when absent).
fn num(v: &Value) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.1}"))
}

/// The summary table's lines for the link (empty without gateways).
pub fn table_lines(dir: &Path) -> String {
    let mut t = String::new();
    for (side, r) in reports(dir) {
        let d = &r["network_delay_us"];
        let _ = write!(
            t,
            "  master link (zenoh), {side} gateway: {} in, network delay p50 {} p99 {} max {} us, \
             {} later than T(t), {} malformed",
            r["stream_in"].as_str().unwrap_or("?"),
            num(&d["p50"]),
            num(&d["p99"]),
            num(&d["max"]),
            r["later_than_profile"],
            r["malformed"]
        );
        let o = &r["clock_offset_us"];
        if !o.is_null() {
            let _ = write!(
                t,
                "; clock {}, offset console - patient {} +- {} us",
                r["clock"].as_str().unwrap_or("?"),
                num(&o["estimate"]),
                num(&o["uncertainty"]),
            );
            if !o["rtt"].is_null() {
                let _ = write!(t, " (round trip {} us)", num(&o["rtt"]));
            }
        }
        t.push('\n');
    }
    t
}
