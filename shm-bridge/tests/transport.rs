//! The transport: every wire type makes the round trip intact, runs are isolated by their
//! instance, the service settings are enforced, and nothing is left in /dev/shm.

use rt_core::{JointState, MasterSample, Vector};
use shm_bridge::{
    Bridge, BridgeError, ForceFeedback, Instance, MasterCommand, Message, SlaveState, TorqueCommand,
};

mod common;
use common::{child_test, finish, in_child, slave_loop};

fn instance(test: &str) -> Instance {
    common::instance("transport", test)
}

/// Sends three samples made by `make(k)` from one node to another and checks they come back
/// bit-identical, stamped with consecutive sequence numbers and increasing send times.
fn round_trip<M: Message + PartialEq>(run: &Instance, make: impl Fn(f64) -> M) {
    let tx_node = Bridge::open(run, "tx").expect("node");
    let rx_node = Bridge::open(run, "rx").expect("node");
    let rx = rx_node.subscriber::<M>().expect("subscriber");
    let mut tx = tx_node.publisher::<M>().expect("publisher");
    assert!(rx.receive().expect("receive").is_none());
    let mut last_t = i64::MIN;
    for k in 0..3 {
        let msg = make(k as f64 + 0.25);
        let sent = tx.send(msg).expect("send");
        let got = rx.receive().expect("receive").expect("a sample");
        assert_eq!(got.seq(), k);
        assert_eq!(sent.seq(), k);
        assert_eq!(got.t_send_ns(), sent.t_send_ns());
        assert!(got.t_send_ns() > last_t);
        last_t = got.t_send_ns();
        let mut expected = msg;
        expected.set_stamp(sent.seq(), sent.t_send_ns());
        // The publisher's running count, 0, 1, 2: what receivers count losses by.
        expected.set_sent_index(k);
        assert_eq!(got, expected);
    }
    assert!(rx.receive().expect("receive").is_none());
    assert_eq!(tx.next_seq(), 3);
    assert_eq!(tx.sent(), 3);
    let stats = rx.stats();
    assert_eq!((stats.received, stats.lost, stats.reordered), (3, 0, 0));
    assert_eq!(tx.service(), run.service_name(M::STREAM));
}

#[test]
fn every_wire_type_round_trips_intact() {
    let run = instance("types");
    round_trip(&run, |x| {
        MasterCommand::from_sample(&MasterSample {
            q: Vector::<2>::new(x, -x),
            qd: Vector::<2>::new(2.0 * x, 0.5),
            qdd: Vector::<2>::new(-3.0, x * x),
        })
    });
    round_trip(&run, |x| {
        SlaveState::from_state(
            &JointState {
                q: Vector::<2>::new(x, 1.0),
                qd: Vector::<2>::new(-x, 2.0),
            },
            &Vector::<2>::new(0.1 * x, -0.2),
        )
    });
    round_trip(&run, |x| {
        let mut state =
            SlaveState::<2>::from_state(&JointState::at_rest(Vector::zeros()), &Vector::zeros());
        state.set_stamp(41, 1_234_567);
        TorqueCommand::answering(&state, &Vector::<2>::new(x, -x))
    });
    round_trip(&run, |x| {
        ForceFeedback::from_force(&Vector::<2>::new(x, 3.0))
    });
    // Six joints: a different type name, its own services.
    round_trip(&run, |x| ForceFeedback::from_force(&Vector::<6>::repeat(x)));
    finish(&run);
}

