//! What a run records per tick, and what it produced.

use rt_core::pipeline::{BlindStretch, FollowingErrorStop, SlavePipeline};
use rt_core::safety::FollowingErrorMonitor;
use rt_core::{Controller, Dynamics};
use serde::{Deserialize, Serialize};

use super::SimError;
use crate::scenario::JOINTS;
use crate::trace::{TraceRow, TraceWriter};

/// One tick as `teleop run` joins its processes' rows (and the timing replay records
/// it): the plant's state, applied torque, `d` and brake, the controller's reference,
/// estimate and mode.
#[derive(Clone, Copy, Debug)]
pub struct JoinedTick<const N: usize = JOINTS> {
    /// The true state's positions at `t_k`, rad.
    pub q_s: [f64; N],
    /// The reference the controller tracked, rad.
    pub q_ref: [f64; N],
    /// The torque applied on `[t_k, t_{k+1}]`, N m.
    pub tau: [f64; N],
    /// The lumped disturbance at `t_k`, N m.
    pub d: [f64; N],
    /// The observer's estimate, N m (NaN before the first).
    pub d_hat: [f64; N],
    /// The controller's mode code.
    pub mode: u8,
    /// Whether a fault's brake held the arm.
    pub brake: bool,
}

impl<const N: usize> JoinedTick<N> {
    /// Its trace row at `t_s`; `d_hat` only `with_observer`.
    pub fn write(&self, w: &mut TraceWriter, t_s: f64, with_observer: bool) -> std::io::Result<()> {
        let row = TraceRow {
            t_s,
            q_s: &self.q_s,
            q_ref: &self.q_ref,
            tau: &self.tau,
            d: &self.d,
            d_hat: with_observer.then_some(&self.d_hat[..]),
        };
        w.write_row_with_mode(&row, self.mode, self.brake)
    }
}

/// Per-tick signals kept for the metrics, one vector per joint.
#[derive(Clone, Debug)]
pub struct Record<const N: usize = JOINTS> {
    /// Tracking error `e = q_s - q_ref` (eq. 7) against the reference the controller
    /// tracked, rad.
    pub e_rad: [Vec<f64>; N],
    /// `q_s - q_m(view)`, rad, with `view` the delay model's: `t - T(t)` for the paper's
    /// (so this is the paper's `e_paper`), the newest delivered sample for the arrival
    /// model. Equal to `e_rad` for the paper's laws. Recorded only when the scenario asks
    /// for the transitions (`[metrics] delay_change_settle_s`); empty otherwise, and in
    /// `teleop run`'s joined record.
    pub e_target_rad: [Vec<f64>; N],
    /// Ticks at which `T(t)` changed, and the tick at which the master's first sample
    /// reached the slave (the master starting from rest); empty when not recorded.
    pub delay_changes: Vec<u64>,
    /// Applied torque, N m.
    pub tau_nm: [Vec<f64>; N],
    /// Lumped disturbance `d = M_o q'' + C_o q' + G_o - tau` with the true `q''`, N m.
    pub d_nm: [Vec<f64>; N],
    /// Observer estimate `d_hat`, N m (empty without an observer).
    pub d_hat_nm: [Vec<f64>; N],
    /// The pipeline's mode per tick ([`rt_core::pipeline::SlaveMode::code`]).
    pub mode: Vec<u8>,
    /// Whether the brake was requested, per tick.
    pub brake: Vec<bool>,
    /// The contact force `F_e` at the tip at `t_k`, task frame, N, per axis: recorded by
    /// `teleop sim` and its timing replay with a contact (`--contact wall|needle`); empty
    /// otherwise, and in `teleop run`'s joined record (`plant.csv` has it).
    pub f_e_n: [Vec<f64>; 2],
    /// The force sensor's reading of `F_e` at `t_k` (what goes to the master), N, per
    /// axis; recorded with `f_e_n`.
    pub f_meas_n: [Vec<f64>; 2],
}

impl<const N: usize> Default for Record<N> {
    fn default() -> Self {
        Self::with_capacity(0, false, false, false)
    }
}

impl<const N: usize> Record<N> {
    pub(crate) fn with_capacity(ticks: usize, observer: bool, target: bool, force: bool) -> Self {
        fn v<const M: usize>(n: usize) -> [Vec<f64>; M] {
            std::array::from_fn(|_| Vec::with_capacity(n))
        }
        Self {
            f_e_n: v(if force { ticks } else { 0 }),
            f_meas_n: v(if force { ticks } else { 0 }),
            e_rad: v(ticks),
            e_target_rad: v(if target { ticks } else { 0 }),
            delay_changes: Vec::new(),
            tau_nm: v(ticks),
            d_nm: v(ticks),
            d_hat_nm: v(if observer { ticks } else { 0 }),
            mode: Vec::with_capacity(ticks),
            brake: Vec::with_capacity(ticks),
        }
    }

