//! The raw file, as serde reads it: one struct per section, unknown keys rejected
//! (`deny_unknown_fields`). Nothing here is checked yet; the sections' `check` methods do
//! that. `docs/scenario.md` documents every field.

use serde::Deserialize;

use super::{ControllerKind, defaults};

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    pub(super) name: Option<String>,
    pub(super) description: Option<String>,
    #[serde(default)]
    pub(super) run: RunFile,
    pub(super) controller: ControllerFile,
    pub(super) delay: DelayFile,
    #[serde(default)]
    pub(super) master: MasterFile,
    #[serde(default)]
    pub(super) initial: InitialFile,
    #[serde(default)]
    pub(super) arm: ArmsFile,
    #[serde(default)]
    pub(super) disturbance: Vec<DisturbanceFile>,
    #[serde(default)]
    pub(super) limits: LimitsFile,
    #[serde(default)]
    pub(super) safety: SafetyFile,
    pub(super) faults: Option<FaultsFile>,
    #[serde(default)]
    pub(super) metrics: MetricsFile,
}

/// `[metrics]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MetricsFile {
    pub(super) delay_change_settle_s: Option<f64>,
}

/// `[controller.reference]` (robust SMC-DOB).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ReferenceFile {
    pub(super) max_accel_rad_s2: Option<f64>,
    pub(super) min_transition_s: Option<f64>,
    pub(super) jump_tolerance_rad: Option<f64>,
    pub(super) jump_tolerance_rad_s: Option<f64>,
}

/// `delay.model`: the paper's `q_m(t - T(t))` or a FIFO network's arrivals.
#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum DelayModelKind {
    #[default]
    Paper,
    Arrival,
}

/// `[limits]`; absent fields are unchecked.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LimitsFile {
    pub(super) q_min_rad: Option<Vec<f64>>,
    pub(super) q_max_rad: Option<Vec<f64>>,
    pub(super) qd_max_rad_s: Option<Vec<f64>>,
    pub(super) qdd_max_rad_s2: Option<Vec<f64>>,
    pub(super) torque_nm: Option<Vec<f64>>,
    pub(super) force_n: Option<f64>,
}

/// `[safety]`; absent fields take the defaults or the profile's thresholds.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SafetyFile {
    pub(super) profile: Option<String>,
    pub(super) peer_stale_periods: Option<i64>,
    pub(super) escalation_periods: Option<i64>,
    pub(super) hold_timeout_s: Option<f64>,
    pub(super) stop_timeout_s: Option<f64>,
    pub(super) ramp_s: Option<f64>,
    pub(super) blend_s: Option<f64>,
    pub(super) blend_speed_rad_s: Option<f64>,
    pub(super) blend_accel_rad_s2: Option<f64>,
    pub(super) plant_missed_periods: Option<i64>,
    pub(super) future_tolerance_s: Option<f64>,
    pub(super) safe_stop_kp_nm_per_rad: Option<Vec<f64>>,
    pub(super) safe_stop_kd_nm_s_per_rad: Option<Vec<f64>>,
    pub(super) brake_after_periods: Option<i64>,
    pub(super) brake_damping_nm_s_per_rad: Option<Vec<f64>>,
    pub(super) following_error_rad: Option<Vec<f64>>,
    pub(super) following_error_s: Option<f64>,
    pub(super) drive_damping_after_periods: Option<i64>,
    pub(super) drive_damping_nm_s_per_rad: Option<Vec<f64>>,
}

/// `[faults]`: `teleop sim` injects them all, the master and plant processes their own
/// streams' (docs/scenario.md).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FaultsFile {
    pub(super) master_stall: Option<WindowFile>,
    #[serde(default)]
    pub(super) nan_master_ticks: Vec<i64>,
    #[serde(default)]
    pub(super) out_of_range_master_ticks: Vec<i64>,
    pub(super) delay_spike: Option<SpikeFile>,
    pub(super) master_loss_rate: Option<f64>,
    pub(super) seed: Option<i64>,
    pub(super) plant_state_stall: Option<WindowFile>,
}

/// A fault window: `{ start_s, duration_s }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WindowFile {
    pub(super) start_s: f64,
    pub(super) duration_s: f64,
}

/// A delay spike: a window and the delay of what is sent in it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SpikeFile {
    pub(super) start_s: f64,
    pub(super) duration_s: f64,
    pub(super) delay_s: f64,
}

/// `[run]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunFile {
    #[serde(default = "default_rate_hz")]
    pub(super) rate_hz: f64,
    #[serde(default = "default_duration_s")]
    pub(super) duration_s: f64,
    #[serde(default = "default_substeps")]
    pub(super) rk4_substeps: i64,
    #[serde(default = "default_window_start_s")]
    pub(super) metrics_window_start_s: f64,
}