#[test]
fn torque_command_carries_the_state_it_answers() {
    let run = instance("answers");
    {
        let mut ports = slave_loop(&run);
        let rest =
            SlaveState::from_state(&JointState::at_rest(Vector::<2>::zeros()), &Vector::zeros());
        for _ in 0..5 {
            ports.state_tx.send(rest).expect("send");
        }
        let newest = ports.state_rx.latest().expect("receive").expect("states");
        assert_eq!(
            newest.seq, 4,
            "latest() returns the newest of the pending samples"
        );
        assert!(ports.state_rx.receive().expect("receive").is_none());
        ports
            .torque_tx
            .send(TorqueCommand::answering(
                &newest,
                &Vector::<2>::new(1.0, 2.0),
            ))
            .expect("send");
        let tau = ports.torque_rx.receive().expect("receive").expect("torque");
        assert_eq!(
            (tau.answers_seq, tau.answers_t_send_ns),
            (newest.seq, newest.t_send_ns)
        );
        assert!(tau.t_send_ns >= newest.t_send_ns);
        assert_eq!(tau.tau(), Vector::<2>::new(1.0, 2.0));
    }
    finish(&run);
}

#[test]
fn two_instances_in_parallel_do_not_interfere() {
    let a = instance("par-a");
    let b = instance("par-b");
    {
        let threads: Vec<_> = [a.clone(), b.clone()]
            .into_iter()
            .enumerate()
            .map(|(i, run)| {
                std::thread::spawn(move || {
                    let node = Bridge::open(&run, "both").expect("node");
                    let mut tx = node.publisher::<MasterCommand<2>>().expect("publisher");
                    let rx = node.subscriber::<MasterCommand<2>>().expect("subscriber");
                    let marker = i as f64 + 1.0;
                    let mut received = 0;
                    for _ in 0..200 {
                        let cmd = MasterCommand::from_sample(&MasterSample::at_rest(
                            Vector::<2>::repeat(marker),
                        ));
                        tx.send(cmd).expect("send");
                        while let Some(m) = rx.receive().expect("receive") {
                            assert_eq!(m.q, [marker; 2], "a sample of the other instance arrived");
                            assert_eq!(m.seq, received);
                            received += 1;
                        }
                    }
                    assert_eq!(received, 200);
                })
            })
            .collect();
        for t in threads {
            t.join().expect("thread");
        }
    }
    finish(&a);
    finish(&b);
}

/// The error with which node `two` of `run` fails to open `second`, while node `one` holds
/// the port `first` opened; `accepted` is the panic message should `second` succeed.
fn second_port_refused<A, B>(
    run: &Instance,
    first: impl FnOnce(&Bridge) -> Result<A, BridgeError>,
    second: impl FnOnce(&Bridge) -> Result<B, BridgeError>,
    accepted: &str,
) -> BridgeError {
    let one = Bridge::open(run, "one").expect("node");
    let two = Bridge::open(run, "two").expect("node");
    let _first = first(&one).expect("the first port opens");
    let Err(err) = second(&two) else {
        panic!("{accepted}");
    };
    err
}

