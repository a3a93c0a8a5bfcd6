//! The deployed system on two hosts: `teleop console` (the master and its gateway) and
//! `teleop patient` (the controller, the plant and their gateway), the master link
//! between them over zenoh ([`crate::gateway`]); and `teleop run --master-link zenoh`,
//! both sides on one machine through zenoh ([`local`]).
//!
//! Each is a `Host` (`src/run/host.rs`) of `teleop run`'s supervisor: the same start-up,
//! supervision, shared-memory cleanup and (on the patient) the same summary and verdict;
//! what differs is which processes it starts, the gateway beside them, the handshake
//! before tick 0 ([`handshake`]) and, at the end, the master's results crossing from the
//! console to the patient (`results.rs`), whose summary joins them as `teleop run` does.

mod console;
pub mod handshake;
pub mod local;
mod patient;
mod results;

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use shm_bridge::Instance;

use crate::gateway::{self, Endpoints, Keys, Side, wire::Clock};
use crate::run::{MasterLink, RunArgs};
use crate::scenario::{ArmDynamics, Scenario};

pub use console::main as console_main;
pub use patient::main as patient_main;

/// The arguments `teleop console` and `teleop patient` share.
#[derive(Debug, Clone, clap::Args)]
pub struct RemoteArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Listen for the other host on this zenoh endpoint, e.g. `tcp/0.0.0.0:7447`.
    #[arg(long, value_name = "ENDPOINT", required_unless_present = "connect")]
    pub listen: Vec<String>,
    /// Connect to the other host at this zenoh endpoint, e.g. `tcp/10.0.0.2:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// The link's name: its key expressions are `teleop/<LINK>/<stream>` (the same on
    /// both hosts).
    #[arg(long, value_name = "NAME", default_value = "teleop")]
    pub link: String,
    /// The clock of the stamps between the hosts: each host's CLOCK_MONOTONIC mapped
    /// through the measured offset, or (for PTP-synchronised hosts) CLOCK_REALTIME or
    /// CLOCK_TAI taken as common.
    #[arg(long, value_enum, default_value_t = Clock::Monotonic)]
    pub clock: Clock,
    /// How long to wait for the other host at start-up, s.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub handshake_timeout: f64,
}

impl RemoteArgs {
    /// The endpoints, checked; the link name; or a usage error.
    fn link(&self, command: &str) -> Result<(Endpoints, Keys), String> {
        if self.run.master_link != MasterLink::Iceoryx2 || self.run.zenoh_listen.is_some() {
            return Err(format!(
                "--master-link and --zenoh-listen are options of `teleop run`; `teleop {command}` always links over zenoh (--listen/--connect)"
            ));
        }
        if !(1.0..=3600.0).contains(&self.handshake_timeout) {
            return Err(format!(
                "--handshake-timeout {}: allowed is 1 to 3600 s",
                self.handshake_timeout
            ));
        }
        let endpoints = Endpoints {
            listen: self.listen.clone(),
            connect: self.connect.clone(),
        };
        endpoints.validate()?;
        Ok((endpoints, Keys::new(&self.link)?))
    }

    fn handshake_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.handshake_timeout)
    }
}

/// One host's end of the link: its endpoints and key expressions and, once
/// [`Link::meet`] has run, the zenoh session and this side's gateway.
struct Link {
    endpoints: Endpoints,
    keys: Keys,
    session: Option<zenoh::Session>,
    gateway: Option<gateway::Running>,
}

/// What [`Link::meet`] hands the rest of `start`: the zenoh session, the gateway's shared
/// state and the hello beacon (saying hello until dropped, when tick 0 is agreed).
struct Met {
    session: zenoh::Session,
    shared: Arc<gateway::Shared>,
    _beacon: handshake::Beacon,
}

impl Link {
    /// The link of `endpoints` and `keys`, not met yet.
    fn new((endpoints, keys): (Endpoints, Keys)) -> Self {
        Self {
            endpoints,
            keys,
            session: None,
            gateway: None,
        }
    }

    /// The first steps of both sides' [`crate::run::Host::start`]: opens the zenoh
    /// session, says hello until the other side answers with the same scenario, and
    /// starts this `side`'s gateway on the local instance `run` (both kept in `self`).
    fn meet<const N: usize, D: ArmDynamics<N>>(
        &mut self,
        args: &RemoteArgs,
        sc: &Scenario<N, D>,
        run: &Instance,
        side: Side,
    ) -> Result<Met, (String, u8)> {
        let (endpoints, keys) = (&self.endpoints, &self.keys);
        let session = gateway::session::open(endpoints).map_err(|e| (e, 1))?;
        let hello = handshake::Hello::new(sc, side, args.clock);
        let other = match side {
            Side::Console => Side::Patient,
            Side::Patient => Side::Console,
        };
        eprintln!(
            "teleop {}: link {:?} on {:?}, waiting for the {} ({})",
            gateway::side_name(side),
            keys.name,
            endpoints,
            gateway::side_name(other),
            hello.digest
        );
        let beacon = handshake::Beacon::start(&session, keys, &hello).map_err(|e| (e, 1))?;
        handshake::exchange_hello(&session, keys, &hello, args.handshake_timeout())?;
        let g = gateway::Gateway {
            side,
            session: session.clone(),
            keys: keys.clone(),
            instance: run.clone(),
            clock: args.clock,
            profile: sc.emulated_delay().cloned(),
        };
        let gateway = gateway::start::<N>(g).map_err(|e| (e, 1))?;
        let shared = Arc::clone(&gateway.shared);
        self.session = Some(session.clone());
        self.gateway = Some(gateway);
        Ok(Met {
            session,
            shared,
            _beacon: beacon,
        })
    }

    /// Stops the gateway, if one runs ([`crate::run::Host::abort`]).
    fn abort(&mut self) {
        if let Some(g) = self.gateway.take() {
            g.stop();
        }
    }

    /// Stops the gateway, if one runs, and writes its report into `out_dir`; what failed,
    /// as problems of the run.
    fn stop(&mut self, out_dir: &Path) -> Vec<String> {
        stop_gateways(self.gateway.take().into_iter().collect(), out_dir)
    }
}

/// Stops `gateways`, writes their reports into `out_dir`; a gateway that failed, as a
/// problem of the run.
pub(crate) fn stop_gateways(gateways: Vec<gateway::Running>, out_dir: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    for g in gateways {
        let report = g.stop();
        let side = gateway::side_name(report.side);
        if let Some(e) = &report.error {
            problems.push(format!("the {side} gateway stopped: {e}"));
        }
        if let Err(e) = report.write(out_dir) {
            problems.push(e);
        }
    }
    problems
}
