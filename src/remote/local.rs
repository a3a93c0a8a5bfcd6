//! `teleop run --master-link zenoh`: both sides on this machine, the master link through
//! zenoh. The master runs under its own iceoryx2 instance (`<instance>-c`), the
//! controller and plant under the run's; a console gateway (listening on
//! `--zenoh-listen`, so an outside client can connect and watch) and a patient gateway
//! (connected to it) relay between them. One clock: tick 0 is the run's.

use std::path::Path;
use std::process::ExitCode;

use shm_bridge::Instance;

use crate::gateway::{self, Endpoints, Keys, Side, wire::Clock};
use crate::run::supervisor::Supervision;
use crate::run::{Host, RunArgs};
use crate::scenario::{ArmDynamics, Scenario};

/// The link name of a local run: `teleop/local/<stream>`.
pub const LOCAL_LINK: &str = "local";

struct LocalZenoh {
    listen: String,
    gateways: Vec<gateway::Running>,
}

/// `teleop run --master-link zenoh`.
pub fn main(args: &RunArgs) -> ExitCode {
    let listen = match &args.zenoh_listen {
        Some(e) => e.clone(),
        None => match free_local_endpoint() {
            Ok(e) => e,
            Err(e) => {
                eprintln!("teleop run: {e}");
                return ExitCode::from(1);
            }
        },
    };
    let endpoints = Endpoints {
        listen: vec![listen.clone()],
        connect: vec![],
    };
    if let Err(e) = endpoints.validate() {
        eprintln!("teleop run: --zenoh-listen: {e}");
        return ExitCode::from(2);
    }
    let mut host = LocalZenoh {
        listen,
        gateways: Vec::new(),
    };
    crate::run::deployed(args, &mut host)
}

/// The two gateways of a link on this machine, with `keys` and tick 0 at `t0`: the
/// console's on the instance `console`, listening on `listen`, and the patient's on
/// `patient`, connected to it. Each is pushed into `into` as it starts, so that after a
/// failure the caller stops those that did.
pub fn start_gateways<const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    keys: &Keys,
    (console, patient): (&Instance, &Instance),
    (listen, t0): (&str, i64),
    into: &mut Vec<gateway::Running>,
) -> Result<(), String> {
    let sides = [
        (Side::Console, console, vec![listen.to_string()], vec![]),
        (Side::Patient, patient, vec![], vec![listen.to_string()]),
    ];
    for (side, instance, listen, connect) in sides {
        let session = gateway::session::open(&Endpoints { listen, connect })?;
        let g = gateway::Gateway {
            side,
            session,
            keys: keys.clone(),
            instance: instance.clone(),
            clock: Clock::Monotonic,
            profile: sc.emulated_delay().cloned(),
        };
        let running = gateway::start::<N>(g)?;
        running.shared.set_t0(t0);
        into.push(running);
    }
    Ok(())
}

/// `tcp/127.0.0.1:PORT` with a port the kernel had free a moment ago.
pub fn free_local_endpoint() -> Result<String, String> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")
        .map_err(|e| format!("cannot find a free TCP port for zenoh: {e}"))?;
    let port = l.local_addr().map_err(|e| e.to_string())?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

/// The console side's instance of a run whose own is `run`.
pub fn console_instance(run: &Instance) -> Instance {
    let name = format!("{}-c", run.name());
    Instance::new(&name).unwrap_or_else(|_| {
        // Too long with the suffix: the last characters make room.
        let keep = &run.name()[..shm_bridge::MAX_INSTANCE_NAME_LEN - 2];
        Instance::new(&format!("{keep}-c")).expect("a shortened valid name stays valid")
    })
}

impl Host for LocalZenoh {
    fn instance_of(&self, role: &str, run: &Instance) -> Instance {
        if role == "master" {
            console_instance(run)
        } else {
            run.clone()
        }
    }

    fn start<const N: usize, D: ArmDynamics<N>>(
        &mut self,
        sc: &Scenario<N, D>,
        run: &Instance,
        t0: i64,
    ) -> Result<i64, (String, u8)> {
        let keys = Keys::new(LOCAL_LINK).map_err(|e| (e, 2))?;
        let console = console_instance(run);
        start_gateways(
            sc,
            &keys,
            (&console, run),
            (&self.listen, t0),
            &mut self.gateways,
        )
        .map_err(|e| (e, 1))?;
        eprintln!(
            "teleop run: master link over zenoh: console gateway listening on {}, key expressions teleop/{LOCAL_LINK}/*",
            self.listen
        );
        crate::remote::handshake::wait_for_offset(&self.gateways[1].shared, t0)
            .map_err(|e| (e, 1))?;
        Ok(t0)
    }

    fn abort(&mut self) {
        for g in self.gateways.drain(..) {
            g.stop();
        }
    }

    fn finish(&mut self, out_dir: &Path, _s: &Supervision) -> Vec<String> {
        crate::remote::stop_gateways(std::mem::take(&mut self.gateways), out_dir)
    }
}
