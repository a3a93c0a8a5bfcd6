//! Helpers of the process-level fault-injection tests (`tests/faults_*.rs`): a scenario
//! file with torque limits, the per-process CSV/JSON results, and the trace assertions
//! every fault test makes (torque finite and within its limit at every tick).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::run_support::{BIN, TestRun};

/// `teleop run` of `scenario` with the test's instance and directory, a 1 s start-up
/// margin and the safety profile's thresholds, plus `extra` arguments.
pub fn command(t: &TestRun, scenario: &Path, extra: &[&str]) -> Command {
    let mut cmd = Command::new(BIN);
    cmd.arg("run")
        .arg("--scenario")
        .arg(scenario)
        .args(["--instance", &t.instance])
        .arg("--out")
        .arg(t.path("out"))
        .args(["--startup-margin", "1.0"]);
    cmd.args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// The torque limit of the fault scenarios, N m (above the paper scenario's one-tick
/// ~1.3 kN m start-up spike, as in tests/sim_faults.rs).
pub const TORQUE_LIMIT_NM: f64 = 2000.0;

/// `[limits]` of the fault scenarios.
pub const LIMITS: &str = "\n[limits]\nq_min_rad = [-3.2, -3.2]\nq_max_rad = [3.2, 3.2]\n\
                          torque_nm = [2000.0, 2000.0]\nforce_n = 50.0\n";

/// `[safety]` of the fault scenarios unless a test sets them: 50 periods (50 ms) before
/// the controller stops commanding for want of plant states and before the plant brakes
/// for want of torque commands. The defaults (3 and 5 periods) latch a stop on the
/// multi-millisecond scheduling hiccups of a shared test machine, which is right for a
/// deployment but would make these tests depend on the machine's load.
pub const SAFETY_DEFAULTS: [(&str, &str); 2] = [
    ("plant_missed_periods", "50"),
    ("brake_after_periods", "50"),
];

/// Writes the built-in Exp. 3 scenario (SMC-DOB, 1 kHz, T = 1 s) plus [`LIMITS`],
/// [`SAFETY_DEFAULTS`] and `extra` (e.g. a `[faults]` section; a `[safety]` section in it
/// gets the defaults it does not set) into the test's directory; returns its path.
pub fn scenario_file(t: &TestRun, extra: &str) -> PathBuf {
    let defaults: String = SAFETY_DEFAULTS
        .iter()
        .filter(|(k, _)| !extra.contains(k))
        .map(|(k, v)| format!("{k} = {v}\n"))
        .collect();
    let extra = if extra.contains("[safety]\n") {
        extra.replacen("[safety]\n", &format!("[safety]\n{defaults}"), 1)
    } else {
        format!("[safety]\n{defaults}\n{extra}")
    };
    let text = format!(
        "{}{LIMITS}\n{extra}\n",
        teleop::scenario::builtin_text("paper-sim-smc-dob").expect("built-in")
    );
    let path = t.path("fault-scenario.toml");
    std::fs::write(&path, text).expect("scenario written");
    path
}

/// A CSV file as its header and rows of numbers (empty fields are NaN).
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    pub fn read(path: &Path) -> Csv {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .expect("a header")
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|f| {
                        if f.is_empty() {
                            f64::NAN
                        } else {
                            f.parse::<f64>()
                                .unwrap_or_else(|_| panic!("{}: bad field {f:?}", path.display()))
                        }
                    })
                    .collect::<Vec<f64>>()
            })
            .collect();
        Csv { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }

    pub fn column(&self, name: &str) -> Vec<f64> {
        let i = self.col(name);
        self.rows.iter().map(|r| r[i]).collect()
    }
}

/// Asserts that every torque in `file` (controller.csv: published; plant.csv: applied)
/// is finite and within [`TORQUE_LIMIT_NM`]; returns the number of rows.
pub fn assert_torques_in(file: &Path) -> usize {
    let csv = Csv::read(file);
    for name in ["tau_1", "tau_2"] {
        for (i, tau) in csv.column(name).iter().enumerate() {
            assert!(
                tau.is_finite() && tau.abs() <= TORQUE_LIMIT_NM,
                "{} row {i}: {name} = {tau}",
                file.display()
            );
        }
    }
    csv.rows.len()
}

/// [`assert_torques_in`] for controller.csv and plant.csv of a run's results.
pub fn assert_torques_finite_and_limited(out: &Path) {
    assert!(assert_torques_in(&out.join("controller.csv")) > 0);
    assert!(assert_torques_in(&out.join("plant.csv")) > 0);
}
