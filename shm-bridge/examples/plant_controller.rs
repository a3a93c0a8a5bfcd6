//! A plant and a controller in two threads of one process, over shared memory: the plant
//! publishes its state at 1 kHz, the controller answers each state with a PD torque, and
//! the plant reports the end-to-end latency (state sent -> its torque received), waiting
//! for each answer by busy-polling before it sleeps to the next tick.
//!
//! `cargo run --release -p shm-bridge --example plant_controller`
use std::time::Duration;

use rt_core::{JointState, Vector};
use shm_bridge::{Bridge, Instance, SlaveState, TorqueCommand, cleanup_stale_runs, monotonic_ns};

const CYCLES: u64 = 2_000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("stale-run cleanup: {}", cleanup_stale_runs());
    let run = Instance::unique();

    let controller = {
        let run = run.clone();
        std::thread::spawn(move || -> Result<(), shm_bridge::BridgeError> {
            let node = Bridge::open(&run, "controller")?;
            let states = node.subscriber::<SlaveState<2>>()?;
            let mut torques = node.publisher::<TorqueCommand<2>>()?;
            let mut answered = 0;
            while answered < CYCLES {
                match states.latest()? {
                    Some(state) => {
                        let s = state.state();
                        let tau = -50.0 * s.q - 5.0 * s.qd;
                        torques.send(TorqueCommand::answering(&state, &tau))?;
                        answered = state.seq + 1;
                    }
                    None => std::hint::spin_loop(),
                }
            }
            Ok(())
        })
    };

    let plant = Bridge::open(&run, "plant")?;
    let mut states = plant.publisher::<SlaveState<2>>()?;
    let torques = plant.subscriber::<TorqueCommand<2>>()?;
    let mut latencies_ns = Vec::with_capacity(CYCLES as usize);
    let mut q = Vector::<2>::new(0.3, -0.2);
    let mut seq = 0;
    while seq < CYCLES {
        let sent = states.send(SlaveState::from_state(
            &JointState {
                q,
                qd: Vector::zeros(),
            },
            &Vector::zeros(),
        ))?;
        seq = sent.seq() + 1;
        // Wait up to 2 ms for the answer; a state sent before the controller's subscriber
        // was connected is never answered (history size 0): the plant holds its last torque.
        let deadline = sent.t_send_ns() + 2_000_000;
        while monotonic_ns() < deadline {
            if let Some(tau) = torques.receive()?
                && tau.answers_seq == sent.seq()
            {
                latencies_ns.push(monotonic_ns() - tau.answers_t_send_ns);
                q += 1e-4 * tau.tau(); // a toy plant
                break;
            }
            std::hint::spin_loop();
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    controller.join().expect("controller thread")?;
    drop((states, torques, plant));

    latencies_ns.sort_unstable();
    let at = |p: f64| latencies_ns[((latencies_ns.len() - 1) as f64 * p) as usize] as f64 / 1e3;
    println!(
        "{} answers; state -> torque: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        latencies_ns.len(),
        at(0.5),
        at(0.99),
        at(1.0)
    );
    println!("cleanup: {}", run.remove()?);
    assert!(run.leftover_files().is_empty());
    Ok(())
}
