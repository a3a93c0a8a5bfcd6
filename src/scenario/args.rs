//! The command-line face of [`Overrides`]: the scenario a command runs
//! (`--scenario`, `--duration`, `--rate-hz`, `--delay`) and the safety flags
//! (`--stale-periods`, `--safety-profile`), the argument groups `teleop sim`, `teleop run`
//! and its three processes flatten.

use std::ffi::OsString;

use super::{DEFAULT_SCENARIO, DelayOverride, Overrides, ProfileChoice, Scenario};

/// The scenario a command runs and its `[run]` and `[delay]` overrides: `--scenario`,
/// `--duration`, `--rate-hz` and `--delay`, flattened into `teleop sim`, `teleop run` and
/// its three processes. The help texts here are `teleop run`'s; a command that words a
/// flag otherwise (`teleop sim`, the processes) sets its text with `mut_arg`.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// Built-in scenario name, or path to a scenario TOML file.
    #[arg(id = "scenario", long = "scenario", value_name = "NAME|FILE.toml",
          default_value = DEFAULT_SCENARIO)]
    pub name: String,
    /// Duration, s [default: the scenario's run.duration_s].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Control rate, Hz (whole number) [default: the scenario's run.rate_hz].
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// One-way delay T_m = T_s: `const:SECONDS` or `paper-piecewise` (emulated), or
    /// `network` (none emulated: the link's own, measured) [default: the scenario's
    /// `[delay]`].
    #[arg(long, value_name = "const:SECONDS|paper-piecewise|network")]
    pub delay: Option<DelayOverride>,
}

impl ScenarioArgs {
    /// `base` with the overrides these arguments give.
    pub fn overrides(&self, base: Overrides) -> Overrides {
        Overrides {
            rate_hz: self.rate_hz,
            duration_s: self.duration,
            delay: self.delay,
            ..base
        }
    }

    /// The same arguments as a command line (for a child process).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut v: Vec<OsString> = vec!["--scenario".into(), self.name.clone().into()];
        if let Some(d) = self.duration {
            v.extend(["--duration".into(), d.to_string().into()]);
        }
        if let Some(r) = self.rate_hz {
            v.extend(["--rate-hz".into(), r.to_string().into()]);
        }
        if let Some(d) = self.delay {
            v.extend(["--delay".into(), d.to_string().into()]);
        }
        v
    }
}

/// The safety flags `teleop run` passes on to its three processes: `--stale-periods` and
/// `--safety-profile`. The help texts here are `teleop run`'s; the processes word
/// `--safety-profile` with `mut_arg`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SafetyArgs {
    /// Missed samples in a row after which a peer counts as dead or stalled
    /// [default: the scenario's `[safety] peer_stale_periods`, from its safety profile].
    #[arg(long, value_name = "N")]
    pub stale_periods: Option<u64>,
    /// Safety profile: `rt` (thresholds of a few periods, for a PREEMPT_RT controller
    /// PC), `non-rt` (sized from the stalls of a normal kernel or VM, each at most 300
    /// ms) or `auto` (rt on a PREEMPT_RT kernel) [default: the scenario's `[safety]
    /// profile`, else auto]. The first line of the run names it and its thresholds.
    #[arg(long, value_enum, value_name = "PROFILE")]
    pub safety_profile: Option<ProfileChoice>,
}

impl SafetyArgs {
    /// The overrides these arguments give: `--safety-profile`, with `auto` resolved by
    /// this host's kernel.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            safety_profile: self.safety_profile,
            ..Overrides::default()
        }
    }

    /// `--stale-periods`, else the scenario's `[safety] peer_stale_periods`.
    pub fn stale_periods<const N: usize, D>(&self, sc: &Scenario<N, D>) -> u64 {
        self.stale_periods
            .unwrap_or(u64::from(sc.safety.peer_stale_periods))
    }

    /// The same arguments as a command line (for a child process).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut v: Vec<OsString> = Vec::new();
        if let Some(n) = self.stale_periods {
            v.extend(["--stale-periods".into(), n.to_string().into()]);
        }
        if let Some(p) = self.safety_profile {
            v.extend(["--safety-profile".into(), p.name().into()]);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use clap::{Parser, ValueEnum};

    use super::*;

    #[derive(Debug, Parser)]
    struct Both {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        safety: SafetyArgs,
    }

    fn parse(args: impl IntoIterator<Item = OsString>) -> Both {
        let argv = std::iter::once(OsString::from("teleop")).chain(args);
        Both::try_parse_from(argv).expect("parses")
    }

    #[test]
    fn what_to_args_writes_parses_back_to_the_same_arguments() {
        let given = [
            "--scenario=s.toml",
            "--duration=2.5",
            "--rate-hz=4000",
            "--delay=const:0.25",
            "--stale-periods=7",
            "--safety-profile=non-rt",
        ];
        for n in 0..=given.len() {
            let a = parse(given[..n].iter().map(OsString::from));
            let b = parse(a.scenario.to_args().into_iter().chain(a.safety.to_args()));
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{:?}", &given[..n]);
        }
    }

    #[test]
    fn a_profile_choice_s_name_is_its_flag_value() {
        for &p in ProfileChoice::value_variants() {
            let value = p.to_possible_value().expect("not skipped");
            assert_eq!(p.name(), value.get_name());
            assert_eq!(p.name().parse::<ProfileChoice>(), Ok(p));
        }
    }
}
