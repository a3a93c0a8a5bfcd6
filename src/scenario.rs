//! Scenarios: everything a simulated run needs, as a TOML file.
//!
//! A scenario names the controller and its gains, the sample rate and duration, the
//! network delay, the master's motion, the arm (nominal and true), the initial states and
//! the disturbance. The built-in scenarios reproduce the paper's Section IV simulations
//! and its Section V settings (also under the Fig. 2 delay, `-tv`, and Table 1's constant
//! delay, `-const`) and run the delay-robust SMC-DOB beyond the paper (`robust-sim-tv`,
//! `robust-sim`); they are the files under `scenarios/`, compiled in with `include_str!`,
//! so the built-ins *are* the files.
//!
//! Parsing is two-step: `serde` reads the file into a raw form that rejects unknown keys
//! (`deny_unknown_fields`, so a typo is an error, not a silently ignored line), then
//! [`parse`] range-checks every field and builds a [`Scenario`] of `rt-core` and
//! `plant-sim` types. Every error names the field by its dotted path, the value and what
//! is allowed.
//!
//! # Schema
//!
//! ```toml
//! name = "my-run"              # optional; default: the file's stem
//! description = "..."          # optional
//!
//! [run]                        # optional; the values shown are the defaults
//! rate_hz = 1000.0             # controller rate, [50, 100000] Hz
//! duration_s = 20.0            # (0, 3600] s, and rate_hz * duration_s <= 4e6 ticks
//! rk4_substeps = 4             # RK4 steps of the plant per tick, [1, 1000] (built-ins: 1)
//! metrics_window_start_s = 2.0 # metrics over [start, duration), [0, duration_s)
//!
//! [controller]                 # required
//! kind = "smc-dob"             # "smc" (eq. 10) | "smc-dob" (eq. 14) | "robust-smc-dob" (eq. 14 + -K S, smooth reference)
//! lambda = [150.0, 150.0]      # diag of Lambda (eq. 8), (0, 10000] 1/s per joint
//! switching_gain = 0.2         # beta (smc) or delta (smc-dob), [0, 10000] N m
//! switching = "sign"           # "sign" | "saturation" (eq. 47) | "tanh"; default "sign"
//! boundary = 0.2               # Delta of eq. 47 / tanh width, (0, 1000]; saturation and tanh only
//! torque_limit_nm = [200.0, 100.0] # optional per-joint |tau| limit, (0, 1e6] N m; default off
//! reaching_gain = [300.0, 100.0]   # robust-smc-dob only (required): diag of K, (0, 1e6] N m s/rad
//!
//! [controller.reference]       # robust-smc-dob only, optional; the values shown are the defaults
//! max_accel_rad_s2 = 4.5       # bound on the correction's acceleration, (0, 1e4] rad/s^2
//! min_transition_s = 0.4       # shortest transition, (0, 10] s
//! jump_tolerance_rad = 1e-6    # position residual that counts as a jump, (0, 1] rad
//! jump_tolerance_rad_s = 1e-6  # velocity residual that counts as a jump, (0, 100] rad/s
//!
//! [controller.observer]        # required for smc-dob and robust-smc-dob, not allowed for smc
//! x = [0.02, 0.0, -0.02, 0.02] # X of eqs. 12-13, 4 entries, |x| <= 1e6, invertible
//! x_layout = "row-major"       # "row-major" (default) | "column-major"
//!
//! [delay]                      # required; T_m = T_s
//! kind = "constant"            # "constant" | "paper-piecewise" | "steps"
//! delay_s = 1.0                # constant only, [0, 10] s
//! # segments = [{ until_s = 10.0, delay_s = 0.6 }, { until_s = 20.0, delay_s = 1.0 }]  # steps only
//! model = "paper"              # "paper" (q_m(t - T(t)), default) | "arrival" (FIFO: holds, then bursts)
//!
//! [metrics]                    # optional
//! delay_change_settle_s = 0.5  # report e_paper = q_s - q_m(t - T(t)) outside [change, change + this), [0, 10] s
//!
//! [master.trajectory]          # optional; default: the paper's 0.5 sin t
//! kind = "sine"                # q_m = initial.q_m_rad + amplitude_rad sin(omega_rad_s t)
//! amplitude_rad = [0.5, 0.5]   # [-10, 10] rad per joint
//! omega_rad_s = 1.0            # [0, 1000] rad/s
//! # kind = "csv"; file = "hand.csv"  # t, q_1, q_2 rows; relative to the scenario file
//!
//! [initial]                    # optional; default: everything at 0
//! q_s_rad = [0.0, 0.0]         # slave position, [-100, 100] rad
//! qd_s_rad_s = [0.0, 0.0]      # slave velocity, [-1000, 1000] rad/s
//! q_m_rad = [0.0, 0.0]         # master's rest position before it moves; for csv: the first row
//!
//! [arm.nominal]                # what the controller knows; each field optional (default: the paper's arm)
//! m1_kg = 10.0                 # (0, 1000] kg
//! m2_kg = 5.0
//! l1_m = 0.7                   # (0, 10] m
//! l2_m = 0.5
//! g_mps2 = 9.8                 # [0, 100] m/s^2
//! [arm.true]                   # the simulated arm; each field optional (default: the nominal one)
//!
//! [[disturbance]]              # zero or more (at most 8) terms, summed; none = no disturbance
//! kind = "paper-eq46"          # eq. 46 on every joint
//! # kind = "sinusoid"; amplitude_nm = [1.0, 0.0]; frequency_hz = 2.0; phase_rad = 0.0
//! # kind = "friction"; viscous_nm_s_per_rad = [0.5, 0.5]; coulomb_nm = [1.0, 1.0]; velocity_scale_rad_s = 0.01
//!
//! [limits]                     # optional; each field optional; absent = unchecked (only NaN/inf are rejected)
//! q_min_rad = [-3.2, -3.2]     # joint position range, [-1000, 1000] rad, q_min < q_max per joint
//! q_max_rad = [3.2, 3.2]
//! qd_max_rad_s = [10.0, 10.0]  # |q'| of master samples and slave states, (0, 1e4] rad/s
//! qdd_max_rad_s2 = [1000.0, 1000.0] # |q''| of master samples, (0, 1e7] rad/s^2
//! torque_nm = [2000.0, 2000.0] # |tau| of every published torque, (0, 1e6] N m (the paper's
//!                              # scenarios spike to ~1.3 kN m for one tick at t = T: a lower
//!                              # limit clamps that spike and changes their numbers)
//! force_n = 50.0               # |measured interaction force|, (0, 1e6] N
//!
//! [safety]                     # optional; the values shown are the defaults
//! hold_timeout_s = 0.05        # master view older than this: hold the reference, (0, 10] s
//! stop_timeout_s = 0.5         # in Holding this long: safe stop, (0, 60] s
//! ramp_s = 0.2                 # hold: velocity ramp to rest, (0, 10] s
//! blend_s = 0.2                # resume: shortest blend back to the live master, (0, 10] s
//! blend_speed_rad_s = 0.5      # resume: most velocity the blend adds, (0, 1000] rad/s
//! blend_accel_rad_s2 = 1.0     # resume: most acceleration the blend adds, (0, 1e5] rad/s^2
//! profile = "auto"             # "auto" | "rt" | "non-rt": the defaults of the four thresholds below
//!                              # (teleop::safety_profile; auto = rt on a PREEMPT_RT kernel); --safety-profile overrides
//! plant_missed_periods = 3     # stop commanding (tau = 0 + brake) after this many periods without a state, [1, 10000]
//!                              # (default: the profile's; rt 3 periods, non-rt 150 ms)
//! future_tolerance_s = 0.0     # how far a send stamp may be ahead of the receiver, [0, 1] s
//! safe_stop_kp_nm_per_rad = [400.0, 400.0]  # safe stop tau = G_o + Kp (q_hold - q) - Kd q', [0, 1e6]
//! safe_stop_kd_nm_s_per_rad = [150.0, 150.0] # (0, 1e6]
//! brake_after_periods = 5      # plant: brake after this many periods without a torque command, [1, 10000]
//!                              # (default: the profile's; rt 5 periods, non-rt 150 ms)
//! peer_stale_periods = 20      # a peer whose stream is silent this many periods is dead, [1, 100000]
//!                              # (default: the profile's; rt 20 periods, non-rt 250 ms)
//! escalation_periods = 10      # controller: this many deadlines missed in a burst (or 10 times as many
//!                              # at over 10 % sustained) -> safe stop, [1, 100000] (default: the profile's;
//!                              # rt 10 periods, non-rt 150 ms)
//! brake_damping_nm_s_per_rad = [50.0, 10.0] # plant: brake's viscous damping, (0, 1e6]
//!
//! [faults]                     # optional: deterministic fault injection (teleop sim); every key optional
//! master_stall = { start_s = 5.0, duration_s = 0.2 }   # master samples in [start, start + duration) never sent
//! nan_master_ticks = [3000]    # master samples of these ticks have q_1 = NaN, at most 10000 ticks
//! out_of_range_master_ticks = [4000] # q_1 = 1e6 rad (rejected only if [limits] bounds q)
//! delay_spike = { start_s = 8.0, duration_s = 0.1, delay_s = 1.3 } # samples sent in the window take delay_s to arrive, FIFO
//!                              # (the controller still looks up T(t): beyond T + hold_timeout_s it holds)
//! master_loss_rate = 0.1       # each master sample lost with this probability, [0, 0.9]
//! seed = 1                     # of the loss draws, [0, 2^53]
//! plant_state_stall = { start_s = 12.0, duration_s = 1.0 } # no slave state reaches the controller in the window
//! # windows: start_s in [0, 3600] s, duration_s in (0, 3600] s; delay_spike.delay_s in (0, 10] s
//! ```
//!
//! Later issues add sections (a tissue contact model, a master mode) as new optional
//! tables with defaults, so every file written against this schema keeps parsing.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! let s = scenario::load("paper-sim-smc-dob", &Overrides::default()).expect("built-in");
//! assert_eq!(s.run.rate_hz, 1000.0);
//! assert!(s.controller.observer_x.is_some());
//! let err = scenario::load("paper-sim", &Overrides::default()).unwrap_err();
//! assert!(err.to_string().contains("paper-sim-smc-low"));
//! ```

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use plant_sim::{
    DisturbanceSum, DisturbanceTerm, Friction, MAX_DISTURBANCE_TERMS, SineTrajectory, Sinusoid,
    TableTrajectory, Trajectory,
};
use rt_core::pipeline::unchecked_limits;

