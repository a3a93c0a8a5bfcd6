//! Scenarios: everything a simulated run needs, as a TOML file.
//!
//! A scenario names the controller and its gains, the sample rate and duration, the
//! network delay, the master's motion, the arm (nominal and true), the initial states and
//! the disturbance. The built-in scenarios reproduce the paper's Section IV simulations
//! and its Section V settings (also under the Fig. 2 delay, `-tv`, and Table 1's constant
//! delay, `-const`) and run the delay-robust SMC-DOB beyond the paper (`robust-sim-tv`,
//! `robust-sim`); they are the files under `scenarios/`, compiled in with `include_str!`,
//! so the built-ins *are* the files ([`builtin`]).
//!
//! Parsing is two-step: `serde` reads the file into a raw form (`schema.rs`) that rejects
//! unknown keys (`deny_unknown_fields`, so a typo is an error, not a silently ignored
//! line), then [`parse`] range-checks every field and builds a [`Scenario`] of `rt-core`
//! and `plant-sim` types. Every error names the field by its dotted path, the value and
//! what is allowed.
//!
//! # Schema
//!
//! `docs/scenario.md` is the schema: every section and field, its type, default and
//! allowed range. Its table is generated from [`defaults`] and [`ranges`] (the constants
//! the checks use), and a test asserts the document contains it verbatim.
//!
//! A tissue contact model and a master mode are options of `teleop run` and `teleop sim`
//! (`--contact`, `--master-mode`), not scenario sections. When they become sections, they
//! will be new optional tables with defaults, so every file written against this schema
//! keeps parsing.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! let s = scenario::load("paper-sim-smc-dob", &Overrides::default()).expect("built-in");
//! assert_eq!(s.run.rate_hz, 1000.0);
//! assert!(s.controller.observer_x.is_some());
//! let err = scenario::load("paper-sim", &Overrides::default()).unwrap_err();
//! assert!(err.to_string().contains("paper-sim-smc-low"));
//! ```

mod args;
mod arm;
mod assemble;
pub mod builtin;
mod check;
mod controller;
pub mod defaults;
mod delay;
mod disturbance;
mod error;
mod faults;
mod limits;
mod master;
mod overrides;
pub mod ranges;
mod run;
mod safety;
mod schema;
mod schema_doc;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use plant_sim::{DisturbanceSum, Trajectory};
use rt_core::safety::SampleLimits;
use rt_core::{DelayModel, DelayProfile, JointState, MasterSample, SerialChain, TwoLinkArm};

pub use crate::safety_profile::{ProfileChoice, SafetyProfile};
pub use args::{SafetyArgs, ScenarioArgs};
pub use arm::ArmDynamics;
pub use builtin::{DEFAULT_SCENARIO, builtin_names, builtin_text};
pub use controller::{ControllerKind, ControllerSettings};
pub use error::ScenarioError;
pub use faults::{FaultSettings, OUT_OF_RANGE_Q_RAD, Window};
pub use overrides::{DelayOverride, Overrides};
pub use run::RunSettings;
pub use safety::SafetySettings;
pub use schema_doc::schema_table;

use schema::ScenarioFile;

/// Joints of the paper's 2-DOF arm: a scenario's when its `[arm]` names no URDF arm, and
/// the default `N` of the types that a run is generic in.
pub const JOINTS: usize = 2;

impl<const N: usize, D> Scenario<N, D> {
    /// The delay profile the patient side emulates; `None` with `[delay] kind =
    /// "network"`.
    pub fn emulated_delay(&self) -> Option<&DelayProfile> {
        (self.delay.mode == DelayMode::Emulated).then_some(&self.delay.profile)
    }

    /// The newest master tick the delayed reference `q_m(t - T(t))` can show at `t_ns`:
    /// the latest tick sent at or before `t - T(t)` (negative before the first). A
    /// skipped controller cycle is given this tick's sample by `teleop run`'s join and by
    /// `teleop sim --timing-of` alike.
    pub fn newest_delayed_tick(&self, t_ns: i64) -> i64 {
        (t_ns - self.delay.profile.delay_ns(t_ns)).div_euclid(self.run.period_ns)
    }

