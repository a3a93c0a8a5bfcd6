//! The command line: one subcommand per module.

use clap::{Parser, Subcommand};

/// Real-time SMC-DOB control for delayed bilateral surgical teleoperation.
#[derive(Debug, Parser)]
#[command(name = "teleop", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scenario in-process, lockstep and deterministic, as fast as possible.
    Sim(crate::sim::SimArgs),
    /// Measure the real-time executor's wake-up latency, cyclictest-style.
    Latency(crate::latency::LatencyArgs),
    /// Plot an existing trace CSV (the paper's Section IV figures).
    Plot(crate::plot::PlotArgs),
    /// Overlay the same quantity from several traces on one figure.
    Compare(crate::plot::CompareArgs),
    /// Run the deployed system: plant, controller and master processes over shared memory.
    Run(crate::run::RunArgs),
    /// The surgeon's console on its own host: the master and its zenoh gateway
    /// (`--connect ENDPOINT` or `--listen ENDPOINT`; docs/transport.md).
    #[cfg(feature = "zenoh")]
    Console(crate::remote::RemoteArgs),
    /// The patient side on its own host: the controller, the plant and their zenoh
    /// gateway; prints the run's verdict (docs/transport.md).
    #[cfg(feature = "zenoh")]
    Patient(crate::remote::RemoteArgs),
    /// `teleop console` in a build without the cargo feature `zenoh`: says so, exit 2.
    #[cfg(not(feature = "zenoh"))]
    #[command(hide = true)]
    Console(WithoutZenoh),
    /// `teleop patient` in a build without the cargo feature `zenoh`: says so, exit 2.
    #[cfg(not(feature = "zenoh"))]
    #[command(hide = true)]
    Patient(WithoutZenoh),
    /// One process of `teleop run`: the master (started by `teleop run`).
    #[command(hide = true)]
    Master(crate::process::master::MasterArgs),
    /// One process of `teleop run`: the controller (started by `teleop run`).
    #[command(hide = true)]
    Controller(crate::process::controller::ControllerArgs),
    /// One process of `teleop run`: the plant (started by `teleop run`).
    #[command(hide = true)]
    Plant(crate::process::plant::PlantArgs),
    /// Print an arm's dynamics (M, C, C q', G, inverse dynamics) at one state, from URDF.
    #[command(long_about = crate::arm::command::LONG_ABOUT)]
    Arm(crate::arm::command::ArmArgs),
    /// Soak the deployed system (`teleop run`) at 4 kHz, optionally under CPU load: PASS/FAIL.
    Soak(crate::soak::SoakArgs),
    /// Replay a recording (`teleop run --record`) through the controller, bit for bit, or
    /// through a changed one (`--set`, `--scenario`).
    Replay(crate::recording::command::ReplayArgs),
}

/// The scenario a command runs and its `[run]` and `[delay]` overrides: `--scenario`,
/// `--duration`, `--rate-hz` and `--delay`, flattened into `teleop sim`, `teleop run` and
/// its three processes. The help texts here are `teleop run`'s; a command that words a
/// flag otherwise (`teleop sim`, the processes) sets its text with `mut_arg`.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// Built-in scenario name, or path to a scenario TOML file.
    #[arg(id = "scenario", long = "scenario", value_name = "NAME|FILE.toml",
          default_value = crate::scenario::DEFAULT_SCENARIO)]
    pub name: String,
    /// Duration, s [default: the scenario's run.duration_s].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Control rate, Hz (whole number) [default: the scenario's run.rate_hz].
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// One-way delay T_m = T_s: `const:SECONDS` or `paper-piecewise` (emulated), or
    /// `network` (none emulated: the link's own, measured) [default: the scenario's
    /// [delay]].
    #[arg(long, value_name = "const:SECONDS|paper-piecewise|network")]
    pub delay: Option<crate::scenario::DelayOverride>,
}

impl ScenarioArgs {
    /// The default scenario, no override.
    pub fn default_scenario() -> Self {
        Self {
            name: crate::scenario::DEFAULT_SCENARIO.into(),
            duration: None,
            rate_hz: None,
            delay: None,
        }
    }

    /// `base` with the overrides these arguments give.
    pub fn overrides(&self, base: crate::scenario::Overrides) -> crate::scenario::Overrides {
        crate::scenario::Overrides {
            rate_hz: self.rate_hz,
            duration_s: self.duration,
            delay: self.delay,
            ..base
        }
    }

    /// The same arguments as a command line (for a child process).
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        let mut v: Vec<std::ffi::OsString> = vec!["--scenario".into(), self.name.clone().into()];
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
    pub safety_profile: Option<crate::safety_profile::ProfileChoice>,
}

impl SafetyArgs {
    /// The overrides these arguments give: `--safety-profile`, with `auto` resolved by
    /// this host's kernel.
    pub fn overrides(&self) -> crate::scenario::Overrides {
        crate::scenario::Overrides {
            safety_profile: self.safety_profile,
            ..crate::scenario::Overrides::default()
        }
    }

    /// `--stale-periods`, else the scenario's `[safety] peer_stale_periods`.
    pub fn stale_periods<const N: usize, D>(&self, sc: &crate::scenario::Scenario<N, D>) -> u64 {
        self.stale_periods
            .unwrap_or(u64::from(sc.safety.peer_stale_periods))
    }

    /// The same arguments as a command line (for a child process).
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        let mut v: Vec<std::ffi::OsString> = Vec::new();
        if let Some(n) = self.stale_periods {
            v.extend(["--stale-periods".into(), n.to_string().into()]);
        }
        if let Some(p) = self.safety_profile {
            v.extend(["--safety-profile".into(), p.name().into()]);
        }
        v
    }
}

/// Whatever follows `teleop console` or `teleop patient` in a build without zenoh.
#[cfg(not(feature = "zenoh"))]
#[derive(Debug, Clone, clap::Args)]
pub struct WithoutZenoh {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub args: Vec<String>,
}

/// What `what` (a command or option of the zenoh link) does in a build without the cargo
/// feature `zenoh`: an error naming the feature, exit 2.
#[cfg(not(feature = "zenoh"))]
pub fn without_zenoh(what: &str) -> std::process::ExitCode {
    eprintln!(
        "teleop: {what}: this teleop was built without its cargo feature `zenoh` (on by \
         default; `cargo build --release` builds it)"
    );
    std::process::ExitCode::from(2)
}

#[cfg(test)]
mod tests {
    use std::ffi::OsString;

    use clap::{Parser, ValueEnum};

    use super::*;
    use crate::safety_profile::ProfileChoice;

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
