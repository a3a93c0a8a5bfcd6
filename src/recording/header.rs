//! The header a controller process writes: its scenario as given (text, origin and
//! overrides, which `scenario::parse` resolves again to the same scenario), the tick
//! grid and the build.

use super::format::{BuildId, Header, RecordedScenario};
use crate::scenario::{JOINTS, Overrides, Scenario, Source};

/// What identifies the run being recorded.
pub struct RunIdentity<'a, const N: usize = JOINTS, D = rt_core::TwoLinkArm> {
    /// `--scenario` as it was read: the text `scenario` was parsed from.
    pub source: &'a Source,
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
pub fn header_of<const N: usize, D>(run: &RunIdentity<'_, N, D>) -> Header {
    let o = run.overrides;
    let source = run.source;
    Header {
        format: "teleop-recording".into(),
        build: BuildId::current(),
        scenario: RecordedScenario {
            origin: source.origin.clone(),
            text: source.text.clone(),
            base_dir: source.base_dir.as_ref().map(|p| p.display().to_string()),
            rate_hz: o.rate_hz,
            duration_s: o.duration_s,
            delay: o.delay.map(|d| d.to_string()),
            safety_profile: run.scenario.safety.profile.name().into(),
        },
        t0_ns: run.t0_ns,
        period_ns: run.scenario.run.period_ns,
        ticks: run.ticks,
        instance: run.instance.into(),
    }
}