    /// The samples the pipeline's delay line needs for the largest delay at this rate,
    /// with the master watchdog's lookahead ([`rt_core::pipeline::required_line_capacity`]);
    /// at most [`MAX_DELAY_LINE_SAMPLES`] in a checked scenario.
    pub fn delay_line_samples(&self) -> usize {
        rt_core::pipeline::required_line_capacity(
            self.delay.profile.max_delay_ns(),
            self.run.period_ns,
            self.safety.master_lookahead_periods(),
        )
    }
}

/// Where the delay `T(t)` comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DelayMode {
    /// The patient side holds each master sample back until the profile's `T(t)` has
    /// passed since its tick (a sample the link made later is used as it arrives).
    Emulated,
    /// `[delay] kind = "network"`: nothing is held back; the controller tracks the newest
    /// master sample that has arrived, and measures `T(t)`, the age of that sample's send
    /// stamp (mapped through the clock offset) at each cycle. `teleop sim` has no network:
    /// its `T(t)` is 0.
    Network,
}

/// The largest delay line a run may need, samples: `max_delay * rate` must fit.
pub const MAX_DELAY_LINE_SAMPLES: usize = 65_536;

/// The most ticks a run may have (the simulator keeps every tick for the metrics).
pub const MAX_TICKS: u64 = 4_000_000;

/// A fully checked scenario of an `N`-joint arm whose model is `D`: by default the
/// paper's two-link arm. [`AnyScenario`] is one of the joint counts a run dispatches on.
#[derive(Clone, Debug)]
pub struct Scenario<const N: usize = JOINTS, D = TwoLinkArm> {
    /// Short name (the built-in name, the file's `name`, or its stem).
    pub name: String,
    /// One line on what it reproduces.
    pub description: String,
    /// Rate, duration, integration and metrics window.
    pub run: RunSettings,
    /// The control law and its tuning.
    pub controller: ControllerSettings<N>,
    /// The one-way delay and how it is applied.
    pub delay: DelaySettings,
    /// `[metrics] delay_change_settle_s`: when set, the summary reports the paper's
    /// target `e_paper` outside this long after each delay change, s.
    pub delay_change_settle_s: Option<f64>,
    /// The master's motion.
    pub master: Trajectory<N>,
    /// The master's position before its first sample reaches the slave (held at rest).
    pub master_rest: MasterSample<N>,
    /// The slave's state at t = 0.
    pub initial: JointState<N>,
    /// The arm: its name, and the model the controller uses beside the simulated one.
    pub arm: ArmPair<D>,
    /// The external disturbance on the plant.
    pub disturbance: DisturbanceSum<N>,
    /// Limits on samples and torques (`[limits]`; unchecked when absent).
    pub limits: SampleLimits<N>,
    /// Watchdog, safe-stop and brake settings (`[safety]`).
    pub safety: SafetySettings<N>,
    /// Fault injection for the simulator (`[faults]`), if the file has the section.
    pub faults: Option<FaultSettings>,
    /// Things that are allowed but probably not meant (e.g. `Lambda h >= 2`).
    pub warnings: Vec<String>,
}

/// The one-way delay `T(t)` of a scenario (`T_m = T_s`).
#[derive(Clone, Debug)]
pub struct DelaySettings {
    /// `T(t)`.
    pub profile: DelayProfile,
    /// How the delay was given, e.g. `const:1s` or `paper-piecewise` (`,arrival` appended
    /// for the arrival model).
    pub label: String,
    /// The paper's `q_m(t - T(t))` or a FIFO network's arrivals (`[delay] model`).
    pub model: DelayModel,
    /// Whether the delay is emulated from the profile or is the network's own (`[delay]
    /// kind = "network"`).
    pub mode: DelayMode,
}

/// The arm of a scenario: the model the controller and observer use, and the simulated
/// one (they differ when there is model error).
#[derive(Clone, Debug)]
pub struct ArmPair<D> {
    /// `paper-2link` for the paper's arm, else `[arm] builtin` or `urdf`.
    pub name: String,
    /// The controller's and observer's model.
    pub nominal: D,
    /// The simulated arm.
    pub truth: D,
}

