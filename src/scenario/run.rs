//! `[run]`: rate, duration, integration and the metrics window.

use super::check::{Labels, check, out_of_range};
use super::schema::RunFile;
use super::{MAX_TICKS, ScenarioError, ranges};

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

impl RunFile {
    /// Rate, duration (in ticks, at most [`MAX_TICKS`]), sub-steps and metrics window.
    pub(super) fn check(
        &self,
        labels: &Labels,
        warnings: &mut Vec<String>,
    ) -> Result<RunSettings, ScenarioError> {
        let rate_hz = check(labels, "run.rate_hz", self.rate_hz, ranges::RATE_HZ)?;
        let duration_s = check(
            labels,
            "run.duration_s",
            self.duration_s,
            ranges::DURATION_S,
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
            ranges::RK4_SUBSTEPS,
        )? as u32;
        let mut window_start_s = check(
            labels,
            "run.metrics_window_start_s",
            self.metrics_window_start_s,
            ranges::METRICS_WINDOW_START_S,
        )?;
        if window_start_s >= duration_s {
            if !labels.has("run.duration_s") {
                return Err(out_of_range(
                    "run.metrics_window_start_s".to_string(),
                    window_start_s,
                    format!("[0, {duration_s}) s (before the end of the run)"),
                ));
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