#[test]
fn a_second_publisher_of_a_stream_is_refused_with_the_service_named() {
    let run = instance("twopub");
    let err = second_port_refused(
        &run,
        |node| node.publisher::<SlaveState<2>>(),
        |node| node.publisher::<SlaveState<2>>(),
        "a second publisher was accepted",
    );
    assert!(
        matches!(
            err,
            BridgeError::Port {
                port: "publisher",
                ..
            }
        ),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(
        message.contains(&run.service_name("slave_state")),
        "{message}"
    );
    assert!(message.contains("exactly one publisher"), "{message}");
    finish(&run);
}

#[test]
fn a_joint_count_mismatch_is_an_explicit_type_error() {
    let run = instance("mismatch");
    let err = second_port_refused(
        &run,
        |node| node.subscriber::<MasterCommand<2>>(),
        |node| node.publisher::<MasterCommand<6>>(),
        "N = 6 opened an N = 2 service",
    );
    let message = err.to_string();
    assert!(message.contains("IncompatibleTypes"), "{message}");
    assert!(message.contains("joint count"), "{message}");
    finish(&run);
}

#[test]
fn bad_names_are_rejected_with_the_rule() {
    for bad in ["", "a/b", "a_b", "white space", &"x".repeat(65)] {
        let err = Instance::new(bad).expect_err(bad);
        assert!(err.to_string().contains("A-Z a-z 0-9"), "{err}");
    }
    let run = instance("nodename");
    assert!(matches!(
        Bridge::open(&run, &"n".repeat(300)),
        Err(BridgeError::InvalidNodeName { .. })
    ));
    finish(&run);
}

#[test]
fn unique_instances_differ() {
    let a = Instance::unique();
    let b = Instance::unique();
    assert_ne!(a.name(), b.name());
    assert!(a.name().starts_with("teleop-"));
}

#[test]
fn files_exist_while_running_and_are_gone_after() {
    let run = instance("files");
    {
        let node = Bridge::open(&run, "n").expect("node");
        let _tx = node.publisher::<SlaveState<2>>().expect("publisher");
        let _rx = node.subscriber::<SlaveState<2>>().expect("subscriber");
        let files = run.leftover_files();
        assert!(
            files.iter().any(|p| p.starts_with("/dev/shm")),
            "the check must see the live shared memory: {files:?}"
        );
        let report = run.remove().expect("remove");
        assert_eq!(
            report.files_removed, 0,
            "remove() must not touch a live instance"
        );
        assert!(!run.leftover_files().is_empty());
    }
    finish(&run);
}

const CHILD_ENV: &str = "SHM_BRIDGE_PUBLISHER_CHILD_INSTANCE";
const CHILD_SAMPLES: u64 = 300;

/// In the child process: publish `CHILD_SAMPLES` master commands once the parent's
/// subscriber is connected, then exit normally. Nothing to do in a normal test run.
#[test]
fn publishing_child() {
    in_child(CHILD_ENV, "master", |master| {
        let mut tx = master.publisher::<MasterCommand<2>>().expect("publisher");
        let ack = master.subscriber::<ForceFeedback<2>>().expect("subscriber");
        // The parent answers every sample with a feedback; wait for the first answer so that
        // no sample is sent before the parent's subscriber is connected.
        let first = MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::repeat(-1.0)));
        loop {
            tx.send_as_is(first).expect("send");
            std::thread::sleep(std::time::Duration::from_millis(1));
            if ack.receive().expect("receive").is_some() {
                break;
            }
        }
        for k in 0..CHILD_SAMPLES {
            let cmd =
                MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::repeat(k as f64)));
            tx.send(cmd).expect("send");
            // Pace the child so the parent's 256-sample queue never overflows.
            while ack.receive().expect("receive").is_none() {
                std::thread::yield_now();
            }
        }
    });
}

#[test]
fn two_processes_exchange_samples() {
    let run = instance("procs");
    {
        let controller = Bridge::open(&run, "controller").expect("node");
        let rx = controller
            .subscriber::<MasterCommand<2>>()
            .expect("subscriber");
        let mut feedback = controller
            .publisher::<ForceFeedback<2>>()
            .expect("publisher");
        let mut child = child_test("publishing_child", CHILD_ENV, &run)
            .stdout(std::process::Stdio::null())
            .spawn()
            .expect("spawn child");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let mut next = 0;
        while next < CHILD_SAMPLES {
            assert!(
                std::time::Instant::now() < deadline,
                "child stalled at sample {next}"
            );
            match rx.receive().expect("receive") {
                Some(m) if m.q == [-1.0; 2] => {
                    feedback
                        .send(ForceFeedback::from_force(&Vector::zeros()))
                        .expect("ack");
                }
                Some(m) => {
                    assert_eq!(
                        (m.seq, m.q),
                        (next, [next as f64; 2]),
                        "samples arrive intact and in order"
                    );
                    assert!(m.t_send_ns > 0);
                    next += 1;
                    feedback
                        .send(ForceFeedback::from_force(&Vector::zeros()))
                        .expect("ack");
                }
                None => std::thread::yield_now(),
            }
        }
        assert!(child.wait().expect("child exit").success());
    }
    finish(&run);
}