/// A checked scenario of one of the joint counts a run dispatches on: the paper's
/// two-link arm, or a URDF arm of 6 or 7 joints ([`ranges::URDF_JOINTS`]).
#[derive(Clone, Debug)]
pub enum AnyScenario {
    /// The paper's arm (no `[arm] builtin` or `urdf`).
    Paper(Box<Scenario>),
    /// A 6-joint URDF arm.
    Chain6(Box<Scenario<6, SerialChain<6>>>),
    /// A 7-joint URDF arm.
    Chain7(Box<Scenario<7, SerialChain<7>>>),
}

/// `with_scenario!(any, sc => body)`: `body` with `sc` bound to the `&Scenario<N, D>` in
/// the [`AnyScenario`] `any`, monomorphised once per joint count: the one dispatch of an
/// entry point.
#[macro_export]
macro_rules! with_scenario {
    ($any:expr, $sc:ident => $body:expr) => {
        match $any {
            $crate::scenario::AnyScenario::Paper(b) => {
                let $sc = &**b;
                $body
            }
            $crate::scenario::AnyScenario::Chain6(b) => {
                let $sc = &**b;
                $body
            }
            $crate::scenario::AnyScenario::Chain7(b) => {
                let $sc = &**b;
                $body
            }
        }
    };
}

impl AnyScenario {
    /// The scenario's name.
    pub fn name(&self) -> &str {
        with_scenario!(self, sc => &sc.name)
    }

    /// The scenario's one-line description.
    pub fn description(&self) -> &str {
        with_scenario!(self, sc => &sc.description)
    }

    /// The arm's joint count.
    pub fn joints(&self) -> usize {
        match self {
            Self::Paper(_) => JOINTS,
            Self::Chain6(_) => 6,
            Self::Chain7(_) => 7,
        }
    }

    /// The paper arm's scenario, or an error naming the arm: for the entry points that
    /// run the paper's arm only.
    pub fn into_paper(self, what: &str) -> Result<Scenario, ScenarioError> {
        match self {
            Self::Paper(sc) => Ok(*sc),
            other => Err(ScenarioError::Invalid {
                field: "arm".to_string(),
                reason: format!(
                    "{what} runs the paper's 2-joint arm only; scenario {} has the {}-joint arm {}",
                    other.name(),
                    other.joints(),
                    with_scenario!(&other, sc => sc.arm.name.clone())
                ),
            }),
        }
    }
}

/// A scenario's TOML as it was read: the text that was parsed, where it came from, and
/// the folder its relative paths are resolved in. A recording's header keeps this text, so
/// it is the one `load` parsed, not a second read of a file that may have changed since.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Source {
    /// The built-in name, or the file's path as given.
    pub origin: String,
    /// The TOML text.
    pub text: String,
    /// The file's folder (`None` for a built-in scenario).
    pub base_dir: Option<PathBuf>,
}

impl Source {
    /// Reads `name_or_path`: a built-in name, or a path to a TOML file (anything ending in
    /// `.toml` or naming an existing file).
    pub fn read(name_or_path: &str) -> Result<Self, ScenarioError> {
        if let Some(text) = builtin_text(name_or_path) {
            return Ok(Self {
                origin: name_or_path.to_string(),
                text: text.to_string(),
                base_dir: None,
            });
        }
        let path = Path::new(name_or_path);
        if name_or_path.ends_with(".toml") || path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
            return Ok(Self {
                origin: path.display().to_string(),
                text,
                base_dir: path.parent().map(Path::to_path_buf),
            });
        }
        Err(ScenarioError::UnknownScenario {
            name: name_or_path.to_string(),
            known: builtin_names().collect(),
        })
    }

    /// Parses and checks the text with `overrides` applied, for the arm it names.
    pub fn parse_any(&self, overrides: &Overrides) -> Result<AnyScenario, ScenarioError> {
        parse_any(
            &self.text,
            &self.origin,
            self.base_dir.as_deref(),
            overrides,
        )
    }
}

/// Loads the paper arm's scenario `name_or_path` (see [`load_any`]); a scenario of another
/// arm is an error.
pub fn load(name_or_path: &str, overrides: &Overrides) -> Result<Scenario, ScenarioError> {
    load_any(name_or_path, overrides)?.into_paper("this entry point")
}

/// Loads `name_or_path` (see [`Source::read`]) for the arm it names. Overrides are
/// applied before checking.
pub fn load_any(name_or_path: &str, overrides: &Overrides) -> Result<AnyScenario, ScenarioError> {
    Source::read(name_or_path)?.parse_any(overrides)
}

