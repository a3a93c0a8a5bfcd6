//! `teleop console`: the master and its gateway. It checks the patient's scenario, takes
//! tick 0 from the patient (mapped into its own clock through the offset the patient
//! measured), runs the master, and hands the master's results to the patient, whose
//! summary is the run's. Its own output: the master's ending and the link's figures.

use std::path::Path;
use std::process::ExitCode;

use serde_json::json;
use shm_bridge::Instance;

use super::handshake;
use super::{Link, RemoteArgs, results};
use crate::gateway::{self, Side, wire::Clock};
use crate::process::report::{self, MasterResults};
use crate::run::Host;
use crate::run::supervisor::{Ending, Supervision};
use crate::scenario::{ArmDynamics, Scenario};

struct Console<'a> {
    args: &'a RemoteArgs,
    link: Link,
}

/// `teleop console`.
pub fn main(args: &RemoteArgs) -> ExitCode {
    let checked = args.link("console").and_then(|l| {
        if args.run.output.trace.is_some() || args.run.output.plot.dir.is_some() {
            Err("--trace and --plot are the patient's: the joined trace is made there".into())
        } else {
            Ok(l)
        }
    });
    let link = match checked {
        Ok(l) => Link::new(l),
        Err(e) => {
            eprintln!("teleop console: {e}");
            return ExitCode::from(2);
        }
    };
    let mut host = Console { args, link };
    let mut l = match crate::run::launch(&args.run, &mut host) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let ok = summarize(args, &l.out_dir, &l.supervision, &mut l.problems);
    l.exit_code(ok)
}

/// Prints the console's verdict and writes its `--json`; `true` if it is ok.
fn summarize(args: &RemoteArgs, dir: &Path, s: &Supervision, problems: &mut Vec<String>) -> bool {
    let master = report::read::<MasterResults>(dir, "master");
    let ok = s.ending == Ending::Completed && master.is_ok() && problems.is_empty();
    let why = match (&master, problems.first()) {
        (Err(e), _) => Some(format!("the master left no results: {e}")),
        (Ok(m), _) if m.record.failure.is_some() => m.record.failure.clone(),
        (_, Some(p)) => Some(p.clone()),
        _ => None,
    };
    match (&why, ok) {
        (None, true) => println!(
            "teleop console: ok: the master completed and its results are with the patient (the run's verdict is the patient's)"
        ),
        (why, _) => println!(
            "teleop console: FAILED: {}",
            why.clone().unwrap_or_else(|| format!("{:?}", s.ending))
        ),
    }
    print!("{}", gateway::summary::table_lines(dir));
    for p in problems.iter() {
        eprintln!("teleop console: problem: {p}");
    }
    if let Some(path) = &args.run.output.json {
        let mut out = json!({
            "side": "console",
            "outcome": {"ok": ok, "ending": format!("{:?}", s.ending), "reason": why, "problems": problems},
            "master": master.as_ref().ok(),
        });
        if let Some(m) = out.as_object_mut() {
            m.extend(gateway::summary::json_fields(dir));
        }
        if let Err(e) = crate::atomic_file::write_json(path, &out) {
            eprintln!("teleop console: cannot write {}: {e}", path.display());
            return false;
        }
    }
    ok
}

impl Host for Console<'_> {
    fn roles(&self) -> &'static [&'static str] {
        &["master"]
    }

    fn start<const N: usize, D: ArmDynamics<N>>(
        &mut self,
        sc: &Scenario<N, D>,
        run: &Instance,
        _t0: i64,
    ) -> Result<i64, (String, u8)> {
        let met = self.link.meet(self.args, sc, run, Side::Console)?;
        let start =
            handshake::receive_start(&met.session, &self.link.keys, self.args.handshake_timeout())
                .map_err(|e| (e, 1))?;
        let offset = match self.args.clock {
            Clock::Monotonic => start.offset_ns,
            Clock::Realtime | Clock::Tai => 0,
        };
        let t0 = start.t0_ns + offset - self.args.clock.minus_monotonic_ns();
        let lead = t0 - crate::executor::clock::now_ns();
        if lead < 200_000_000 {
            return Err((
                format!(
                    "tick 0 from the patient is {:.3} s away, too soon to start the master (raise the patient's --startup-margin)",
                    lead as f64 * 1e-9
                ),
                1,
            ));
        }
        met.shared.set_t0(t0);
        eprintln!(
            "teleop console: the patient runs the same scenario; clock offset {:.1} +- {:.1} us ({}); tick 0 in {:.2} s",
            start.offset_ns as f64 * 1e-3,
            start.uncertainty_ns as f64 * 1e-3,
            self.args.clock.name(),
            lead as f64 * 1e-9
        );
        Ok(t0)
    }

    fn abort(&mut self) {
        self.link.abort();
    }

    fn finish(&mut self, out_dir: &Path, _s: &Supervision) -> Vec<String> {
        let mut problems = Vec::new();
        if let Some(session) = &self.link.session
            && let Err(e) = results::send(session, &self.link.keys, out_dir)
        {
            problems.push(e);
        }
        problems.extend(self.link.stop(out_dir));
        problems
    }
}
