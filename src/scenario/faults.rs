//! `[faults]`: deterministic fault injection for `teleop sim`.

use super::check::{Labels, check, check_or, out_of_range, seconds_to_ns, too_many};
use super::ranges::{MAX_FAULT_SEED, MAX_FAULT_TICKS};
use super::schema::{FaultsFile, WindowFile};
use super::{MAX_TICKS, ScenarioError, defaults, ranges};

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

/// The `[faults]` section: what the simulator injects, and in `teleop run` the master
/// process (the master-stream items) and the plant process (`plant_state_stall`).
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
    /// No slave state reaches the controller in this window (a sensor dropout: the arm
    /// moves on).
    pub plant_state_stall: Option<Window>,
}

/// The position an out-of-range fault puts on joint 1, rad.
pub const OUT_OF_RANGE_Q_RAD: f64 = 1e6;

/// `field = { start_s, duration_s }` as a window of ns (at least 1 ns long).
fn window(
    labels: &Labels,
    field: &str,
    start_s: f64,
    duration_s: f64,
) -> Result<Window, ScenarioError> {
    let start_s = check(
        labels,
        &format!("{field}.start_s"),
        start_s,
        ranges::FAULT_WINDOW_START,
    )?;
    let duration_s = check(
        labels,
        &format!("{field}.duration_s"),
        duration_s,
        ranges::FAULT_WINDOW_DURATION,
    )?;
    Ok(Window {
        start_ns: seconds_to_ns(start_s),
        duration_ns: seconds_to_ns(duration_s).max(1),
    })
}

/// An optional `{ start_s, duration_s }` table.
fn window_field(
    labels: &Labels,
    field: &str,
    w: Option<&WindowFile>,
) -> Result<Option<Window>, ScenarioError> {
    w.map(|w| window(labels, field, w.start_s, w.duration_s))
        .transpose()
}

/// A list of tick indices, sorted and without repeats.
fn ticks_field(labels: &Labels, field: &str, ticks: &[i64]) -> Result<Vec<u64>, ScenarioError> {
    if ticks.len() > MAX_FAULT_TICKS {
        return Err(too_many(field, "ticks", ticks.len(), MAX_FAULT_TICKS));
    }
    let mut out = Vec::with_capacity(ticks.len());
    for (i, &t) in ticks.iter().enumerate() {
        if !(0..=MAX_TICKS as i64).contains(&t) {
            return Err(out_of_range(
                labels.name(&format!("{field}[{i}]")),
                t,
                format!("[0, {MAX_TICKS}] (a tick index)"),
            ));
        }
        out.push(t as u64);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

impl FaultsFile {
    /// The faults to inject.
    pub(super) fn check(&self, labels: &Labels) -> Result<FaultSettings, ScenarioError> {
        let master_stall = window_field(labels, "faults.master_stall", self.master_stall.as_ref())?;
        let plant_state_stall = window_field(
            labels,
            "faults.plant_state_stall",
            self.plant_state_stall.as_ref(),
        )?;
        let delay_spike = match &self.delay_spike {
            Some(s) => {
                let w = window(labels, "faults.delay_spike", s.start_s, s.duration_s)?;
                let extra = check(
                    labels,
                    "faults.delay_spike.delay_s",
                    s.delay_s,
                    ranges::DELAY_SPIKE_S,
                )?;
                Some((w, seconds_to_ns(extra).max(1)))
            }
            None => None,
        };
        let master_loss_rate = check_or(
            labels,
            "faults.master_loss_rate",
            self.master_loss_rate,
            ranges::MASTER_LOSS_RATE,
            defaults::MASTER_LOSS_RATE,
        )?;
        let seed = match self.seed {
            Some(s) if (0..=MAX_FAULT_SEED).contains(&s) => s as u64,
            Some(s) => {
                return Err(out_of_range(
                    labels.name("faults.seed"),
                    s,
                    format!("[0, {MAX_FAULT_SEED}]"),
                ));
            }
            None => defaults::FAULT_SEED,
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
