//! The header a controller process writes: its scenario as given (text, origin and
//! overrides, which `scenario::parse` resolves again to the same scenario), the tick
//! grid and the build.

use std::path::Path;

use super::format::{BuildId, Header, RecordedScenario};
use crate::scenario::{JOINTS, Overrides, Scenario, builtin_text};

/// What identifies the run being recorded.
pub struct RunIdentity<'a, const N: usize = JOINTS, D = rt_core::TwoLinkArm> {
    /// `--scenario`: a built-in name or a TOML file.
    pub scenario_arg: &'a str,
    /// The command-line overrides the scenario was loaded with.
    pub overrides: &'a Overrides,
    /// The scenario as loaded (its safety profile is the resolved one).
    pub scenario: &'a Scenario<N, D>,
    /// CLOCK_MONOTONIC time of tick 0, ns.
    pub t0_ns: i64,
    /// Ticks planned.
    pub ticks: u64,
    /// The shared-memory instance.
    pub instance: &'a str,
}

/// The recording header of `run`.
pub fn header_of<const N: usize, D>(run: &RunIdentity<'_, N, D>) -> Result<Header, String> {
    let (origin, text, base_dir) = match builtin_text(run.scenario_arg) {
        Some(text) => (run.scenario_arg.to_string(), text.to_string(), None),
        None => {
            let path = Path::new(run.scenario_arg);
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let base = path.parent().map(|p| p.display().to_string());
            (path.display().to_string(), text, base)
        }
    };
    let o = run.overrides;
    Ok(Header {
        format: "teleop-recording".into(),
        build: BuildId::current(),
        scenario: RecordedScenario {
            origin,
            text,
            base_dir,
            rate_hz: o.rate_hz,
            duration_s: o.duration_s,
            delay: o.delay.map(|d| d.to_string()),
            safety_profile: run.scenario.safety.profile.name().into(),
        },
        t0_ns: run.t0_ns,
        period_ns: run.scenario.run.period_ns,
        ticks: run.ticks,
        instance: run.instance.into(),
    })
}
