//! Helpers shared by the test binaries that run `teleop` (or themselves, on a terminal) and
//! read the figures it writes (each test file includes this module with `mod common;`).
#![allow(dead_code)] // each test binary uses a different subset

pub mod arm;
pub mod host_timing;
pub mod text;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The Section IV figures drawn for every joint (`joint{j}_{kind}.{svg,png}`); the last two
/// only when the run has an observer.
pub const SECTION_IV_FIGURES: [&str; 6] = [
    "tracking",
    "error",
    "torque",
    "torque_zoom",
    "disturbance",
    "dob_error",
];

pub fn teleop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_teleop"))
        .args(args)
        .output()
        .expect("the teleop binary runs")
}

/// The stderr of a run, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `teleop args`, which must succeed (its stderr is shown when it does not).
pub fn teleop_ok(args: &[&str]) -> Output {
    let o = teleop(args);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// `teleop args`, which must exit with 2 (bad input); its stderr.
pub fn teleop_exit_2(args: &[&str]) -> String {
    let o = teleop(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "teleop {args:?}: {err}");
    err
}

/// The JSON file at `path`.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `teleop args --json DIR/summary.json`, which must succeed; the JSON it wrote.
pub fn teleop_json(dir: &Path, args: &[&str]) -> serde_json::Value {
    let json = dir.join("summary.json");
    teleop_ok(&[args, &["--json", arg(&json)]].concat());
    read_json(&json)
}

/// A temporary directory removed when the test ends.
pub struct Scratch(pub PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A path as a command-line argument.
pub fn arg(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

/// The bytes of the PNG file at `path`, which must start with the PNG signature.
pub fn read_png(path: &Path) -> Vec<u8> {
    let png = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &png[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    png
}

/// What `command` (a shell command line) wrote on a pseudo-terminal (util-linux `script`),
/// run outside CI with `env` set; it must succeed. `None` (the caller skips) where `script`
/// is not available.
pub fn on_a_terminal(command: &str, env: &[(&str, &str)]) -> Option<String> {
    let out = Command::new("script")
        .args(["-qec", command, "/dev/null"])
        .envs(env.iter().copied())
        .env_remove("CI")
        .stdin(Stdio::null())
        .output();
    match out {
        Ok(out) => {
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            assert!(out.status.success(), "{command}: {text}");
            Some(text)
        }
        Err(e) => {
            eprintln!("skipped: util-linux `script` is not available ({e})");
            None
        }
    }
}

pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("teleop-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

pub struct Svg {
    /// Point count of every <polyline>.
    pub polylines: Vec<usize>,
    /// Stroke colour of every <polyline>, in the same order.
    pub strokes: Vec<String>,
    pub texts: Vec<String>,
}

pub fn read_svg(path: &Path) -> Svg {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.len() > 1000,
        "{} is too small to be a figure",
        path.display()
    );
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} is not well-formed XML: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let polylines = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .map(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count()
        })
        .collect();
    let strokes = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .map(|n| n.attribute("stroke").unwrap_or("").to_string())
        .collect();
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect();
    Svg {
        polylines,
        strokes,
        texts,
    }
}

impl Svg {
    pub fn has_text(&self, want: &str) -> bool {
        self.texts.iter().any(|t| t.contains(want))
    }
    /// Polylines long enough to be data, not legend samples or tick marks.
    pub fn data_lines(&self) -> usize {
        self.polylines.iter().filter(|&&n| n >= 50).count()
    }
    /// Point counts of the polylines drawn in `stroke` (e.g. `#0072B2`).
    pub fn lines_in(&self, stroke: &str) -> Vec<usize> {
        self.polylines
            .iter()
            .zip(&self.strokes)
            .filter(|(_, s)| s.eq_ignore_ascii_case(stroke))
            .map(|(n, _)| *n)
            .collect()
    }
}

/// The bound on `|e|` of `puma560-smc-dob` in sliding mode, per joint: `S` chatters by
/// one tick of the switching term, at most `delta_i h / M_ii`, and `e` follows `S`
/// through `e' = -lambda e + S`, so `|e| <= delta_i h / (M_ii lambda)`; `M_ii` is taken
/// at `q_s(0)`, and along the trajectory the diagonal changes by less than the factor 2
/// allowed here.
pub fn puma560_chattering_bound_rad() -> [f64; 6] {
    use rt_core::Dynamics;
    use teleop::scenario::{self, AnyScenario, Overrides};
    let Ok(AnyScenario::Chain6(sc)) = scenario::load_any("puma560-smc-dob", &Overrides::default())
    else {
        panic!("puma560-smc-dob is a 6-joint scenario");
    };
    let m0 = sc.arm.nominal.inertia(&sc.initial.q);
    let h = sc.run.period_ns as f64 / 1e9;
    let gains = sc.controller.switching_gains.expect("a gain per joint");
    let lambda = sc.controller.gains.lambda;
    std::array::from_fn(|j| 2.0 * gains[j] * h / (m0[(j, j)] * lambda[j]))
}

/// Each joint's `errors[j]` (a summary's per-joint list, rad) below
/// [`puma560_chattering_bound_rad`]; `what` names the figure in the message (`max |e|`,
/// `RMS e`).
pub fn assert_within_puma560_chattering_bound(errors: &serde_json::Value, what: &str) {
    for (j, bound) in puma560_chattering_bound_rad().iter().enumerate() {
        let e = errors[j].as_f64().expect("a number");
        assert!(e < *bound, "joint {}: {what} {e:e} rad > {bound:e}", j + 1);
    }
}