pub use crate::safety_profile::{ProfileChoice, SafetyProfile};
use rt_core::safety::{MasterWatchdogConfig, SafeStopGains, SampleLimits};
use rt_core::{
    DelayModel, DelayProfile, DelaySegment, JointState, MAX_DELAY_SEGMENTS, MasterSample, Matrix,
    ReferenceShaping, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector,
};
use serde::Deserialize;

/// Joints of the scenarios' arm (the paper's 2-DOF model).
pub const JOINTS: usize = 2;

/// The largest delay line a run may need, samples: `max_delay * rate` must fit.
pub const MAX_DELAY_LINE_SAMPLES: usize = 65_536;

/// The most ticks a run may have (the simulator keeps every tick for the metrics).
pub const MAX_TICKS: u64 = 4_000_000;

/// The built-in scenarios: name and file text.
const BUILTIN: [(&str, &str); 12] = [
    (
        "paper-sim-smc-low",
        include_str!("../scenarios/paper-sim-smc-low.toml"),
    ),
    (
        "paper-sim-smc-high",
        include_str!("../scenarios/paper-sim-smc-high.toml"),
    ),
    (
        "paper-sim-smc-dob",
        include_str!("../scenarios/paper-sim-smc-dob.toml"),
    ),
    (
        "paper-exp-smc",
        include_str!("../scenarios/paper-exp-smc.toml"),
    ),
    (
        "paper-exp-smc-dob",
        include_str!("../scenarios/paper-exp-smc-dob.toml"),
    ),
    (
        "paper-sim-smc-low-tv",
        include_str!("../scenarios/paper-sim-smc-low-tv.toml"),
    ),
    (
        "paper-sim-smc-high-tv",
        include_str!("../scenarios/paper-sim-smc-high-tv.toml"),
    ),
    (
        "paper-sim-smc-dob-tv",
        include_str!("../scenarios/paper-sim-smc-dob-tv.toml"),
    ),
    (
        "paper-exp-smc-const",
        include_str!("../scenarios/paper-exp-smc-const.toml"),
    ),
    (
        "paper-exp-smc-dob-const",
        include_str!("../scenarios/paper-exp-smc-dob-const.toml"),
    ),
    (
        "robust-sim-tv",
        include_str!("../scenarios/robust-sim-tv.toml"),
    ),
    ("robust-sim", include_str!("../scenarios/robust-sim.toml")),
];

/// The names of the built-in scenarios.
///
/// ```
/// assert_eq!(teleop::scenario::builtin_names().count(), 12);
/// ```
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(name, _)| *name)
}

/// The TOML text of a built-in scenario.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// A fully checked scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Short name (the built-in name, the file's `name`, or its stem).
    pub name: String,
    /// One line on what it reproduces.
    pub description: String,
    /// Rate, duration, integration and metrics window.
    pub run: RunSettings,
    /// The control law and its tuning.
    pub controller: ControllerSettings,
    /// The one-way delay `T(t)` (`T_m = T_s`).
    pub delay: DelayProfile,
    /// How the delay was given, e.g. `const:1s` or `paper-piecewise` (`,arrival` appended
    /// for the arrival model).
    pub delay_label: String,
    /// The paper's `q_m(t - T(t))` or a FIFO network's arrivals (`[delay] model`).
    pub delay_model: DelayModel,
    /// `[metrics] delay_change_settle_s`: when set, the summary reports the paper's
    /// target `e_paper` outside this long after each delay change, s.
    pub delay_change_settle_s: Option<f64>,
    /// The master's motion.
    pub master: Trajectory<JOINTS>,
    /// The master's position before its first sample reaches the slave (held at rest).
    pub master_rest: MasterSample<JOINTS>,
    /// The slave's state at t = 0.
    pub initial: JointState<JOINTS>,
    /// The model the controller and observer use.
    pub arm_nominal: TwoLinkArm,
    /// The simulated arm (differs from the nominal one when there is model error).
    pub arm_true: TwoLinkArm,
    /// The external disturbance on the plant.
    pub disturbance: DisturbanceSum<JOINTS>,
    /// Limits on samples and torques (`[limits]`; unchecked when absent).
    pub limits: SampleLimits<JOINTS>,
    /// Watchdog, safe-stop and brake settings (`[safety]`).
    pub safety: SafetySettings,
    /// Fault injection for the simulator (`[faults]`), if the file has the section.
    pub faults: Option<FaultSettings>,
    /// Things that are allowed but probably not meant (e.g. `Lambda h >= 2`).
    pub warnings: Vec<String>,
}

/// The `[safety]` section, in the units the core takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySettings {
    /// The profile the thresholds default from (resolved: `auto` is gone).
    pub profile: SafetyProfile,
    /// Periods a peer's stream may be silent before the peer counts as dead.
    pub peer_stale_periods: u32,
    /// Deadlines missed in a burst before the controller's safe stop (the sustained
    /// limit is this many per ten times as many cycles).
    pub escalation_periods: u32,
    /// The master watchdog's timeouts and shaping.
    pub master_watchdog: MasterWatchdogConfig,
    /// Periods without a plant state before the controller stops commanding.
    pub plant_missed_periods: u32,
    /// How far ahead of the receiver a send stamp may be, ns.
    pub future_tolerance_ns: i64,
    /// The safe stop's gains (its torque limit: `[limits] torque_nm`, else unlimited).
    pub safe_stop: SafeStopGains<JOINTS>,
    /// The plant's brake: periods without a torque command before it engages.
    pub brake_after_periods: u32,
    /// The plant's brake: viscous damping, N m s/rad.
    pub brake_damping_nm_s_per_rad: Vector<JOINTS>,
}

impl SafetySettings {
    /// The four thresholds in force (the profile's, or the file's where it sets them).
    pub fn thresholds(&self) -> crate::safety_profile::Thresholds {
        crate::safety_profile::Thresholds {
            plant_missed_periods: self.plant_missed_periods,
            brake_after_periods: self.brake_after_periods,
            peer_stale_periods: self.peer_stale_periods,
            escalation_periods: self.escalation_periods,
        }
    }

    /// `profile non-rt: plant state lost after ... ms, ...` at `rate_hz`: the line
    /// `teleop run` and `teleop soak` open with.
    pub fn describe(&self, rate_hz: f64) -> String {
        format!(
            "safety profile {}: {}",
            self.profile,
            self.thresholds().describe(rate_hz)
        )
    }
}

/// A time window `[start_ns, start_ns + duration_ns)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Start, ns.
    pub start_ns: i64,
    /// Duration, ns (> 0).
    pub duration_ns: i64,
}

impl Window {
    /// Whether `t_ns` is inside.
    pub fn contains(&self, t_ns: i64) -> bool {
        t_ns >= self.start_ns && t_ns - self.start_ns < self.duration_ns
    }
}

/// The `[faults]` section: what the simulator injects.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSettings {
    /// Master samples of this window are never sent.
    pub master_stall: Option<Window>,
    /// Ticks whose master sample has `q_1 = NaN` (sorted).
    pub nan_master_ticks: Vec<u64>,
    /// Ticks whose master sample has `q_1 = 1e6 rad` (sorted).
    pub out_of_range_master_ticks: Vec<u64>,
    /// Master samples sent in the window take this long to arrive, ns (FIFO: later
    /// samples queue behind them).
    pub delay_spike: Option<(Window, i64)>,
    /// Probability that a master sample is lost.
    pub master_loss_rate: f64,
    /// Seed of the loss draws.
    pub seed: u64,
    /// No slave state reaches the controller in this window.
    pub plant_state_stall: Option<Window>,
}

/// The position an out-of-range fault puts on joint 1, rad.
pub const OUT_OF_RANGE_Q_RAD: f64 = 1e6;

