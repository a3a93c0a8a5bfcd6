//! The arguments of `teleop sim` ([`SimArgs`]) and what they resolve to: the scenario's
//! overrides, the safety profile and the world (with `--timing-of`, the run's, read from
//! its results directory).

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::plot::RunOutput;
use crate::process::report::{ControllerResults, MasterResults, PlantResults};
use crate::safety_profile::ProfileChoice;
use crate::scenario::{self, Overrides, ScenarioArgs};
use crate::wiring::{ContactKind, MasterMode, WorldChoice};

/// Arguments of `teleop sim`.
#[derive(Debug, Clone, clap::Args)]
#[command(
    after_help = builtin_help(),
    mut_arg("duration", |a| a.help(
        "Simulated duration, s [default: the scenario's run.duration_s]"
    )),
    mut_arg("rate_hz", |a| a.help(
        "Controller rate, Hz [default: the scenario's run.rate_hz]"
    )),
    mut_arg("delay", |a| a.help(
        "One-way delay T_m = T_s: `const:SECONDS` or `paper-piecewise`, or `network` \
         (T = 0 here: the simulator has no network) [default: the scenario's delay section]"
    )),
    mut_arg("plot", |a| a.help(
        "Write the paper's Section IV figures of the run into DIR, per joint (tracking, \
         error, torque and its zoom; disturbance and DOB error with an observer)"
    )),
)]
pub struct SimArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub output: RunOutput,
    /// Replay the timing of a `teleop run` results directory (its `--out`): simulate the
    /// scenario with the run's skipped controller cycles, stale states and late torques,
    /// and check that the run's joined record is bit-identical to the replay's (exit 1
    /// with the first divergence if not). Give the scenario, duration and rate the run
    /// had; the master mode and the contact are read from DIR.
    #[arg(long, value_name = "DIR")]
    pub timing_of: Option<PathBuf>,
    /// How the master moves: `scripted`, the scenario's trajectory (the paper's
    /// simulation), or `surgeon`, a simulated master arm held by the surgeon model (eq.
    /// 17) that feels the measured tip force, forwarded by the controller each tick and
    /// delayed by T_s, as in `teleop run --master-mode` [default: scripted; with
    /// --timing-of, the run's, from its master.json].
    #[arg(long, value_enum, value_name = "scripted|surgeon")]
    pub master_mode: Option<MasterMode>,
    /// Tissue at the slave's instrument tip, at the site on the paper's trajectory of
    /// docs/world-models.md, as in `teleop run --contact`: `none`, `wall` (about 5 N at the
    /// deepest point) or `needle` (punctures at 2 N); the force acts through J^T inside
    /// the plant's RK4 stages and a force sensor measures it each tick [default: none;
    /// with --timing-of, the run's, from its plant.json].
    #[arg(long, value_enum, value_name = "none|wall|needle")]
    pub contact: Option<ContactKind>,
    /// Safety profile whose thresholds the scenario's `[safety]` defaults to: `auto`
    /// picks by this host's kernel, as `teleop run` does [default: rt, so that results
    /// do not depend on the host; with --timing-of, the profile the run had].
    #[arg(long, value_name = "auto|rt|non-rt")]
    pub safety_profile: Option<ProfileChoice>,
}

fn builtin_help() -> String {
    let mut help = String::from("Built-in scenarios (also shipped as scenarios/NAME.toml):\n");
    for name in scenario::builtin_names() {
        let s = scenario::load_any(name, &Overrides::simulated());
        let description = s.map(|s| s.description().to_string()).unwrap_or_default();
        let _ = writeln!(help, "  {name:<20} {description}");
    }
    help.push_str(
        "\nThe summary gives, per joint over the metrics window (default 2 s to the end): \
         tracking error RMS / mean |e| / max |e| against the delayed reference, the \
         chattering index (RMS of the torque above 50 Hz), torque total variation per \
         second, peak torque, and the DOB estimation error RMS.",
    );
    help
}

impl SimArgs {
    pub(super) fn overrides(&self) -> Result<Overrides, String> {
        let mut o = self.scenario.overrides(Overrides::simulated());
        let recorded = match (&self.timing_of, self.safety_profile) {
            (Some(dir), None) => {
                let ctl: ControllerResults = crate::process::report::read(dir, "controller")
                    .map_err(|e| format!("--timing-of needs the run's safety profile: {e} (or give --safety-profile)"))?;
                Some(ctl.profile.parse::<ProfileChoice>().map_err(|e| {
                    format!("{}: profile: {e}", dir.join("controller.json").display())
                })?)
            }
            _ => None,
        };
        if let Some(choice) = self.safety_profile.or(recorded) {
            // Explicit: `auto` resolves by this host's kernel, as in `teleop run`.
            o.safety_profile = Some(choice);
            o.auto_profile = None;
        }
        Ok(o)
    }
}

impl SimArgs {
    /// The master mode and contact: as given, else with `--timing-of` the run's (a flag
    /// that contradicts the run is an error), else the defaults.
    pub(super) fn world(&self) -> Result<WorldChoice, String> {
        let Some(dir) = &self.timing_of else {
            return Ok(WorldChoice {
                master_mode: self.master_mode.unwrap_or_default(),
                contact: self.contact.unwrap_or_default(),
            });
        };
        let master: MasterResults = crate::process::report::read(dir, "master")
            .map_err(|e| format!("--timing-of needs the run's master mode: {e}"))?;
        let plant: PlantResults = crate::process::report::read(dir, "plant")
            .map_err(|e| format!("--timing-of needs the run's contact: {e}"))?;
        let master_mode = recorded("--master-mode", self.master_mode, Some(&master.mode))?
            .ok_or("master.json has no mode")?;
        let contact =
            recorded("--contact", self.contact, plant.contact.as_deref())?.ok_or_else(|| {
                format!(
                    "{} does not record the run's contact: give --contact",
                    dir.join("plant.json").display()
                )
            })?;
        Ok(WorldChoice {
            master_mode,
            contact,
        })
    }
}

/// The value of `flag`: `given`, which must agree with the run's `recorded` value, or the
/// recorded one.
fn recorded<T: clap::ValueEnum + PartialEq + std::fmt::Debug>(
    flag: &str,
    given: Option<T>,
    recorded: Option<&str>,
) -> Result<Option<T>, String> {
    let recorded = match recorded {
        Some(name) => {
            Some(T::from_str(name, false).map_err(|e| format!("the run's {flag} {name:?}: {e}"))?)
        }
        None => None,
    };
    match (given, recorded) {
        (Some(g), Some(r)) if g != r => Err(format!(
            "{flag} {g:?} contradicts the run's {r:?} (--timing-of takes it from the run)"
        )),
        (g, r) => Ok(g.or(r)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flag_agrees_with_the_run_or_is_refused_and_the_run_fills_in_what_is_not_given() {
        let wall = Some(ContactKind::Wall);
        assert_eq!(recorded("--contact", wall, Some("wall")), Ok(wall));
        assert_eq!(
            recorded("--contact", None, Some("needle")),
            Ok(Some(ContactKind::Needle))
        );
        assert_eq!(recorded("--contact", wall, None), Ok(wall));
        assert_eq!(recorded::<ContactKind>("--contact", None, None), Ok(None));
        let e =
            recorded("--contact", Some(ContactKind::None), Some("wall")).expect_err("contradicts");
        assert!(e.contains("--contact") && e.contains("Wall"), "{e}");
        let e = recorded::<MasterMode>("--master-mode", None, Some("robot")).expect_err("unknown");
        assert!(e.contains("robot"), "{e}");
    }
}