    /// Appends a joined tick: `e = q_s - q_ref`, and `d_hat` only `with_observer`.
    pub fn push_joined(&mut self, t: &JoinedTick<N>, with_observer: bool) {
        for j in 0..N {
            self.e_rad[j].push(t.q_s[j] - t.q_ref[j]);
            self.tau_nm[j].push(t.tau[j]);
            self.d_nm[j].push(t.d[j]);
            if with_observer {
                self.d_hat_nm[j].push(t.d_hat[j]);
            }
        }
        self.mode.push(t.mode);
        self.brake.push(t.brake);
    }

    /// Ticks recorded.
    pub fn len(&self) -> usize {
        self.e_rad[0].len()
    }

    /// Whether no tick was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The peaks of `|F_e|` and of the sensor's `|F_meas|` over the run, N (0 when the
    /// forces were not recorded).
    pub fn peak_force_n(&self) -> (f64, f64) {
        let peak = |f: &[Vec<f64>; 2]| {
            f[0].iter()
                .zip(&f[1])
                .map(|(x, y)| x.hypot(*y))
                .fold(0.0, f64::max)
        };
        (peak(&self.f_e_n), peak(&self.f_meas_n))
    }
}

/// What a run produced.
#[derive(Debug)]
pub struct Run<const N: usize = JOINTS> {
    /// Every tick's signals.
    pub record: Record<N>,
    /// Steps in which the torque limit clamped.
    pub torque_limit_hits: u64,
    /// Steps the controller faulted on (zero torque).
    pub controller_faults: u64,
    /// The safety pipeline's counters.
    pub safety: SafetySummary,
    /// Why the run stopped early, if it did.
    pub failure: Option<SimError>,
}

/// Counts per reason (rejections), by name.
pub type ByReason = std::collections::BTreeMap<String, u64>;

/// `rejected.iter()` of a guard's counters, as names (only reasons that occurred).
pub fn by_reason(c: &rt_core::safety::RejectCounters) -> ByReason {
    c.iter()
        .filter(|(_, n)| *n > 0)
        .map(|(r, n)| (r.name().to_string(), n))
        .collect()
}

/// What the safety pipeline counted over a run: the `safety` object of `teleop sim`'s and
/// `teleop run`'s JSON, and (flattened) of the controller process's
/// ([`crate::process::report::SafetyRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafetySummary {
    /// Master samples accepted into the delay line.
    pub master_accepted: u64,
    /// Master samples rejected, total.
    pub master_rejected: u64,
    /// Master samples rejected, by reason (only reasons that occurred).
    pub master_rejected_by_reason: ByReason,
    /// Slave states rejected, total.
    pub states_rejected: u64,
    /// Ticks without a fresh slave state.
    pub states_missed: u64,
    /// Ticks the safe-stop law ran.
    pub safe_stop_ticks: u64,
    /// Ticks with the brake request (plant state lost).
    pub brake_ticks: u64,
    /// Published torques clamped by the limit.
    pub torque_clamped: u64,
    /// Published torques replaced (non-finite).
    pub torque_replaced: u64,
    /// How close the measured arm came to its following-error window, and the stop.
    pub following_error: FollowingErrorSummary,
    /// The blind ticks: how many, the longest stretch.
    pub blind: BlindSummary,
    /// The first tick that did not track (a safe stop, the brake request, the plant's
    /// brake), if any: the run failed there.
    pub first_stop: Option<StopSummary>,
}

/// When and how a run stopped tracking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopSummary {
    /// The tick time, s after tick 0.
    pub t_s: f64,
    /// The mode (`rt_core::pipeline::SlaveMode::name`: `safe_stop_master_lost`,
    /// `safe_stop_overruns`, `safe_stop_requested`, `safe_stop_following_error`,
    /// `plant_lost`, `plant_braked`).
    pub mode: String,
}

/// How close the run came to the following-error limit (the `following_error` object
/// of `safety`): per joint the largest measured `|e|`, when, and the window; and the
/// stop, if it happened.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowingErrorSummary {
    /// Per joint, the largest `|e| = |q_s - q_ref|` of a measured state, rad.
    pub max_rad: Vec<f64>,
    /// Per joint, when it was seen, s after tick 0.
    pub at_s: Vec<f64>,
    /// Per joint, the window (`[safety] following_error_rad`), rad.
    pub window_rad: Vec<f64>,
    /// How long `|e|` may stay beyond it (`[safety] following_error_s`), s.
    pub time_s: f64,
    /// The following-error stop, if it happened.
    pub stop: Option<FollowingErrorStopSummary>,
}

/// The following-error stop: which joint, how far, when, and what came before it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FollowingErrorStopSummary {
    /// The joint, 1-based (as the summaries name joints).
    pub joint: usize,
    /// Its `|e|` at the stop, rad.
    pub error_rad: f64,
    /// Its window, rad.
    pub window_rad: f64,
    /// The stop, s after tick 0.
    pub t_s: f64,
    /// The first measured tick beyond the window, s after tick 0.
    pub since_s: f64,
    /// The most recent blind stretch before it, if any.
    pub blind_before: Option<BlindStretchSummary>,
    /// The master watchdog's mode at the stop (`Live`, `Holding`, ...).
    pub master_mode: String,
}