/// Parses and checks the paper arm's scenario `text` (see [`parse_any`]).
pub fn parse(
    text: &str,
    origin: &str,
    base_dir: Option<&Path>,
    overrides: &Overrides,
) -> Result<Scenario, ScenarioError> {
    parse_any(text, origin, base_dir, overrides)?.into_paper("this entry point")
}

/// `[delay] mode`, if `text` has it, folded into `kind`: `mode = "network"` is `kind =
/// "network"` (and then needs no `kind`), `mode = "emulated"` (the default) leaves `kind`'s
/// profile. Returns the file as a table without the key, or `None` when there is no such
/// key (or no valid TOML: the caller's parse reports that, with the line).
fn fold_delay_mode(text: &str) -> Result<Option<toml::Table>, ScenarioError> {
    let Ok(mut file) = toml::from_str::<toml::Table>(text) else {
        return Ok(None);
    };
    let Some(delay) = file.get_mut("delay").and_then(toml::Value::as_table_mut) else {
        return Ok(None);
    };
    let Some(mode) = delay.remove("mode") else {
        return Ok(None);
    };
    let kind = delay.get("kind").and_then(toml::Value::as_str);
    match (mode.as_str(), kind) {
        (Some("network"), None | Some("network")) => {
            delay.insert("kind".into(), "network".into());
        }
        (Some("network"), Some(kind)) => {
            return Err(check::invalid(
                "delay.mode",
                format!(
                    "\"network\" emulates no delay, but delay.kind = \"{kind}\" is a profile to emulate: give one of the two"
                ),
            ));
        }
        (Some("emulated"), Some("network")) => {
            return Err(check::invalid(
                "delay.mode",
                "\"emulated\" needs a profile, but delay.kind = \"network\" has none: give one of the two",
            ));
        }
        (Some("emulated"), _) => {}
        _ => {
            return Err(check::invalid(
                "delay.mode",
                format!(
                    "{mode}: allowed are \"emulated\" (the default: the profile of delay.kind) and \"network\" (none emulated, T(t) measured)"
                ),
            ));
        }
    }
    Ok(Some(file))
}

/// Parses and checks scenario `text`. `origin` names it in messages (and is the default
/// name); relative trajectory and URDF files are looked up in `base_dir` (or the working
/// directory).
pub fn parse_any(
    text: &str,
    origin: &str,
    base_dir: Option<&Path>,
    overrides: &Overrides,
) -> Result<AnyScenario, ScenarioError> {
    let toml_error = |e: toml::de::Error| ScenarioError::Toml {
        origin: origin.to_string(),
        message: e.to_string(),
    };
    // One parse of a file without `[delay] mode` (its errors keep their line numbers);
    // the schema has no such key, so only a file that fails is looked at for it.
    let mut file: ScenarioFile = match toml::from_str(text) {
        Ok(file) => file,
        Err(e) => match fold_delay_mode(text)? {
            Some(table) => toml::Value::Table(table).try_into().map_err(toml_error)?,
            None => return Err(toml_error(e)),
        },
    };
    let labels = overrides.apply(&mut file);
    let default_name = Path::new(origin)
        .file_stem()
        .map_or_else(|| origin.to_string(), |s| s.to_string_lossy().into_owned());
    let arm = file.arm.resolve(&labels, base_dir)?;
    let ctx = assemble::Context {
        default_name,
        base_dir,
        labels: &labels,
        overrides,
    };
    Ok(match (&arm, arm.joints()) {
        (arm::ArmChoice::Paper { nominal, truth }, _) => AnyScenario::Paper(Box::new(file.check(
            &ctx,
            ArmPair {
                name: arm.name(),
                nominal: *nominal,
                truth: *truth,
            },
        )?)),
        (_, 6) => AnyScenario::Chain6(Box::new(file.check(&ctx, arm.chains::<6>()?)?)),
        (_, 7) => AnyScenario::Chain7(Box::new(file.check(&ctx, arm.chains::<7>()?)?)),
        (_, n) => {
            return Err(check::invalid(
                "arm",
                format!("{n} joints: allowed are {:?}", ranges::URDF_JOINTS),
            ));
        }
    })
}
