//! Command-line overrides (`--rate-hz`, `--duration`, `--delay`, `--safety-profile`),
//! applied to the raw file before it is checked.

use std::str::FromStr;

use super::check::Labels;
use super::schema::{DelayFile, ScenarioFile};
use super::{ProfileChoice, SafetyProfile};
/// Command-line overrides, applied to the file before it is checked (so a bad
/// `--rate-hz` is reported like a bad `run.rate_hz`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--rate-hz`.
    pub rate_hz: Option<f64>,
    /// `--duration`.
    pub duration_s: Option<f64>,
    /// `--delay`.
    pub delay: Option<DelayOverride>,
    /// `--safety-profile`.
    pub safety_profile: Option<ProfileChoice>,
    /// What `auto` resolves to; `None`: from the running kernel
    /// ([`ProfileChoice::resolve`]). `teleop sim` runs in simulated time, where no host
    /// stalls, and sets `rt`.
    pub auto_profile: Option<SafetyProfile>,
}

impl Overrides {
    /// Writes the overrides into `file`; returns the fields they set, to say so in messages.
    pub(super) fn apply(&self, file: &mut ScenarioFile) -> Labels {
        let mut labels = Labels::default();
        if let Some(rate_hz) = self.rate_hz {
            file.run.rate_hz = rate_hz;
            labels.0.push(("run.rate_hz", "--rate-hz"));
        }
        if let Some(duration_s) = self.duration_s {
            file.run.duration_s = duration_s;
            labels.0.push(("run.duration_s", "--duration"));
        }
        if let Some(delay) = self.delay {
            // The override replaces the profile; the file's delay model stays.
            let model = file.delay.model();
            file.delay = match delay {
                DelayOverride::ConstantS(delay_s) => DelayFile::Constant { delay_s, model },
                DelayOverride::PaperPiecewise => DelayFile::PaperPiecewise { model },
                DelayOverride::Network => DelayFile::Network {},
            };
            labels.0.push(("delay.delay_s", "--delay"));
        }
        labels
    }

    /// No override, and `auto` meaning `rt`: for runs in simulated time (`teleop sim`),
    /// which no host stall reaches, so their results do not depend on the host's kernel.
    pub fn simulated() -> Self {
        Self {
            auto_profile: Some(SafetyProfile::Rt),
            ..Self::default()
        }
    }
}

/// `--delay const:SECONDS | paper-piecewise | network`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DelayOverride {
    /// A constant delay, s.
    ConstantS(f64),
    /// The experiment section's piecewise profile.
    PaperPiecewise,
    /// None emulated: the link's own, measured (`[delay] kind = "network"`).
    Network,
}

impl std::fmt::Display for DelayOverride {
    /// The command-line form [`FromStr`] reads: `const:SECONDS`, `paper-piecewise` or
    /// `network`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ConstantS(s) => write!(f, "const:{s}"),
            Self::PaperPiecewise => write!(f, "paper-piecewise"),
            Self::Network => write!(f, "network"),
        }
    }
}

impl FromStr for DelayOverride {
    type Err = String;

    /// ```
    /// use teleop::scenario::DelayOverride;
    /// assert_eq!("const:0.5".parse(), Ok(DelayOverride::ConstantS(0.5)));
    /// assert_eq!("paper-piecewise".parse(), Ok(DelayOverride::PaperPiecewise));
    /// assert_eq!("network".parse(), Ok(DelayOverride::Network));
    /// assert!("1s".parse::<DelayOverride>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper-piecewise" => return Ok(Self::PaperPiecewise),
            "network" => return Ok(Self::Network),
            _ => {}
        }
        let bad = || {
            format!(
                "`{s}`: expected `const:SECONDS` (e.g. const:1.0), `paper-piecewise` or `network`"
            )
        };
        let seconds = s.strip_prefix("const:").ok_or_else(bad)?;
        seconds
            .trim_end_matches('s')
            .parse()
            .map(Self::ConstantS)
            .map_err(|_| bad())
    }
}