/// A stretch of blind ticks (no fresh plant state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlindStretchSummary {
    /// The last fresh state's tick, s after tick 0.
    pub from_s: f64,
    /// The last blind tick, s after tick 0.
    pub to_s: f64,
    /// How long the controller did not see the arm, ms.
    pub length_ms: f64,
}

/// The blind ticks of a run (the `blind` object of `safety`): ticks commanded from the
/// model's prediction with no fresh plant state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BlindSummary {
    /// How many.
    pub ticks: u64,
    /// The longest stretch without a fresh state, ms (0 without one).
    pub longest_ms: f64,
}

impl FollowingErrorSummary {
    /// The monitor's maxima and window, and the stop, with times after `start_ns`.
    fn of<const N: usize>(
        m: &FollowingErrorMonitor<N>,
        stop: Option<FollowingErrorStop>,
        start_ns: i64,
    ) -> Self {
        let s = |t_ns: i64| (t_ns - start_ns) as f64 * 1e-9;
        let stretch = |b: BlindStretch| BlindStretchSummary {
            from_s: s(b.from_ns),
            to_s: s(b.to_ns),
            length_ms: b.length_ns() as f64 * 1e-6,
        };
        Self {
            max_rad: m.max_abs_rad().iter().copied().collect(),
            at_s: m.max_at_ns().iter().map(|&t| s(t).max(0.0)).collect(),
            window_rad: m.config().window_rad.iter().copied().collect(),
            time_s: m.config().time_ns as f64 * 1e-9,
            stop: stop.map(|f| FollowingErrorStopSummary {
                joint: f.trip.joint + 1,
                error_rad: f.trip.error_rad,
                window_rad: f.trip.window_rad,
                t_s: s(f.trip.t_ns),
                since_s: s(f.trip.since_ns),
                blind_before: f.blind_before.map(stretch),
                master_mode: format!("{:?}", f.master_mode),
            }),
        }
    }

    /// The largest `|e| / window` of any joint: how close the run came (1 is the window).
    pub fn worst_share(&self) -> f64 {
        self.max_rad
            .iter()
            .zip(&self.window_rad)
            .map(|(m, w)| m / w)
            .fold(0.0_f64, f64::max)
    }

    /// The stop in words, for the first lines of a summary: `following error on joint 2:
    /// |e| 0.0312 rad beyond its 0.0200 rad window since 6.0410 s, safe stop at 6.0460 s
    /// (master Live; before it: plant state blind for 100.0 ms, 5.9400-6.0400 s)`.
    pub fn describe_stop(&self) -> Option<String> {
        let f = self.stop.as_ref()?;
        let before = match &f.blind_before {
            Some(b) => format!(
                "plant state blind for {:.1} ms, {:.4}-{:.4} s",
                b.length_ms, b.from_s, b.to_s
            ),
            None => "no blind tick".to_string(),
        };
        Some(format!(
            "following error on joint {}: |e| {:.4} rad beyond its {:.4} rad window since \
             {:.4} s, safe stop at {:.4} s (master {}; before it: {before})",
            f.joint, f.error_rad, f.window_rad, f.since_s, f.t_s, f.master_mode
        ))
    }
}

impl SafetySummary {
    /// What failed the run, in words, first cause first: the following-error stop with
    /// what came before it, else the first stop; empty when it tracked throughout.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(fe) = self.following_error.describe_stop() {
            out.push(fe);
        }
        if let Some(s) = &self.first_stop
            && self.following_error.stop.is_none()
        {
            let what = match s.mode.as_str() {
                "plant_lost" => "plant state lost: brake requested".to_string(),
                "plant_braked" => "the plant's brake engaged".to_string(),
                m => m.replace('_', " "),
            };
            out.push(format!("{what} at {:.4} s", s.t_s));
        }
        out
    }

    /// The pipeline's counters, its following error and its blind ticks.
    pub(crate) fn of<C: Controller<N>, D: Dynamics<N>, const N: usize, const CAP: usize>(
        p: &SlavePipeline<C, D, N, CAP>,
    ) -> Self {
        let c = &p.counters();
        let blind = p.blind();
        Self {
            following_error: FollowingErrorSummary::of(
                p.following_error(),
                p.following_error_stop(),
                p.start_ns(),
            ),
            blind: BlindSummary {
                ticks: c.states_predicted,
                longest_ms: blind.longest_ns as f64 * 1e-6,
            },
            first_stop: p.first_stop().map(|(t_ns, mode)| StopSummary {
                t_s: (t_ns - p.start_ns()) as f64 * 1e-9,
                mode: mode.name().to_string(),
            }),
            master_accepted: c.master_accepted,
            master_rejected: c.master_rejected.total(),
            master_rejected_by_reason: by_reason(&c.master_rejected),
            states_rejected: c.states_rejected.total(),
            states_missed: c.states_missed,
            safe_stop_ticks: c.safe_stop_ticks,
            brake_ticks: c.brake_ticks,
            torque_clamped: c.torque_clamped,
            torque_replaced: c.torque_replaced,
        }
    }
}
