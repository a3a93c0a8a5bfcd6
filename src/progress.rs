//! A progress line for long runs: a bar, simulated/total seconds, elapsed and remaining
//! wall-clock time, and the deadline-miss count (live where the caller has it: `teleop
//! latency`; `teleop run` shows its children's typed count once they are done), redrawn
//! in place on stderr.
//!
//! It draws only when stderr is a terminal and `CI` is not set, so pipes, log files and CI
//! stay clean. [`Progress::update`] is cheap (it redraws at most every 100 ms) and is meant
//! for a non-real-time thread polling at about 10 Hz; never call it from the RT loop.
//!
//! ```
//! use teleop::progress::Progress;
//!
//! let mut p = Progress::new("sim exp3", 40.0);
//! for k in 0..=4 {
//!     p.update(k as f64 * 10.0, 0);
//! }
//! p.finish();
//! ```
use std::ffi::OsStr;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Minimum time between two redraws.
const REDRAW_EVERY: Duration = Duration::from_millis(100);
/// Bar width in characters.
const BAR: usize = 24;

/// Whether a progress line should be drawn: only on a terminal, and never in CI.
///
/// ```
/// use teleop::progress::should_draw;
/// assert!(should_draw(true, None));
/// assert!(!should_draw(false, None));
/// assert!(!should_draw(true, Some("true".as_ref())));
/// ```
pub fn should_draw(stderr_is_terminal: bool, ci: Option<&OsStr>) -> bool {
    stderr_is_terminal && ci.is_none_or(|v| v.is_empty())
}

/// Progress of one run, in simulated (or run) seconds.
#[derive(Debug)]
pub struct Progress {
    label: String,
    total_s: f64,
    visible: bool,
    started: Instant,
    last_draw: Option<Instant>,
    /// Last reported (elapsed_s, misses).
    last: (f64, u64),
    finished: bool,
}

impl Progress {
    /// A reporter that draws when [`should_draw`] says so for this process's stderr.
    pub fn new(label: &str, total_s: f64) -> Self {
        let visible = should_draw(
            std::io::stderr().is_terminal(),
            std::env::var_os("CI").as_deref(),
        );
        Self::with_visibility(label, total_s, visible)
    }

    /// A reporter that never draws (for `--quiet` and tests).
    pub fn hidden(label: &str, total_s: f64) -> Self {
        Self::with_visibility(label, total_s, false)
    }

    fn with_visibility(label: &str, total_s: f64, visible: bool) -> Self {
        Progress {
            label: label.to_string(),
            total_s,
            visible,
            started: Instant::now(),
            last_draw: None,
            last: (0.0, 0),
            finished: false,
        }
    }

    /// Whether this reporter writes anything.
    pub fn is_visible(&self) -> bool {
        self.visible
    }

    /// Reports that `elapsed_s` of `total_s` are done with `misses` deadline misses so far.
    pub fn update(&mut self, elapsed_s: f64, misses: u64) {
        if !self.visible || self.finished {
            return;
        }
        self.last = (elapsed_s, misses);
        let now = Instant::now();
        if self
            .last_draw
            .is_some_and(|t| now.duration_since(t) < REDRAW_EVERY)
        {
            return;
        }
        self.last_draw = Some(now);
        self.draw(elapsed_s, misses, "");
    }

    /// Redraws the last reported state (even if a throttled update was not shown) and ends
    /// the line. Idempotent; also done on drop.
    pub fn finish(&mut self) {
        if self.visible && !self.finished {
            let (elapsed_s, misses) = self.last;
            self.draw(elapsed_s, misses, "\n");
        }
        self.finished = true;
    }

    fn draw(&self, elapsed_s: f64, misses: u64, end: &str) {
        let line = render_line(
            &self.label,
            elapsed_s,
            self.total_s,
            self.started.elapsed(),
            misses,
        );
        let mut err = std::io::stderr().lock();
        // \r back to column 0, ESC[K clears what a longer previous line left behind.
        let _ = write!(err, "\r{line}\x1b[K{end}");
        let _ = err.flush();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

/// The progress line, e.g.
/// `sim exp3 [######------------------]  10.0/40.0 s   25%  elapsed 0:02  left 0:06  misses 0`.
///
/// ```
/// use std::time::Duration;
/// let l = teleop::progress::render_line("sim", 10.0, 40.0, Duration::from_secs(2), 3);
/// assert_eq!(l, "sim [######------------------]  10.0/40.0 s   25%  elapsed 0:02  left 0:06  misses 3");
/// ```
pub fn render_line(
    label: &str,
    elapsed_s: f64,
    total_s: f64,
    wall: Duration,
    misses: u64,
) -> String {
    let fraction = if total_s > 0.0 {
        (elapsed_s / total_s).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let filled = (fraction * BAR as f64).round() as usize;
    let bar: String = "#".repeat(filled) + &"-".repeat(BAR - filled);
    let left = if fraction > 0.0 {
        clock(wall.as_secs_f64() * (1.0 - fraction) / fraction)
    } else {
        "?".into()
    };
    format!(
        "{label} [{bar}] {elapsed_s:5.1}/{total_s:.1} s {:>4.0}%  elapsed {}  left {left}  misses {misses}",
        fraction * 100.0,
        clock(wall.as_secs_f64()),
    )
}

/// `m:ss` (or `h:mm:ss`).
fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}
