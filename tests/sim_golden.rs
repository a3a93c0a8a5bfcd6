//! Golden outputs of `teleop sim`: every built-in scenario, at its own default duration,
//! gives the committed JSON summary (every numeric leaf to 1e-12 relative, every other
//! leaf equal) and the committed trace CSV (byte for byte: its FNV-1a 64 hash and length).
//!
//! The golden files under `tests/golden/sim/` were generated on commit `da58491` (before
//! the scenario module was split into `src/scenario/`). They are the proof that a
//! refactor changes no behaviour: a refactor must NOT re-bless them. Only a change that
//! means to change the numbers may, and it says so in its commit message. To regenerate:
//!
//! ```text
//! TELEOP_BLESS=1 cargo test --release --test sim_golden
//! ```
//!
//! which rewrites `tests/golden/sim/NAME.json` and `tests/golden/sim/traces.fnv1a64`.
//!
//! The JSON summary has no wall-clock field (the wall time is only printed to stdout),
//! so no key is ignored.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// Relative tolerance of every numeric leaf of the JSON.
const REL_TOL: f64 = 1e-12;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/sim")
}

const HASHES: &str = "traces.fnv1a64";

/// FNV-1a, 64 bit.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Runs `teleop sim` on the built-in `name`: (JSON text, trace bytes).
fn simulate(dir: &Path, name: &str) -> (String, Vec<u8>) {
    let (json, trace) = (
        dir.join(format!("{name}.json")),
        dir.join(format!("{name}.csv")),
    );
    let path = |p: &Path| p.to_str().expect("utf-8").to_owned();
    let (json_arg, trace_arg) = (path(&json), path(&trace));
    common::teleop_ok(&[
        "sim",
        "--scenario",
        name,
        "--json",
        &json_arg,
        "--trace",
        &trace_arg,
    ]);
    let text = std::fs::read_to_string(&json).expect("the JSON summary");
    let bytes = std::fs::read(&trace).expect("the trace");
    std::fs::remove_file(&json).expect("cleanup");
    std::fs::remove_file(&trace).expect("cleanup");
    (text, bytes)
}

/// Compares `got` against `want` leaf by leaf; pushes one line per difference.
fn compare(path: &str, want: &Value, got: &Value, diffs: &mut Vec<String>) {
    match (want, got) {
        (Value::Number(w), Value::Number(g)) => {
            let (w, g) = (w.as_f64().expect("finite"), g.as_f64().expect("finite"));
            let scale = w.abs().max(g.abs());
            if (w - g).abs() > REL_TOL * scale {
                diffs.push(format!("{path}: golden {w:e}, now {g:e}"));
            }
        }
        (Value::Array(w), Value::Array(g)) => {
            if w.len() != g.len() {
                diffs.push(format!(
                    "{path}: golden {} entries, now {}",
                    w.len(),
                    g.len()
                ));
                return;
            }
            for (i, (w, g)) in w.iter().zip(g).enumerate() {
                compare(&format!("{path}[{i}]"), w, g, diffs);
            }
        }
        (Value::Object(w), Value::Object(g)) => {
            for key in w.keys().chain(g.keys().filter(|k| !w.contains_key(*k))) {
                match (w.get(key), g.get(key)) {
                    (Some(w), Some(g)) => compare(&format!("{path}.{key}"), w, g, diffs),
                    (Some(_), None) => diffs.push(format!("{path}.{key}: missing now")),
                    (None, _) => diffs.push(format!("{path}.{key}: not in the golden file")),
                }
            }
        }
        (w, g) if w == g => {}
        (w, g) => diffs.push(format!("{path}: golden {w}, now {g}")),
    }
}

/// The hash file's line of one trace: `HASH LENGTH NAME`.
fn hash_line(name: &str, trace: &[u8]) -> String {
    format!("{:016x} {} {name}", fnv1a64(trace), trace.len())
}

#[test]
fn every_builtin_scenario_matches_its_golden_json_and_trace() {
    let tmp = common::scratch("sim-golden");
    let bless = std::env::var_os("TELEOP_BLESS").is_some_and(|v| v == "1");
    let golden = golden_dir();
    let hashes_path = golden.join(HASHES);
    let mut hashes = String::new();
    let mut failures = Vec::new();
    let want_hashes = if bless {
        String::new()
    } else {
        std::fs::read_to_string(&hashes_path).expect("the golden trace hashes")
    };
    let names: Vec<&str> = teleop::scenario::builtin_names().collect();
    assert!(!names.is_empty());
    for name in &names {
        let (json, trace) = simulate(&tmp, name);
        let line = hash_line(name, &trace);
        writeln!(hashes, "{line}").expect("a String");
        let json_path = golden.join(format!("{name}.json"));
        if bless {
            std::fs::create_dir_all(&golden).expect("create tests/golden/sim");
            std::fs::write(&json_path, &json).expect("write the golden JSON");
            continue;
        }
        if !want_hashes.lines().any(|l| l == line) {
            let old = want_hashes
                .lines()
                .find(|l| l.ends_with(&format!(" {name}")));
            failures.push(format!(
                "{name}: trace differs: golden {}, now {line}",
                old.unwrap_or("(none)")
            ));
        }
        let want: Value = serde_json::from_str(
            &std::fs::read_to_string(&json_path)
                .unwrap_or_else(|e| panic!("{}: {e}", json_path.display())),
        )
        .expect("golden JSON parses");
        let got: Value = serde_json::from_str(&json).expect("the summary parses");
        let mut diffs = Vec::new();
        compare("", &want, &got, &mut diffs);
        failures.extend(diffs.into_iter().map(|d| format!("{name}: json{d}")));
    }
    if bless {
        std::fs::write(&hashes_path, &hashes).expect("write the golden hashes");
        return;
    }
    assert_eq!(
        want_hashes.lines().count(),
        names.len(),
        "the golden hash file has a line per built-in scenario, no more"
    );
    assert!(
        failures.is_empty(),
        "behaviour changed:\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_comparison_catches_what_it_must() {
    let want: Value = serde_json::json!({"a": [1.0, 2.0], "b": "x", "c": null, "n": 3});
    let same: Value =
        serde_json::json!({"a": [1.0, 2.0 * (1.0 + 1e-14)], "b": "x", "c": null, "n": 3});
    let mut diffs = Vec::new();
    compare("", &want, &same, &mut diffs);
    assert!(diffs.is_empty(), "{diffs:?}");
    let other: Value =
        serde_json::json!({"a": [1.0, 2.0 * (1.0 + 1e-9)], "b": "y", "c": 0.0, "m": 3});
    compare("", &want, &other, &mut diffs);
    assert_eq!(diffs.len(), 5, "{diffs:?}");
    assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
}
