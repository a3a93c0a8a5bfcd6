//! The master's trajectory `q_m = 0.5 sin t` sent over shared memory at 1 kHz and seen by
//! the slave side through an emulated network: a 200 ms delay, then 400 ms after 1 s, with
//! 1 ms of jitter and 5 % loss (seed 7). Prints `q_m(t)` next to what the slave sees.
//!
//! `cargo run --release -p shm-bridge --example delayed_master`
use std::time::Duration;

use rt_core::{DelayProfile, DelaySegment, MasterSample, Vector};
use shm_bridge::{
    Bridge, DelaySchedule, DelayedLink, Impairment, Instance, LinkConfig, MasterCommand,
    monotonic_ns,
};

const MS: i64 = 1_000_000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let run = Instance::unique();
    let master = Bridge::open(&run, "master")?;
    let slave = Bridge::open(&run, "controller")?;
    let mut tx = master.publisher::<MasterCommand<2>>()?;
    let rx = slave.subscriber::<MasterCommand<2>>()?;

    let epoch = monotonic_ns();
    let schedule = DelaySchedule::Profile(DelayProfile::steps(&[
        DelaySegment {
            until_ns: 1_000 * MS,
            delay_ns: 200 * MS,
        },
        DelaySegment {
            until_ns: i64::MAX,
            delay_ns: 400 * MS,
        },
    ])?);
    let impairment = Impairment {
        jitter_max_ns: MS,
        loss_rate: 0.05,
        seed: 7,
    };
    let at_rest = MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::zeros()));
    // 401 ms at 1 kHz needs 407 slots; boxed because a link holds every sample in flight.
    let mut link = Box::new(DelayedLink::<_, 512>::new(
        at_rest,
        LinkConfig {
            schedule,
            impairment,
            period_ns: MS,
            epoch_ns: epoch,
        },
    )?);

    for k in 0..2_000 {
        let t = (monotonic_ns() - epoch) as f64 * 1e-9;
        let q = Vector::<2>::repeat(0.5 * t.sin());
        let qd = Vector::<2>::repeat(0.5 * t.cos());
        let qdd = Vector::<2>::repeat(-0.5 * t.sin());
        tx.send(MasterCommand::from_sample(&MasterSample { q, qd, qdd }))?;

        rx.receive_into(&mut link)?;
        let now = monotonic_ns();
        let seen = link.output_at(now);
        if k % 250 == 0 {
            let age_ms = if seen.seq == at_rest.seq && seen.t_send_ns == 0 {
                f64::NAN
            } else {
                (now - seen.t_send_ns) as f64 / 1e6
            };
            println!(
                "t = {t:5.3} s  q_m(t) = {:+.4}  slave sees {:+.4} (sent {age_ms:6.1} ms ago, T = {} ms)",
                q[0],
                seen.q[0],
                link.delay_ns_at(now) / MS
            );
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    println!("{:?}", link.counters());
    drop((tx, rx, master, slave));
    run.remove()?;
    Ok(())
}