/// How a run is clocked and measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// Requested controller rate, Hz.
    pub rate_hz: f64,
    /// Tick period, `round(1e9 / rate_hz)` ns; the simulator's clock is `k * period_ns`.
    pub period_ns: i64,
    /// Requested duration, s.
    pub duration_s: f64,
    /// Ticks simulated: `round(duration_s * 1e9 / period_ns)`.
    pub ticks: u64,
    /// RK4 sub-steps of the plant per tick.
    pub rk4_substeps: u32,
    /// Start of the metrics window, s.
    pub window_start_s: f64,
}

impl RunSettings {
    /// The actual rate `1e9 / period_ns`, Hz.
    pub fn effective_rate_hz(&self) -> f64 {
        1e9 / self.period_ns as f64
    }
}

/// Which control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Eq. 10.
    Smc,
    /// Eq. 14 with the observer of eqs. 11-13.
    SmcDob,
    /// Beyond the paper: eq. 14 with `-K S`, on a reference that never jumps.
    RobustSmcDob,
}

impl ControllerKind {
    /// `"smc"`, `"smc-dob"` or `"robust-smc-dob"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Smc => "smc",
            Self::SmcDob => "smc-dob",
            Self::RobustSmcDob => "robust-smc-dob",
        }
    }
}

/// The control law's tuning, ready for `rt-core`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings {
    /// SMC or SMC-DOB.
    pub kind: ControllerKind,
    /// `Lambda`, the switching gain and function.
    pub gains: SmcGains<JOINTS>,
    /// The observer's `X` (SMC-DOB only), in the layout the file asked for.
    pub observer_x: Option<Matrix<JOINTS>>,
    /// The torque limit (off unless the file sets one).
    pub torque_limit: TorqueLimit<JOINTS>,
    /// The diagonal of `K` (robust SMC-DOB only), N m s/rad.
    pub reaching_gain: Option<Vector<JOINTS>>,
    /// The reference generator's bounds (robust SMC-DOB only).
    pub shaping: Option<ReferenceShaping>,
}

/// Command-line overrides, applied to the file before it is checked (so a bad
/// `--rate-hz` is reported like a bad `run.rate_hz`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--rate-hz`.
    pub rate_hz: Option<f64>,
    /// `--duration`.
    pub duration_s: Option<f64>,
    /// `--delay`.
    pub delay: Option<DelayOverride>,
    /// `--safety-profile`.
    pub safety_profile: Option<ProfileChoice>,
    /// What `auto` resolves to; `None`: from the running kernel
    /// ([`ProfileChoice::resolve`]). `teleop sim` runs in simulated time, where no host
    /// stalls, and sets `rt`.
    pub auto_profile: Option<SafetyProfile>,
}

impl Overrides {
    /// No override, and `auto` meaning `rt`: for runs in simulated time (`teleop sim`),
    /// which no host stall reaches, so their results do not depend on the host's kernel.
    pub fn simulated() -> Self {
        Self {
            auto_profile: Some(SafetyProfile::Rt),
            ..Self::default()
        }
    }
}

/// `--delay const:SECONDS | paper-piecewise`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DelayOverride {
    /// A constant delay, s.
    ConstantS(f64),
    /// The experiment section's piecewise profile.
    PaperPiecewise,
}

impl FromStr for DelayOverride {
    type Err = String;

    /// ```
    /// use teleop::scenario::DelayOverride;
    /// assert_eq!("const:0.5".parse(), Ok(DelayOverride::ConstantS(0.5)));
    /// assert_eq!("paper-piecewise".parse(), Ok(DelayOverride::PaperPiecewise));
    /// assert!("1s".parse::<DelayOverride>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "paper-piecewise" {
            return Ok(Self::PaperPiecewise);
        }
        let bad =
            || format!("`{s}`: expected `const:SECONDS` (e.g. const:1.0) or `paper-piecewise`");
        let seconds = s.strip_prefix("const:").ok_or_else(bad)?;
        seconds
            .trim_end_matches('s')
            .parse()
            .map(Self::ConstantS)
            .map_err(|_| bad())
    }
}

