//! `teleop replay FILE`: replays a recording and says whether it is bit-identical.

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;

use super::format::BuildId;
use super::reader::{self, Recording};
use super::replay::{self, Change, ReplayOutcome};
use crate::scenario::JOINTS;
use crate::trace::TraceWriter;

/// Arguments of `teleop replay`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Exit status: 0 when every step is bit-identical to the recording (or, with --set or \
--scenario, when the changed replay ran over a complete recording); 1 when a step \
diverges without a change, or the recording is incomplete or damaged (its readable \
prefix is replayed first, and the error names the byte offset where reading stopped); \
2 when the recording or the change cannot be used.

Examples:
  teleop run --record run.rec
  teleop replay run.rec --json replay.json
  teleop replay run.rec --set controller.switching_gain=0.5 --trace what-if.csv")]
pub struct ReplayArgs {
    /// The recording (`teleop run --record FILE`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Write the result as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Write the replay's per-tick trace CSV here (`teleop plot` / `teleop compare`
    /// read it; `d` is NaN: the controller does not know the plant's disturbance).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// What-if: set a field of the recorded scenario before replaying, as a dotted TOML
    /// path and a TOML value, e.g. `controller.switching_gain=0.5`. May repeat.
    #[arg(long = "set", value_name = "FIELD=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, String)>,
    /// What-if: replay the recorded inputs through this scenario's controller instead
    /// (built-in name or TOML file; the recording's rate, duration and delay overrides
    /// apply).
    #[arg(long, value_name = "NAME|FILE.toml", conflicts_with = "set")]
    pub scenario: Option<String>,
}

fn parse_set(s: &str) -> Result<(String, String), String> {
    let (field, value) = s.split_once('=').ok_or_else(|| {
        format!("`{s}`: expected FIELD=VALUE, e.g. controller.switching_gain=0.5")
    })?;
    let field = field.trim();
    if field.is_empty() {
        return Err(format!("`{s}`: the field is empty"));
    }
    Ok((field.to_string(), value.trim().to_string()))
}

/// The JSON of `teleop replay --json`.
#[derive(Debug, Serialize)]
struct ReplayReport {
    recording: String,
    bytes: u64,
    recorded_by: BuildId,
    replayed_by: BuildId,
    scenario: String,
    change: Vec<String>,
    records: usize,
    complete: bool,
    incomplete: Option<String>,
    #[serde(flatten)]
    outcome: ReplayOutcome,
}

/// `teleop replay`.
pub fn main(args: &ReplayArgs) -> ExitCode {
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("teleop replay: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &ReplayArgs) -> Result<ExitCode, String> {
    let rec: Recording<JOINTS> =
        reader::read(&args.file).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let change = if let Some(s) = &args.scenario {
        Change::Scenario(s.clone())
    } else if !args.set.is_empty() {
        Change::Set(args.set.clone())
    } else {
        Change::None
    };
    let sc = replay::scenario_of(&rec.header, &change)?;
    let this = BuildId::current();
    if rec.header.build != this {
        eprintln!(
            "teleop replay: recorded by build {} ({}), replayed by {} ({}): a divergence \
             may come from the build",
            rec.header.build.git, rec.header.build.profile, this.git, this.profile
        );
    }
    let mut trace = match &args.trace {
        Some(p) => Some(
            TraceWriter::create(p, JOINTS, sc.controller.observer_x.is_some())
                .map_err(|e| format!("--trace {}: {e}", p.display()))?,
        ),
        None => None,
    };
    let outcome = replay::replay(&rec, &sc, trace.as_mut())?;
    if let Some(w) = trace {
        w.finish().map_err(|e| format!("--trace: {e}"))?;
    }
    let incomplete = rec.incompleteness();
    let what_if = change != Change::None;
    // The files first: a reader that closes stdout early loses nothing.
    let report = ReplayReport {
        recording: args.file.display().to_string(),
        bytes: rec.bytes,
        recorded_by: rec.header.build.clone(),
        replayed_by: this,
        scenario: sc.name.clone(),
        change: change_text(&change),
        records: rec.entries.len(),
        complete: incomplete.is_none(),
        incomplete: incomplete.clone(),
        outcome,
    };
    if let Some(p) = &args.json {
        crate::atomic_file::write_json(p, &report)
            .map_err(|e| format!("--json {}: {e}", p.display()))?;
    }
    println!("{}", headline(&report.outcome, what_if));
    if let Some(why) = &incomplete {
        println!("INCOMPLETE recording: {why}");
    }
    println!(
        "{} steps replayed from {} records ({} bytes) of {}",
        report.outcome.ticks,
        rec.entries.len(),
        rec.bytes,
        args.file.display()
    );
    if let Some(d) = &rec.damage {
        eprintln!("teleop replay: {}: {d}", args.file.display());
        return Ok(ExitCode::from(1));
    }
    let ok = incomplete.is_none() && (what_if || report.outcome.identical);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn headline(o: &ReplayOutcome, what_if: bool) -> String {
    match (&o.first_divergence, what_if) {
        (None, false) => format!("identical: {} steps bit for bit", o.ticks),
        (None, true) => format!(
            "what-if: no step changed over {} steps (the change does not act on these inputs)",
            o.ticks
        ),
        (Some(d), false) => format!(
            "DIVERGES at tick {}: {} recorded {} vs replayed {}",
            d.tick, d.signal, d.recorded, d.replayed
        ),
        (Some(d), true) => format!(
            "what-if: diverges at tick {}: {} recorded {} vs changed {}",
            d.tick, d.signal, d.recorded, d.replayed
        ),
    }
}

fn change_text(c: &Change) -> Vec<String> {
    match c {
        Change::None => Vec::new(),
        Change::Set(fields) => fields.iter().map(|(f, v)| format!("{f}={v}")).collect(),
        Change::Scenario(s) => vec![format!("scenario={s}")],
    }
}
