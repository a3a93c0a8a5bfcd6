//! `teleop patient`: the controller, the plant and their gateway. It checks the
//! console's scenario, measures the clock offset, picks tick 0 and tells the console
//! ([`super::handshake`]); after the run it takes the master's results from the console
//! ([`super::results`]) and prints `teleop run`'s summary and verdict.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use shm_bridge::Instance;

use super::handshake::{self, Start};
use super::{Link, RemoteArgs, results};
use crate::gateway::Side;
use crate::run::Host;
use crate::run::supervisor::Supervision;
use crate::scenario::{ArmDynamics, Scenario};

struct Patient<'a> {
    args: &'a RemoteArgs,
    link: Link,
    results: Option<results::Receiver>,
}

/// `teleop patient`.
pub fn main(args: &RemoteArgs) -> ExitCode {
    let link = match args.link("patient") {
        Ok(l) => Link::new(l),
        Err(e) => {
            eprintln!("teleop patient: {e}");
            return ExitCode::from(2);
        }
    };
    let mut host = Patient {
        args,
        link,
        results: None,
    };
    crate::run::deployed(&args.run, &mut host)
}

impl Host for Patient<'_> {
    fn roles(&self) -> &'static [&'static str] {
        &["plant", "controller"]
    }

    fn start<const N: usize, D: ArmDynamics<N>>(
        &mut self,
        sc: &Scenario<N, D>,
        run: &Instance,
        _t0: i64,
    ) -> Result<i64, (String, u8)> {
        let met = self.link.meet(self.args, sc, run, Side::Patient)?;
        let (session, shared) = (&met.session, &met.shared);
        self.results =
            Some(results::Receiver::declare(session, &self.link.keys).map_err(|e| (e, 1))?);
        let now = crate::executor::clock::now_ns();
        handshake::wait_for_offset(shared, now + 5_000_000_000).map_err(|e| (e, 1))?;
        let margin_ns = (self.args.run.startup_margin * 1e9) as i64;
        let t0 = crate::executor::clock::now_ns() + margin_ns;
        shared.set_t0(t0);
        let (offset_ns, uncertainty_ns) = shared.offset();
        let start = Start {
            t0_ns: t0 + self.args.clock.minus_monotonic_ns(),
            offset_ns,
            uncertainty_ns,
        };
        handshake::send_start(
            session,
            &self.link.keys,
            &start,
            Duration::from_nanos(margin_ns as u64 / 2),
        )
        .map_err(|e| (e, 1))?;
        eprintln!(
            "teleop patient: the console runs the same scenario; clock offset {:.1} +- {:.1} us ({}); tick 0 in {:.2} s",
            offset_ns as f64 * 1e-3,
            uncertainty_ns as f64 * 1e-3,
            self.args.clock.name(),
            (t0 - crate::executor::clock::now_ns()) as f64 * 1e-9
        );
        Ok(t0)
    }

    fn abort(&mut self) {
        self.link.abort();
    }

    fn finish(&mut self, out_dir: &Path, _s: &Supervision) -> Vec<String> {
        let mut problems = Vec::new();
        if let (Some(r), Some(session)) = (self.results.take(), &self.link.session)
            && let Err(e) = r.take(session, &self.link.keys, out_dir)
        {
            problems.push(e);
        }
        problems.extend(self.link.stop(out_dir));
        problems
    }
}