/// Why a scenario could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioError {
    /// Not a built-in name and not a file.
    UnknownScenario {
        /// What was asked for.
        name: String,
        /// The built-in names.
        known: Vec<&'static str>,
    },
    /// A file could not be read.
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// The TOML is malformed or does not fit the schema (the toml crate's located message).
    Toml {
        /// Which scenario.
        origin: String,
        /// The located message.
        message: String,
    },
    /// A field is outside its allowed range.
    OutOfRange {
        /// Dotted path, e.g. `controller.lambda[1]`.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A field is missing, superfluous, or contradicts another one.
    Invalid {
        /// Dotted path.
        field: String,
        /// What is wrong and what would be right.
        reason: String,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownScenario { name, known } => write!(
                f,
                "unknown scenario `{name}`: not a file and not a built-in; built-in scenarios are {}",
                known.join(", ")
            ),
            Self::Read { path, reason } => write!(f, "cannot read {}: {reason}", path.display()),
            Self::Toml { origin, message } => write!(f, "scenario {origin}: {message}"),
            Self::OutOfRange {
                field,
                value,
                allowed,
            } => write!(f, "{field} = {value} is out of range: allowed is {allowed}"),
            Self::Invalid { field, reason } => write!(f, "{field}: {reason}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Loads `name_or_path`: a built-in name, or a path to a TOML file (anything ending in
/// `.toml` or naming an existing file). Overrides are applied before checking.
pub fn load(name_or_path: &str, overrides: &Overrides) -> Result<Scenario, ScenarioError> {
    if let Some(text) = builtin_text(name_or_path) {
        return parse(text, name_or_path, None, overrides);
    }
    let path = Path::new(name_or_path);
    if name_or_path.ends_with(".toml") || path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let origin = path.display().to_string();
        return parse(&text, &origin, path.parent(), overrides);
    }
    Err(ScenarioError::UnknownScenario {
        name: name_or_path.to_string(),
        known: builtin_names().collect(),
    })
}

/// Parses and checks scenario `text`. `origin` names it in messages (and is the default
/// name); relative trajectory files are looked up in `base_dir` (or the working
/// directory).
pub fn parse(
    text: &str,
    origin: &str,
    base_dir: Option<&Path>,
    overrides: &Overrides,
) -> Result<Scenario, ScenarioError> {
    let mut file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Toml {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    let mut labels = Labels::default();
    if let Some(rate_hz) = overrides.rate_hz {
        file.run.rate_hz = rate_hz;
        labels.0.push(("run.rate_hz", "--rate-hz"));
    }
    if let Some(duration_s) = overrides.duration_s {
        file.run.duration_s = duration_s;
        labels.0.push(("run.duration_s", "--duration"));
    }
    if let Some(delay) = overrides.delay {
        // The override replaces the profile; the file's delay model stays.
        let model = file.delay.model();
        file.delay = match delay {
            DelayOverride::ConstantS(delay_s) => DelayFile::Constant { delay_s, model },
            DelayOverride::PaperPiecewise => DelayFile::PaperPiecewise { model },
        };
        labels.0.push(("delay.delay_s", "--delay"));
    }
    let default_name = Path::new(origin)
        .file_stem()
        .map_or_else(|| origin.to_string(), |s| s.to_string_lossy().into_owned());
    file.check(default_name, base_dir, &labels, overrides)
}

// ---------------------------------------------------------------------------------------
// The raw file, as serde reads it.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    run: RunFile,
    controller: ControllerFile,
    delay: DelayFile,
    #[serde(default)]
    master: MasterFile,
    #[serde(default)]
    initial: InitialFile,
    #[serde(default)]
    arm: ArmsFile,
    #[serde(default)]
    disturbance: Vec<DisturbanceFile>,
    #[serde(default)]
    limits: LimitsFile,
    #[serde(default)]
    safety: SafetyFile,
    faults: Option<FaultsFile>,
    #[serde(default)]
    metrics: MetricsFile,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsFile {
    delay_change_settle_s: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    max_accel_rad_s2: Option<f64>,
    min_transition_s: Option<f64>,
    jump_tolerance_rad: Option<f64>,
    jump_tolerance_rad_s: Option<f64>,
}

#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum DelayModelKind {
    #[default]
    Paper,
    Arrival,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsFile {
    q_min_rad: Option<Vec<f64>>,
    q_max_rad: Option<Vec<f64>>,
    qd_max_rad_s: Option<Vec<f64>>,
    qdd_max_rad_s2: Option<Vec<f64>>,
    torque_nm: Option<Vec<f64>>,
    force_n: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SafetyFile {
    profile: Option<String>,
    peer_stale_periods: Option<i64>,
    escalation_periods: Option<i64>,
    hold_timeout_s: Option<f64>,
    stop_timeout_s: Option<f64>,
    ramp_s: Option<f64>,
    blend_s: Option<f64>,
    blend_speed_rad_s: Option<f64>,
    blend_accel_rad_s2: Option<f64>,
    plant_missed_periods: Option<i64>,
    future_tolerance_s: Option<f64>,
    safe_stop_kp_nm_per_rad: Option<Vec<f64>>,
    safe_stop_kd_nm_s_per_rad: Option<Vec<f64>>,
    brake_after_periods: Option<i64>,
    brake_damping_nm_s_per_rad: Option<Vec<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultsFile {
    master_stall: Option<WindowFile>,
    #[serde(default)]
    nan_master_ticks: Vec<i64>,
    #[serde(default)]
    out_of_range_master_ticks: Vec<i64>,
    delay_spike: Option<SpikeFile>,
    master_loss_rate: Option<f64>,
    seed: Option<i64>,
    plant_state_stall: Option<WindowFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindowFile {
    start_s: f64,
    duration_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpikeFile {
    start_s: f64,
    duration_s: f64,
    delay_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunFile {
    #[serde(default = "default_rate_hz")]
    rate_hz: f64,
    #[serde(default = "default_duration_s")]
    duration_s: f64,
    #[serde(default = "default_substeps")]
    rk4_substeps: i64,
    #[serde(default = "default_window_start_s")]
    metrics_window_start_s: f64,
}

fn default_rate_hz() -> f64 {
    1000.0
}
fn default_duration_s() -> f64 {
    20.0
}
fn default_substeps() -> i64 {
    4
}
fn default_window_start_s() -> f64 {
    2.0
}

impl Default for RunFile {
    fn default() -> Self {
        Self {
            rate_hz: default_rate_hz(),
            duration_s: default_duration_s(),
            rk4_substeps: default_substeps(),
            metrics_window_start_s: default_window_start_s(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    kind: ControllerKind,
    lambda: Vec<f64>,
    switching_gain: f64,
    #[serde(default)]
    switching: SwitchingKind,
    boundary: Option<f64>,
    torque_limit_nm: Option<Vec<f64>>,
    observer: Option<ObserverFile>,
    reaching_gain: Option<Vec<f64>>,
    reference: Option<ReferenceFile>,
}

#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum SwitchingKind {
    #[default]
    Sign,
    Saturation,
    Tanh,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObserverFile {
    x: Vec<f64>,
    #[serde(default)]
    x_layout: XLayout,
}

#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum XLayout {
    #[default]
    RowMajor,
    ColumnMajor,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum DelayFile {
    Constant {
        delay_s: f64,
        #[serde(default)]
        model: DelayModelKind,
    },
    PaperPiecewise {
        #[serde(default)]
        model: DelayModelKind,
    },
    Steps {
        segments: Vec<SegmentFile>,
        #[serde(default)]
        model: DelayModelKind,
    },
}

impl DelayFile {
    fn model(&self) -> DelayModelKind {
        match self {
            Self::Constant { model, .. }
            | Self::PaperPiecewise { model }
            | Self::Steps { model, .. } => *model,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    until_s: f64,
    delay_s: f64,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MasterFile {
    #[serde(default)]
    trajectory: TrajectoryFile,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum TrajectoryFile {
    Sine {
        amplitude_rad: Vec<f64>,
        omega_rad_s: f64,
    },
    Csv {
        file: String,
    },
}

impl Default for TrajectoryFile {
    fn default() -> Self {
        Self::Sine {
            amplitude_rad: vec![0.5; JOINTS],
            omega_rad_s: 1.0,
        }
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    q_s_rad: Option<Vec<f64>>,
    qd_s_rad_s: Option<Vec<f64>>,
    q_m_rad: Option<Vec<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmsFile {
    #[serde(default)]
    nominal: ArmFile,
    #[serde(default, rename = "true")]
    true_arm: ArmFile,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    m1_kg: Option<f64>,
    m2_kg: Option<f64>,
    l1_m: Option<f64>,
    l2_m: Option<f64>,
    g_mps2: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum DisturbanceFile {
    PaperEq46,
    Sinusoid {
        amplitude_nm: Vec<f64>,
        frequency_hz: f64,
        #[serde(default)]
        phase_rad: f64,
    },
    Friction {
        viscous_nm_s_per_rad: Option<Vec<f64>>,
        coulomb_nm: Option<Vec<f64>>,
        #[serde(default = "default_velocity_scale")]
        velocity_scale_rad_s: f64,
    },
}

fn default_velocity_scale() -> f64 {
    0.01
}

// ---------------------------------------------------------------------------------------
// Checking.

/// Fields set from the command line, to say so in messages.
#[derive(Default)]
struct Labels(Vec<(&'static str, &'static str)>);

impl Labels {
    fn has(&self, field: &str) -> bool {
        self.0.iter().any(|(f, _)| *f == field)
    }

    fn name(&self, field: &str) -> String {
        match self.0.iter().find(|(f, _)| *f == field) {
            Some((_, flag)) => format!("{field} (from {flag})"),
            None => field.to_string(),
        }
    }
}

/// An interval to check a value against, with how to say it.
#[derive(Clone, Copy)]
struct Range {
    min: f64,
    max: f64,
    min_open: bool,
    unit: &'static str,
}

impl Range {
    const fn closed(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: false,
            unit,
        }
    }
    const fn left_open(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: true,
            unit,
        }
    }
    fn contains(&self, v: f64) -> bool {
        let above = if self.min_open {
            v > self.min
        } else {
            v >= self.min
        };
        above && v <= self.max
    }
    fn describe(&self) -> String {
        let open = if self.min_open { "(" } else { "[" };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {}]{unit}", self.min, self.max)
    }
}

fn check(labels: &Labels, field: &str, value: f64, range: Range) -> Result<f64, ScenarioError> {
    if value.is_finite() && range.contains(value) {
        Ok(value)
    } else {
        Err(ScenarioError::OutOfRange {
            field: labels.name(field),
            value: value.to_string(),
            allowed: range.describe(),
        })
    }
}

fn check_vector(
    labels: &Labels,
    field: &str,
    values: &[f64],
    range: Range,
) -> Result<Vector<JOINTS>, ScenarioError> {
    if values.len() != JOINTS {
        return Err(ScenarioError::Invalid {
            field: labels.name(field),
            reason: format!(
                "has {} entries: exactly {JOINTS} are needed (one per joint)",
                values.len()
            ),
        });
    }
    let mut v = Vector::<JOINTS>::zeros();
    for (i, &x) in values.iter().enumerate() {
        v[i] = check(labels, &format!("{field}[{i}]"), x, range)?;
    }
    Ok(v)
}

fn invalid(field: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.to_string(),
        reason: reason.into(),
    }
}

const MAX_DELAY_S: f64 = 10.0;

impl ScenarioFile {
    fn check(
        self,
        default_name: String,
        base_dir: Option<&Path>,
        labels: &Labels,
        overrides: &Overrides,
    ) -> Result<Scenario, ScenarioError> {
        let mut warnings = Vec::new();
        let run = self.run.check(labels, &mut warnings)?;
        let controller = self.controller.check(labels)?;
        let h = run.period_ns as f64 / 1e9;
        for (i, l) in controller.gains.lambda.iter().enumerate() {
            if l * h >= 2.0 {
                warnings.push(format!(
                    "controller.lambda[{i}] * h = {l} * {h} s = {:.3} >= 2: the sampled loop is unstable (raise run.rate_hz above {:.0} Hz)",
                    l * h,
                    l / 2.0
                ));
            }
        }
        let (delay, mut delay_label) = self.delay.check(labels)?;
        let delay_model = match self.delay.model() {
            DelayModelKind::Paper => DelayModel::Paper,
            DelayModelKind::Arrival => {
                delay_label.push_str(",arrival");
                DelayModel::Arrival
            }
        };
        let delay_change_settle_s = self
            .metrics
            .delay_change_settle_s
            .map(|v| {
                check(
                    labels,
                    "metrics.delay_change_settle_s",
                    v,
                    Range::closed(0.0, MAX_DELAY_S, "s"),
                )
            })
            .transpose()?;
        let required =
            rt_core::pipeline::required_line_capacity(delay.max_delay_ns(), run.period_ns);
        if required > MAX_DELAY_LINE_SAMPLES {
            return Err(ScenarioError::Invalid {
                field: labels.name("delay"),
                reason: format!(
                    "a maximum delay of {} s at {} Hz needs a delay line of {required} samples: allowed is at most {MAX_DELAY_LINE_SAMPLES} (lower the delay or the rate)",
                    delay.max_delay_ns() as f64 / 1e9,
                    run.rate_hz
                ),
            });
        }
        let q_s = match &self.initial.q_s_rad {
            Some(v) => check_vector(
                labels,
                "initial.q_s_rad",
                v,
                Range::closed(-100.0, 100.0, "rad"),
            )?,
            None => Vector::zeros(),
        };
        let qd_s = match &self.initial.qd_s_rad_s {
            Some(v) => check_vector(
                labels,
                "initial.qd_s_rad_s",
                v,
                Range::closed(-1000.0, 1000.0, "rad/s"),
            )?,
            None => Vector::zeros(),
        };
        let q_m = match &self.initial.q_m_rad {
            Some(v) => Some(check_vector(
                labels,
                "initial.q_m_rad",
                v,
                Range::closed(-100.0, 100.0, "rad"),
            )?),
            None => None,
        };
        let master = self.master.trajectory.check(labels, q_m, base_dir)?;
        let master_rest =
            MasterSample::at_rest(plant_sim::MasterTrajectory::sample(&master, 0.0).q);
        let arm_nominal = self
            .arm
            .nominal
            .check(labels, "arm.nominal", &TwoLinkArm::PAPER)?;
        let arm_true = self.arm.true_arm.check(labels, "arm.true", &arm_nominal)?;
        if self.disturbance.len() > MAX_DISTURBANCE_TERMS {
            return Err(invalid(
                "disturbance",
                format!(
                    "{} terms: at most {MAX_DISTURBANCE_TERMS} are allowed",
                    self.disturbance.len()
                ),
            ));
        }
        let terms = self
            .disturbance
            .iter()
            .enumerate()
            .map(|(i, d)| d.check(labels, &format!("disturbance[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let disturbance =
            DisturbanceSum::from_terms(terms).map_err(|e| invalid("disturbance", e.to_string()))?;
        let limits = self.limits.check(labels)?;
        let safety = self.safety.check(labels, run.rate_hz, overrides)?;
        let faults = self.faults.as_ref().map(|f| f.check(labels)).transpose()?;
        Ok(Scenario {
            name: self.name.unwrap_or(default_name),
            description: self.description.unwrap_or_default(),
            run,
            controller,
            delay,
            delay_label,
            delay_model,
            delay_change_settle_s,
            master,
            master_rest,
            initial: JointState { q: q_s, qd: qd_s },
            arm_nominal,
            arm_true,
            disturbance,
            limits,
            safety,
            faults,
            warnings,
        })
    }
}

impl LimitsFile {
    fn check(&self, labels: &Labels) -> Result<SampleLimits<JOINTS>, ScenarioError> {
        let mut limits = unchecked_limits::<JOINTS>();
        let position = Range::closed(-1000.0, 1000.0, "rad");
        if let Some(v) = &self.q_min_rad {
            limits.q_min_rad = check_vector(labels, "limits.q_min_rad", v, position)?;
        }
        if let Some(v) = &self.q_max_rad {
            limits.q_max_rad = check_vector(labels, "limits.q_max_rad", v, position)?;
        }
        for i in 0..JOINTS {
            let (lo, hi) = (limits.q_min_rad[i], limits.q_max_rad[i]);
            if hi <= lo {
                return Err(ScenarioError::OutOfRange {
                    field: format!("limits.q_max_rad[{i}]"),
                    value: hi.to_string(),
                    allowed: format!("> limits.q_min_rad[{i}] = {lo} rad"),
                });
            }
        }
        let magnitude =
            |field: &str, v: &Option<Vec<f64>>, max: f64, unit, default: Vector<JOINTS>| {
                v.as_ref().map_or(Ok(default), |v| {
                    check_vector(labels, field, v, Range::left_open(0.0, max, unit))
                })
            };
        limits.qd_max_radps = magnitude(
            "limits.qd_max_rad_s",
            &self.qd_max_rad_s,
            1e4,
            "rad/s",
            limits.qd_max_radps,
        )?;
        limits.qdd_max_radps2 = magnitude(
            "limits.qdd_max_rad_s2",
            &self.qdd_max_rad_s2,
            1e7,
            "rad/s^2",
            limits.qdd_max_radps2,
        )?;
        limits.tau_max_nm = magnitude(
            "limits.torque_nm",
            &self.torque_nm,
            1e6,
            "N m",
            limits.tau_max_nm,
        )?;
        if let Some(f) = self.force_n {
            limits.force_max_n =
                check(labels, "limits.force_n", f, Range::left_open(0.0, 1e6, "N"))?;
        }
        limits
            .validate()
            .map_err(|e| invalid("limits", e.to_string()))?;
        Ok(limits)
    }
}

fn seconds_field(
    labels: &Labels,
    field: &str,
    value: Option<f64>,
    default_ns: i64,
    range: Range,
) -> Result<i64, ScenarioError> {
    match value {
        Some(v) => Ok(seconds_to_ns(check(labels, field, v, range)?).max(1)),
        None => Ok(default_ns),
    }
}

fn count_field(
    labels: &Labels,
    field: &str,
    value: Option<i64>,
    default: u32,
    max: u32,
) -> Result<u32, ScenarioError> {
    match value {
        Some(v) if (1..=i64::from(max)).contains(&v) => Ok(v as u32),
        Some(v) => Err(ScenarioError::OutOfRange {
            field: labels.name(field),
            value: v.to_string(),
            allowed: format!("[1, {max}] periods"),
        }),
        None => Ok(default),
    }
}

impl SafetyFile {
    fn check(
        &self,
        labels: &Labels,
        rate_hz: f64,
        overrides: &Overrides,
    ) -> Result<SafetySettings, ScenarioError> {
        let choice = match (overrides.safety_profile, &self.profile) {
            (Some(c), _) => c,
            (None, Some(text)) => {
                text.parse::<ProfileChoice>()
                    .map_err(|e| ScenarioError::OutOfRange {
                        field: labels.name("safety.profile"),
                        value: format!("{text:?}"),
                        allowed: e
                            .split_once(": ")
                            .map_or(e.clone(), |(_, allowed)| allowed.to_string()),
                    })?
            }
            (None, None) => ProfileChoice::Auto,
        };
        let profile = match (choice, overrides.auto_profile) {
            (ProfileChoice::Auto, Some(p)) => p,
            (c, _) => c.resolve(),
        };
        let defaults = profile.thresholds(rate_hz);
        let d = MasterWatchdogConfig::DEFAULT;
        let master_watchdog = MasterWatchdogConfig {
            hold_timeout_ns: seconds_field(
                labels,
                "safety.hold_timeout_s",
                self.hold_timeout_s,
                d.hold_timeout_ns,
                Range::left_open(0.0, 10.0, "s"),
            )?,
            stop_timeout_ns: seconds_field(
                labels,
                "safety.stop_timeout_s",
                self.stop_timeout_s,
                d.stop_timeout_ns,
                Range::left_open(0.0, 60.0, "s"),
            )?,
            ramp_ns: seconds_field(
                labels,
                "safety.ramp_s",
                self.ramp_s,
                d.ramp_ns,
                Range::left_open(0.0, 10.0, "s"),
            )?,
            blend_ns: seconds_field(
                labels,
                "safety.blend_s",
                self.blend_s,
                d.blend_ns,
                Range::left_open(0.0, 10.0, "s"),
            )?,
            blend_speed_radps: match self.blend_speed_rad_s {
                Some(v) => check(
                    labels,
                    "safety.blend_speed_rad_s",
                    v,
                    Range::left_open(0.0, 1000.0, "rad/s"),
                )?,
                None => d.blend_speed_radps,
            },
            blend_accel_radps2: match self.blend_accel_rad_s2 {
                Some(v) => check(
                    labels,
                    "safety.blend_accel_rad_s2",
                    v,
                    Range::left_open(0.0, 1e5, "rad/s^2"),
                )?,
                None => d.blend_accel_radps2,
            },
        };
        let future_tolerance_ns = match self.future_tolerance_s {
            Some(v) => seconds_to_ns(check(
                labels,
                "safety.future_tolerance_s",
                v,
                Range::closed(0.0, 1.0, "s"),
            )?),
            None => 0,
        };
        let gains = |field: &str, v: &Option<Vec<f64>>, range: Range, default: f64| {
            v.as_ref().map_or(Ok(Vector::repeat(default)), |v| {
                check_vector(labels, field, v, range)
            })
        };
        let safe_stop = SafeStopGains {
            kp_nm_per_rad: gains(
                "safety.safe_stop_kp_nm_per_rad",
                &self.safe_stop_kp_nm_per_rad,
                Range::closed(0.0, 1e6, "N m/rad"),
                400.0,
            )?,
            kd_nm_s_per_rad: gains(
                "safety.safe_stop_kd_nm_s_per_rad",
                &self.safe_stop_kd_nm_s_per_rad,
                Range::left_open(0.0, 1e6, "N m s/rad"),
                150.0,
            )?,
            torque_limit_nm: Vector::repeat(f64::MAX),
        };
        let brake_damping_nm_s_per_rad = match &self.brake_damping_nm_s_per_rad {
            Some(v) => check_vector(
                labels,
                "safety.brake_damping_nm_s_per_rad",
                v,
                Range::left_open(0.0, 1e6, "N m s/rad"),
            )?,
            None => Vector::<JOINTS>::new(50.0, 10.0),
        };
        Ok(SafetySettings {
            profile,
            peer_stale_periods: count_field(
                labels,
                "safety.peer_stale_periods",
                self.peer_stale_periods,
                defaults.peer_stale_periods,
                100_000,
            )?,
            escalation_periods: count_field(
                labels,
                "safety.escalation_periods",
                self.escalation_periods,
                defaults.escalation_periods,
                100_000,
            )?,
            master_watchdog,
            plant_missed_periods: count_field(
                labels,
                "safety.plant_missed_periods",
                self.plant_missed_periods,
                defaults.plant_missed_periods,
                10_000,
            )?,
            future_tolerance_ns,
            safe_stop,
            brake_after_periods: count_field(
                labels,
                "safety.brake_after_periods",
                self.brake_after_periods,
                defaults.brake_after_periods,
                10_000,
            )?,
            brake_damping_nm_s_per_rad,
        })
    }
}

/// The most ticks a `[faults]` tick list may hold.
const MAX_FAULT_TICKS: usize = 10_000;

fn window(labels: &Labels, field: &str, w: (f64, f64)) -> Result<Window, ScenarioError> {
    let start_s = check(
        labels,
        &format!("{field}.start_s"),
        w.0,
        Range::closed(0.0, 3600.0, "s"),
    )?;
    let duration_s = check(
        labels,
        &format!("{field}.duration_s"),
        w.1,
        Range::left_open(0.0, 3600.0, "s"),
    )?;
    Ok(Window {
        start_ns: seconds_to_ns(start_s),
        duration_ns: seconds_to_ns(duration_s).max(1),
    })
}

fn ticks_field(labels: &Labels, field: &str, ticks: &[i64]) -> Result<Vec<u64>, ScenarioError> {
    if ticks.len() > MAX_FAULT_TICKS {
        return Err(invalid(
            field,
            format!(
                "{} ticks: at most {MAX_FAULT_TICKS} are allowed",
                ticks.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(ticks.len());
    for (i, &t) in ticks.iter().enumerate() {
        if !(0..=MAX_TICKS as i64).contains(&t) {
            return Err(ScenarioError::OutOfRange {
                field: labels.name(&format!("{field}[{i}]")),
                value: t.to_string(),
                allowed: format!("[0, {MAX_TICKS}] (a tick index)"),
            });
        }
        out.push(t as u64);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

impl FaultsFile {
    fn check(&self, labels: &Labels) -> Result<FaultSettings, ScenarioError> {
        let master_stall = self
            .master_stall
            .as_ref()
            .map(|w| window(labels, "faults.master_stall", (w.start_s, w.duration_s)))
            .transpose()?;
        let plant_state_stall = self
            .plant_state_stall
            .as_ref()
            .map(|w| {
                window(
                    labels,
                    "faults.plant_state_stall",
                    (w.start_s, w.duration_s),
                )
            })
            .transpose()?;
        let delay_spike = match &self.delay_spike {
            Some(s) => {
                let w = window(labels, "faults.delay_spike", (s.start_s, s.duration_s))?;
                let extra = check(
                    labels,
                    "faults.delay_spike.delay_s",
                    s.delay_s,
                    Range::left_open(0.0, MAX_DELAY_S, "s"),
                )?;
                Some((w, seconds_to_ns(extra).max(1)))
            }
            None => None,
        };
        let master_loss_rate = match self.master_loss_rate {
            Some(r) => check(
                labels,
                "faults.master_loss_rate",
                r,
                Range::closed(0.0, 0.9, ""),
            )?,
            None => 0.0,
        };
        let seed = match self.seed {
            Some(s) if (0..=(1_i64 << 53)).contains(&s) => s as u64,
            Some(s) => {
                return Err(ScenarioError::OutOfRange {
                    field: labels.name("faults.seed"),
                    value: s.to_string(),
                    allowed: "[0, 9007199254740992]".into(),
                });
            }
            None => 0,
        };
        Ok(FaultSettings {
            master_stall,
            nan_master_ticks: ticks_field(
                labels,
                "faults.nan_master_ticks",
                &self.nan_master_ticks,
            )?,
            out_of_range_master_ticks: ticks_field(
                labels,
                "faults.out_of_range_master_ticks",
                &self.out_of_range_master_ticks,
            )?,
            delay_spike,
            master_loss_rate,
            seed,
            plant_state_stall,
        })
    }
}

impl RunFile {
    fn check(
        &self,
        labels: &Labels,
        warnings: &mut Vec<String>,
    ) -> Result<RunSettings, ScenarioError> {
        let rate_hz = check(
            labels,
            "run.rate_hz",
            self.rate_hz,
            Range::closed(50.0, 100_000.0, "Hz"),
        )?;
        let duration_s = check(
            labels,
            "run.duration_s",
            self.duration_s,
            Range::left_open(0.0, 3600.0, "s"),
        )?;
        let period_ns = (1e9 / rate_hz).round() as i64;
        let ticks = (duration_s * 1e9 / period_ns as f64).round() as u64;
        if ticks > MAX_TICKS {
            return Err(ScenarioError::Invalid {
                field: labels.name("run.duration_s"),
                reason: format!(
                    "{duration_s} s at {rate_hz} Hz is {ticks} ticks: allowed is at most {MAX_TICKS}"
                ),
            });
        }
        if ticks == 0 {
            return Err(ScenarioError::Invalid {
                field: labels.name("run.duration_s"),
                reason: format!("{duration_s} s is shorter than one tick at {rate_hz} Hz"),
            });
        }
        let substeps = check(
            labels,
            "run.rk4_substeps",
            self.rk4_substeps as f64,
            Range::closed(1.0, 1000.0, ""),
        )? as u32;
        let mut window_start_s = check(
            labels,
            "run.metrics_window_start_s",
            self.metrics_window_start_s,
            Range::closed(0.0, 3600.0, "s"),
        )?;
        if window_start_s >= duration_s {
            if !labels.has("run.duration_s") {
                return Err(ScenarioError::OutOfRange {
                    field: "run.metrics_window_start_s".to_string(),
                    value: window_start_s.to_string(),
                    allowed: format!("[0, {duration_s}) s (before the end of the run)"),
                });
            }
            // A short --duration on a scenario whose window starts later: measure it all.
            warnings.push(format!(
                "--duration {duration_s} s ends before run.metrics_window_start_s = {window_start_s} s: the metrics window starts at 0 instead"
            ));
            window_start_s = 0.0;
        }
        Ok(RunSettings {
            rate_hz,
            period_ns,
            duration_s,
            ticks,
            rk4_substeps: substeps,
            window_start_s,
        })
    }
}

impl ControllerFile {
    fn check(&self, labels: &Labels) -> Result<ControllerSettings, ScenarioError> {
        let lambda = check_vector(
            labels,
            "controller.lambda",
            &self.lambda,
            Range::left_open(0.0, 10_000.0, "1/s"),
        )?;
        let switching_gain = check(
            labels,
            "controller.switching_gain",
            self.switching_gain,
            Range::closed(0.0, 10_000.0, "N m"),
        )?;
        let boundary_range = Range::left_open(0.0, 1000.0, "");
        let switching = match (self.switching, self.boundary) {
            (SwitchingKind::Sign, None) => Switching::Sign,
            (SwitchingKind::Sign, Some(_)) => {
                return Err(invalid(
                    "controller.boundary",
                    "only used with switching = \"saturation\" or \"tanh\"; remove it or change controller.switching",
                ));
            }
            (_, None) => {
                return Err(invalid(
                    "controller.boundary",
                    "required with switching = \"saturation\" (Delta of eq. 47) or \"tanh\" (its width)",
                ));
            }
            (SwitchingKind::Saturation, Some(b)) => Switching::Saturation {
                boundary: check(labels, "controller.boundary", b, boundary_range)?,
            },
            (SwitchingKind::Tanh, Some(w)) => Switching::Tanh {
                width: check(labels, "controller.boundary", w, boundary_range)?,
            },
        };
        let torque_limit = match &self.torque_limit_nm {
            Some(limit) => TorqueLimit::symmetric(check_vector(
                labels,
                "controller.torque_limit_nm",
                limit,
                Range::left_open(0.0, 1e6, "N m"),
            )?),
            None => TorqueLimit::off(),
        };
        let observer_x = match (self.kind, &self.observer) {
            (ControllerKind::Smc, Some(_)) => {
                return Err(invalid(
                    "controller.observer",
                    "only used with kind = \"smc-dob\" or \"robust-smc-dob\"; remove the section or change controller.kind",
                ));
            }
            (ControllerKind::Smc, None) => None,
            (ControllerKind::SmcDob | ControllerKind::RobustSmcDob, None) => {
                return Err(invalid(
                    "controller.observer",
                    format!(
                        "required with kind = \"{}\": give x = [4 numbers] (X of eqs. 12-13)",
                        self.kind.as_str()
                    ),
                ));
            }
            (ControllerKind::SmcDob | ControllerKind::RobustSmcDob, Some(obs)) => {
                Some(obs.check(labels)?)
            }
        };
        let robust = self.kind == ControllerKind::RobustSmcDob;
        let reaching_gain = if robust {
            let k = self.reaching_gain.as_ref().ok_or_else(|| {
                invalid(
                    "controller.reaching_gain",
                    "required with kind = \"robust-smc-dob\": give the diagonal of K, one entry per joint",
                )
            })?;
            Some(check_vector(
                labels,
                "controller.reaching_gain",
                k,
                Range::left_open(0.0, 1e6, "N m s/rad"),
            )?)
        } else {
            for (present, field) in [
                (self.reaching_gain.is_some(), "controller.reaching_gain"),
                (self.reference.is_some(), "controller.reference"),
            ] {
                if present {
                    return Err(invalid(
                        field,
                        "only used with kind = \"robust-smc-dob\"; remove it or change controller.kind",
                    ));
                }
            }
            None
        };
        let shaping = if robust {
            Some(
                self.reference
                    .as_ref()
                    .map_or(Ok(ReferenceShaping::DEFAULT), |r| r.check(labels))?,
            )
        } else {
            None
        };
        Ok(ControllerSettings {
            kind: self.kind,
            gains: SmcGains {
                lambda,
                switching_gain,
                switching,
            },
            observer_x,
            torque_limit,
            reaching_gain,
            shaping,
        })
    }
}

impl ReferenceFile {
    fn check(&self, labels: &Labels) -> Result<ReferenceShaping, ScenarioError> {
        let d = ReferenceShaping::DEFAULT;
        let field = |name: &str, value: Option<f64>, default: f64, range: Range| {
            value.map_or(Ok(default), |v| {
                check(labels, &format!("controller.reference.{name}"), v, range)
            })
        };
        Ok(ReferenceShaping {
            max_accel_rad_s2: field(
                "max_accel_rad_s2",
                self.max_accel_rad_s2,
                d.max_accel_rad_s2,
                Range::left_open(0.0, 1e4, "rad/s^2"),
            )?,
            min_transition_s: field(
                "min_transition_s",
                self.min_transition_s,
                d.min_transition_s,
                Range::left_open(0.0, rt_core::smooth_reference::MAX_TRANSITION_S, "s"),
            )?,
            jump_tolerance_rad: field(
                "jump_tolerance_rad",
                self.jump_tolerance_rad,
                d.jump_tolerance_rad,
                Range::left_open(0.0, 1.0, "rad"),
            )?,
            jump_tolerance_rad_s: field(
                "jump_tolerance_rad_s",
                self.jump_tolerance_rad_s,
                d.jump_tolerance_rad_s,
                Range::left_open(0.0, 100.0, "rad/s"),
            )?,
        })
    }
}

impl ObserverFile {
    fn check(&self, labels: &Labels) -> Result<Matrix<JOINTS>, ScenarioError> {
        let field = "controller.observer.x";
        if self.x.len() != JOINTS * JOINTS {
            return Err(invalid(
                field,
                format!(
                    "has {} entries: exactly {} are needed (X is {JOINTS}x{JOINTS}, see x_layout)",
                    self.x.len(),
                    JOINTS * JOINTS
                ),
            ));
        }
        for (i, &v) in self.x.iter().enumerate() {
            check(
                labels,
                &format!("{field}[{i}]"),
                v,
                Range::closed(-1e6, 1e6, ""),
            )?;
        }
        let x = match self.x_layout {
            XLayout::RowMajor => Matrix::<JOINTS>::from_row_slice(&self.x),
            XLayout::ColumnMajor => Matrix::<JOINTS>::from_column_slice(&self.x),
        };
        match x.try_inverse() {
            Some(inv) if inv.iter().all(|v| v.is_finite()) => Ok(x),
            _ => Err(invalid(
                field,
                format!(
                    "{:?} is singular (det = {}): X must be invertible (eqs. 12-13)",
                    self.x,
                    x.determinant()
                ),
            )),
        }
    }
}

impl DelayFile {
    fn check(&self, labels: &Labels) -> Result<(DelayProfile, String), ScenarioError> {
        let range = Range::closed(0.0, MAX_DELAY_S, "s");
        match self {
            Self::Constant { delay_s, .. } => {
                let delay_s = check(labels, "delay.delay_s", *delay_s, range)?;
                Ok((
                    DelayProfile::Constant {
                        delay_ns: seconds_to_ns(delay_s),
                    },
                    format!("const:{delay_s}s"),
                ))
            }
            Self::PaperPiecewise { .. } => {
                Ok((DelayProfile::PaperPiecewise, "paper-piecewise".into()))
            }
            Self::Steps { segments, .. } => {
                if segments.is_empty() || segments.len() > MAX_DELAY_SEGMENTS {
                    return Err(invalid(
                        "delay.segments",
                        format!(
                            "{} segments: allowed is 1 to {MAX_DELAY_SEGMENTS}",
                            segments.len()
                        ),
                    ));
                }
                let mut checked = Vec::with_capacity(segments.len());
                let mut previous = -1.0;
                for (i, s) in segments.iter().enumerate() {
                    let until_field = format!("delay.segments[{i}].until_s");
                    let until_s = check(
                        labels,
                        &until_field,
                        s.until_s,
                        Range::closed(0.0, 1e6, "s"),
                    )?;
                    if until_s <= previous {
                        return Err(ScenarioError::OutOfRange {
                            field: until_field,
                            value: until_s.to_string(),
                            allowed: format!("> {previous} s (segments in increasing until_s)"),
                        });
                    }
                    previous = until_s;
                    let delay_s = check(
                        labels,
                        &format!("delay.segments[{i}].delay_s"),
                        s.delay_s,
                        range,
                    )?;
                    checked.push(DelaySegment {
                        until_ns: seconds_to_ns(until_s),
                        delay_ns: seconds_to_ns(delay_s),
                    });
                }
                let profile = DelayProfile::steps(&checked)
                    .map_err(|e| invalid("delay.segments", e.to_string()))?;
                Ok((profile, format!("steps({})", segments.len())))
            }
        }
    }
}

impl TrajectoryFile {
    fn check(
        &self,
        labels: &Labels,
        q_m: Option<Vector<JOINTS>>,
        base_dir: Option<&Path>,
    ) -> Result<Trajectory<JOINTS>, ScenarioError> {
        match self {
            Self::Sine {
                amplitude_rad,
                omega_rad_s,
            } => Ok(Trajectory::Sine(SineTrajectory {
                offset_rad: q_m.unwrap_or_else(Vector::zeros),
                amplitude_rad: check_vector(
                    labels,
                    "master.trajectory.amplitude_rad",
                    amplitude_rad,
                    Range::closed(-10.0, 10.0, "rad"),
                )?,
                omega_rad_s: check(
                    labels,
                    "master.trajectory.omega_rad_s",
                    *omega_rad_s,
                    Range::closed(0.0, 1000.0, "rad/s"),
                )?,
            })),
            Self::Csv { file } => {
                let field = "master.trajectory.file";
                let path = match base_dir {
                    Some(dir) if Path::new(file).is_relative() => dir.join(file),
                    _ => PathBuf::from(file),
                };
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| invalid(field, format!("cannot read {}: {e}", path.display())))?;
                let table = TableTrajectory::<JOINTS>::from_csv(&text)
                    .map_err(|e| invalid(field, format!("{}: {e}", path.display())))?;
                let first = plant_sim::MasterTrajectory::sample(&table, table.time_span_s().0).q;
                if let Some(q_m) = q_m
                    && (q_m - first).amax() > 1e-9
                {
                    return Err(invalid(
                        "initial.q_m_rad",
                        format!(
                            "[{}, {}] differs from the first row of {} ([{}, {}]): remove it or make them equal",
                            q_m[0],
                            q_m[1],
                            path.display(),
                            first[0],
                            first[1]
                        ),
                    ));
                }
                Ok(Trajectory::Table(table))
            }
        }
    }
}

impl ArmFile {
    fn check(
        &self,
        labels: &Labels,
        section: &str,
        defaults: &TwoLinkArm,
    ) -> Result<TwoLinkArm, ScenarioError> {
        let mass = Range::left_open(0.0, 1000.0, "kg");
        let length = Range::left_open(0.0, 10.0, "m");
        let field = |name: &str, value: Option<f64>, default: f64, range: Range| {
            value.map_or(Ok(default), |v| {
                check(labels, &format!("{section}.{name}"), v, range)
            })
        };
        Ok(TwoLinkArm {
            m1_kg: field("m1_kg", self.m1_kg, defaults.m1_kg, mass)?,
            m2_kg: field("m2_kg", self.m2_kg, defaults.m2_kg, mass)?,
            l1_m: field("l1_m", self.l1_m, defaults.l1_m, length)?,
            l2_m: field("l2_m", self.l2_m, defaults.l2_m, length)?,
            g_mps2: field(
                "g_mps2",
                self.g_mps2,
                defaults.g_mps2,
                Range::closed(0.0, 100.0, "m/s^2"),
            )?,
        })
    }
}

impl DisturbanceFile {
    fn check(&self, labels: &Labels, path: &str) -> Result<DisturbanceTerm<JOINTS>, ScenarioError> {
        let torque = Range::closed(-1e4, 1e4, "N m");
        match self {
            Self::PaperEq46 => Ok(DisturbanceTerm::PaperEq46),
            Self::Sinusoid {
                amplitude_nm,
                frequency_hz,
                phase_rad,
            } => Ok(DisturbanceTerm::Sinusoid(Sinusoid {
                amplitude_nm: check_vector(
                    labels,
                    &format!("{path}.amplitude_nm"),
                    amplitude_nm,
                    torque,
                )?,
                frequency_hz: check(
                    labels,
                    &format!("{path}.frequency_hz"),
                    *frequency_hz,
                    Range::closed(0.0, 1e5, "Hz"),
                )?,
                phase_rad: check(
                    labels,
                    &format!("{path}.phase_rad"),
                    *phase_rad,
                    Range::closed(-1000.0, 1000.0, "rad"),
                )?,
            })),
            Self::Friction {
                viscous_nm_s_per_rad,
                coulomb_nm,
                velocity_scale_rad_s,
            } => {
                let nonneg = |name: &str, v: &Option<Vec<f64>>, unit| match v {
                    Some(v) => check_vector(
                        labels,
                        &format!("{path}.{name}"),
                        v,
                        Range::closed(0.0, 1e4, unit),
                    ),
                    None => Ok(Vector::zeros()),
                };
                Ok(DisturbanceTerm::Friction(Friction {
                    viscous_nm_s_per_rad: nonneg(
                        "viscous_nm_s_per_rad",
                        viscous_nm_s_per_rad,
                        "N m s/rad",
                    )?,
                    coulomb_nm: nonneg("coulomb_nm", coulomb_nm, "N m")?,
                    velocity_scale_rad_s: check(
                        labels,
                        &format!("{path}.velocity_scale_rad_s"),
                        *velocity_scale_rad_s,
                        Range::left_open(0.0, 100.0, "rad/s"),
                    )?,
                }))
            }
        }
    }
}

fn seconds_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
        let text = builtin_text("paper-sim-smc-dob").expect("built-in");
        assert!(
            text.contains(replace),
            "test setup: `{replace}` not in the file"
        );
        parse(
            &text.replacen(replace, by, 1),
            "test",
            None,
            &Overrides::default(),
        )
    }

    #[test]
    fn every_builtin_parses() {
        for name in builtin_names() {
            let s = load(name, &Overrides::default()).expect(name);
            assert_eq!(s.name, name);
            assert!(s.warnings.is_empty(), "{name}: {:?}", s.warnings);
        }
    }

    #[test]
    fn x_layout_selects_the_reading() {
        let row = with("x_layout = \"row-major\"", "x_layout = \"row-major\"").expect("valid");
        let col = with("x_layout = \"row-major\"", "x_layout = \"column-major\"").expect("valid");
        assert_eq!(row.controller.observer_x.expect("dob")[(1, 0)], -0.02);
        assert_eq!(col.controller.observer_x.expect("dob")[(0, 1)], -0.02);
    }

    #[test]
    fn range_errors_name_field_value_and_range() {
        let err = with("lambda = [150.0, 150.0]", "lambda = [150.0, -3.0]").unwrap_err();
        assert_eq!(
            err.to_string(),
            "controller.lambda[1] = -3 is out of range: allowed is (0, 10000] 1/s"
        );
        let err = with("rk4_substeps = 1", "rk4_substeps = 0").unwrap_err();
        assert!(err.to_string().starts_with("run.rk4_substeps = 0"), "{err}");
        let err = with("x = [0.02, 0.0, -0.02, 0.02]", "x = [1.0, 2.0, 2.0, 4.0]").unwrap_err();
        assert!(err.to_string().contains("singular"), "{err}");
    }

    #[test]
    fn unknown_keys_and_bad_kinds_are_located_toml_errors() {
        let err = with("rate_hz = 1000.0", "rate_hz = 1000.0\nrate_khz = 1.0").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("rate_khz") && msg.contains("line"), "{msg}");
        let err = with("kind = \"paper-eq46\"", "kind = \"paper-eq47\"").unwrap_err();
        assert!(err.to_string().contains("paper-eq47"), "{err}");
    }

    #[test]
    fn overrides_are_checked_and_labelled() {
        let text = builtin_text("paper-sim-smc-dob").expect("built-in");
        let o = Overrides {
            rate_hz: Some(10.0),
            ..Overrides::default()
        };
        let err = parse(text, "x", None, &o).unwrap_err().to_string();
        assert!(
            err.starts_with("run.rate_hz (from --rate-hz) = 10"),
            "{err}"
        );
        let o = Overrides {
            delay: Some(DelayOverride::PaperPiecewise),
            duration_s: Some(40.0),
            rate_hz: Some(4000.0),
            ..Overrides::default()
        };
        let s = parse(text, "x", None, &o).expect("valid");
        assert_eq!(s.delay, DelayProfile::PaperPiecewise);
        assert_eq!((s.run.period_ns, s.run.ticks), (250_000, 160_000));
    }

    #[test]
    fn safety_sections_default_and_are_range_checked() {
        let s = load("paper-sim-smc-dob", &Overrides::default()).expect("built-in");
        assert!(s.faults.is_none());
        assert_eq!(s.limits.tau_max_nm[0], f64::MAX);
        assert_eq!(s.safety.master_watchdog, MasterWatchdogConfig::DEFAULT);
        let extra = |section: &str| with("g_mps2 = 9.8\n", &format!("g_mps2 = 9.8\n{section}\n"));
        let err = extra("[limits]\nq_min_rad = [0.0, 0.0]\nq_max_rad = [1.0, -1.0]").unwrap_err();
        assert_eq!(
            err.to_string(),
            "limits.q_max_rad[1] = -1 is out of range: allowed is > limits.q_min_rad[1] = 0 rad"
        );
        let err = extra("[safety]\nhold_timeout_s = 0.0").unwrap_err();
        assert_eq!(
            err.to_string(),
            "safety.hold_timeout_s = 0 is out of range: allowed is (0, 10] s"
        );
        let err = extra("[faults]\nmaster_loss_rate = 1.5").unwrap_err();
        assert!(
            err.to_string().starts_with("faults.master_loss_rate = 1.5"),
            "{err}"
        );
        let err = extra("[faults]\nnan_master_ticks = [1, -2]").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("faults.nan_master_ticks[1] = -2"),
            "{err}"
        );
        let err =
            extra("[faults]\nmaster_stall = { start_s = 1.0, duration_s = 0.0 }").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("faults.master_stall.duration_s = 0"),
            "{err}"
        );
        let s = extra("[faults]\nnan_master_ticks = [5, 3, 5]\n[safety]\nplant_missed_periods = 7")
            .expect("valid");
        assert_eq!(s.faults.expect("faults").nan_master_ticks, vec![3, 5]);
        assert_eq!(s.safety.plant_missed_periods, 7);
    }

    #[test]
    fn true_arm_defaults_to_nominal_field_by_field() {
        let s = with("g_mps2 = 9.8\n", "g_mps2 = 9.8\n[arm.true]\nm2_kg = 6.0\n").expect("valid");
        assert_eq!(
            s.arm_true,
            TwoLinkArm {
                m2_kg: 6.0,
                ..TwoLinkArm::PAPER
            }
        );
    }

    fn robust_with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
        let text = builtin_text("robust-sim-tv").expect("built-in");
        assert!(
            text.contains(replace),
            "test setup: `{replace}` not in the file"
        );
        parse(
            &text.replacen(replace, by, 1),
            "test",
            None,
            &Overrides::default(),
        )
    }

    #[test]
    fn robust_fields_are_range_checked_and_only_allowed_where_used() {
        let ok = robust_with("", "").expect("valid");
        assert_eq!(ok.controller.kind, ControllerKind::RobustSmcDob);
        assert_eq!(
            ok.controller.reaching_gain,
            Some(Vector::<JOINTS>::new(300.0, 30.0))
        );
        assert_eq!(ok.controller.shaping, Some(ReferenceShaping::DEFAULT));
        // The schema above lists the defaults of [controller.reference]: they are these.
        let d = ReferenceShaping::DEFAULT;
        for (key, value) in [
            ("max_accel_rad_s2", d.max_accel_rad_s2),
            ("min_transition_s", d.min_transition_s),
            ("jump_tolerance_rad", d.jump_tolerance_rad),
            ("jump_tolerance_rad_s", d.jump_tolerance_rad_s),
        ] {
            let prefix = format!("//! {key} = ");
            let line = include_str!("scenario.rs")
                .lines()
                .find(|l| l.starts_with(&prefix))
                .unwrap_or_else(|| panic!("{key} is not in the schema"));
            let listed: f64 = line[prefix.len()..]
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("no number in `{line}`"));
            assert_eq!(listed, value, "{key}");
        }
        assert_eq!(ok.delay_change_settle_s, Some(0.5));
        let cases = [
            (
                "reaching_gain = [300.0, 30.0]",
                "reaching_gain = [300.0, 0.0]",
                "controller.reaching_gain[1] = 0 is out of range: allowed is (0, 1000000] N m s/rad",
            ),
            (
                "max_accel_rad_s2 = 4.5",
                "max_accel_rad_s2 = -1.0",
                "controller.reference.max_accel_rad_s2 = -1 is out of range: allowed is (0, 10000] rad/s^2",
            ),
            (
                "min_transition_s = 0.4",
                "min_transition_s = 20.0",
                "controller.reference.min_transition_s = 20 is out of range: allowed is (0, 10] s",
            ),
            (
                "delay_change_settle_s = 0.5",
                "delay_change_settle_s = -0.5",
                "metrics.delay_change_settle_s = -0.5 is out of range: allowed is [0, 10] s",
            ),
        ];
        for (replace, by, message) in cases {
            let err = robust_with(replace, by).unwrap_err().to_string();
            assert_eq!(err, message);
        }
        let missing = robust_with("reaching_gain = [300.0, 30.0]", "").unwrap_err();
        assert!(
            missing.to_string().contains("controller.reaching_gain"),
            "{missing}"
        );
        let bad_model = robust_with(
            "kind = \"paper-piecewise\"",
            "kind = \"paper-piecewise\"\nmodel = \"fifo\"",
        );
        assert!(bad_model.unwrap_err().to_string().contains("arrival"));
        let arrival = robust_with(
            "kind = \"paper-piecewise\"",
            "kind = \"paper-piecewise\"\nmodel = \"arrival\"",
        )
        .expect("valid");
        assert_eq!(arrival.delay_model, DelayModel::Arrival);
        assert_eq!(arrival.delay_label, "paper-piecewise,arrival");
        // The robust law's fields on a paper law are an error, not ignored.
        let on_paper = with(
            "switching = \"sign\"",
            "switching = \"sign\"\nreaching_gain = [1.0, 1.0]",
        );
        assert!(
            on_paper
                .unwrap_err()
                .to_string()
                .contains("only used with kind = \"robust-smc-dob\"")
        );
    }
}