fn default_rate_hz() -> f64 {
    defaults::RATE_HZ
}
fn default_duration_s() -> f64 {
    defaults::DURATION_S
}
fn default_substeps() -> i64 {
    defaults::RK4_SUBSTEPS
}
fn default_window_start_s() -> f64 {
    defaults::METRICS_WINDOW_START_S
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

/// `[controller]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ControllerFile {
    pub(super) kind: ControllerKind,
    pub(super) lambda: Vec<f64>,
    pub(super) switching_gain: SwitchingGainFile,
    #[serde(default)]
    pub(super) switching: SwitchingKind,
    pub(super) boundary: Option<f64>,
    pub(super) torque_limit_nm: Option<Vec<f64>>,
    pub(super) observer: Option<ObserverFile>,
    pub(super) reaching_gain: Option<Vec<f64>>,
    pub(super) reference: Option<ReferenceFile>,
}

/// `controller.switching_gain`: one gain for every joint, or one per joint.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum SwitchingGainFile {
    Scalar(f64),
    PerJoint(Vec<f64>),
}

/// `controller.switching`.
#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum SwitchingKind {
    #[default]
    Sign,
    Saturation,
    Tanh,
}

/// `[controller.observer]`: `x` or `x_inverse_inertia_s`, one of the two.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObserverFile {
    pub(super) x: Option<Vec<f64>>,
    /// `X = c M_o(q_s(0))^-1` with `c` this many seconds.
    pub(super) x_inverse_inertia_s: Option<f64>,
    #[serde(default)]
    pub(super) x_layout: XLayout,
}

/// `controller.observer.x_layout`: how the four numbers fill X.
#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum XLayout {
    #[default]
    RowMajor,
    ColumnMajor,
}

/// `[delay]`, by `kind`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub(super) enum DelayFile {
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
    /// No emulated delay: the controller uses the master's samples as they arrive, and
    /// the delay they had is measured from their stamps.
    Network {},
}

impl DelayFile {
    /// The `model` key, whatever the kind.
    pub(super) fn model(&self) -> DelayModelKind {
        match self {
            Self::Constant { model, .. }
            | Self::PaperPiecewise { model }
            | Self::Steps { model, .. } => *model,
            Self::Network {} => DelayModelKind::Paper,
        }
    }
}

/// One segment of `delay.segments`: the delay until `until_s`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SegmentFile {
    pub(super) until_s: f64,
    pub(super) delay_s: f64,
}

/// `[master]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MasterFile {
    /// Absent: [`TrajectoryFile::paper`] for the arm's joint count.
    pub(super) trajectory: Option<TrajectoryFile>,
}

/// `[master.trajectory]`, by `kind`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub(super) enum TrajectoryFile {
    Sine {
        amplitude_rad: Vec<f64>,
        omega_rad_s: f64,
    },
    Csv {
        file: String,
    },
}

impl TrajectoryFile {
    /// The default motion of a `joints`-joint master: the paper's sine on every joint.
    pub(super) fn paper(joints: usize) -> Self {
        Self::Sine {
            amplitude_rad: vec![defaults::MASTER_AMPLITUDE_RAD; joints],
            omega_rad_s: defaults::MASTER_OMEGA_RAD_S,
        }
    }
}

/// `[initial]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InitialFile {
    pub(super) q_s_rad: Option<Vec<f64>>,
    pub(super) qd_s_rad_s: Option<Vec<f64>>,
    pub(super) q_m_rad: Option<Vec<f64>>,
}

/// `[arm]`: a URDF arm (`builtin` or `urdf`, with its chain's ends, gravity and the true
/// arm's mass scale), or the paper's two-link arm (`[arm.nominal]` and `[arm.true]`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ArmsFile {
    pub(super) builtin: Option<String>,
    pub(super) urdf: Option<String>,
    pub(super) base_link: Option<String>,
    pub(super) tip_link: Option<String>,
    pub(super) gravity_mps2: Option<Vec<f64>>,
    pub(super) true_mass_scale: Option<f64>,
    pub(super) nominal: Option<ArmFile>,
    #[serde(rename = "true")]
    pub(super) true_arm: Option<ArmFile>,
}

/// `[arm.nominal]` or `[arm.true]`; absent fields take the defaults.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ArmFile {
    pub(super) m1_kg: Option<f64>,
    pub(super) m2_kg: Option<f64>,
    pub(super) l1_m: Option<f64>,
    pub(super) l2_m: Option<f64>,
    pub(super) g_mps2: Option<f64>,
}

/// One `[[disturbance]]` term, by `kind`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub(super) enum DisturbanceFile {
    PaperEq46,
    Sinusoid {
        amplitude_nm: Vec<f64>,
        frequency_hz: f64,
        #[serde(default = "default_phase")]
        phase_rad: f64,
    },
    Friction {
        viscous_nm_s_per_rad: Option<Vec<f64>>,
        coulomb_nm: Option<Vec<f64>>,
        #[serde(default = "default_velocity_scale")]
        velocity_scale_rad_s: f64,
    },
}

fn default_phase() -> f64 {
    defaults::SINUSOID_PHASE_RAD
}

fn default_velocity_scale() -> f64 {
    defaults::FRICTION_VELOCITY_SCALE_RAD_S
}
