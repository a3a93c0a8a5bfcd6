//! Delay emulation measured on the received stream: the delay seen by the consumer is the
//! configured one, the paper's profile switches where it should, loss and jitter follow
//! their settings, and transport anomalies are counted by sequence number.
//!
//! Time is synthetic (send stamps `k * period`, queries on a known grid), so the results
//! are exact and the tests do not depend on scheduling.

use rt_core::{DelayProfile, MasterSample, Vector};
use shm_bridge::{
    Bridge, BridgeError, DelaySchedule, DelayTable, DelayedLink, Impairment, Instance, LinkConfig,
    LinkCounters, MAX_DELAY_TABLE_ROWS, MasterCommand, Message, Publisher, Subscriber,
};

const MS: i64 = 1_000_000;
const US: i64 = 1_000;
const S: i64 = 1_000_000_000;

type Cmd = MasterCommand<2>;

fn command(seq: u64, t_send_ns: i64) -> Cmd {
    let mut m =
        MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::new(seq as f64, 0.0)));
    m.set_stamp(seq, t_send_ns);
    m
}

fn initial() -> Cmd {
    command(u64::MAX, i64::MIN)
}

fn config(
    schedule: DelaySchedule,
    impairment: Impairment,
    period_ns: i64,
    epoch_ns: i64,
) -> LinkConfig {
    LinkConfig {
        schedule,
        impairment,
        period_ns,
        epoch_ns,
    }
}

/// A 64-slot link of master commands with `config`, answering `initial()` until its first
/// sample is visible.
fn link(config: LinkConfig) -> Box<DelayedLink<Cmd, 64>> {
    Box::new(DelayedLink::new(initial(), config).expect("link"))
}

fn constant(delay_ns: i64) -> DelaySchedule {
    DelaySchedule::Profile(DelayProfile::Constant { delay_ns })
}

mod common;
use common::finish;

fn instance(test: &str) -> Instance {
    common::instance("delay", test)
}

/// The nodes `master` and `controller` of `run` and the master-command stream between
/// them. Bound as `let (_nodes, tx, rx)`, the ports drop before the nodes.
fn master_to_controller(run: &Instance) -> ((Bridge, Bridge), Publisher<Cmd>, Subscriber<Cmd>) {
    let master = Bridge::open(run, "master").expect("node");
    let controller = Bridge::open(run, "controller").expect("node");
    let tx = master.publisher().expect("publisher");
    let rx = controller.subscriber().expect("subscriber");
    ((master, controller), tx, rx)
}

#[test]
fn a_constant_delay_is_measured_within_one_period_on_the_received_stream() {
    let run = instance("const");
    {
        let (_nodes, tx, rx) = master_to_controller(&run);
        let period = MS;
        let delay = 50 * MS;
        let epoch = 1_000 * S; // an arbitrary CLOCK_MONOTONIC origin
        let mut link = link(config(constant(delay), Impairment::NONE, period, epoch));
        // The controller polls 0.3 ms after each master send, as a phase-shifted RT loop.
        let phase = 300 * US;
        let mut measured = Vec::new();
        for k in 0..500 {
            let t_send = epoch + k * period;
            tx.send_as_is(command(k as u64, t_send)).expect("send");
            assert_eq!(rx.receive_into(&mut link).expect("receive"), 1);
            let now = t_send + phase;
            let out = link.output_at(now);
            if now - epoch < delay {
                assert_eq!(
                    out.seq(),
                    u64::MAX,
                    "before D the consumer holds the initial value"
                );
            } else {
                measured.push(now - out.t_send_ns());
            }
        }
        assert_eq!(measured.len(), 450);
        for d in &measured {
            assert!(
                (delay..delay + period).contains(d),
                "measured {d} ns for D = {delay} ns"
            );
        }
        assert_eq!(
            link.counters(),
            LinkCounters {
                received: 500,
                ..LinkCounters::default()
            }
        );
    }
    finish(&run);
}

#[test]
fn the_paper_profile_switches_where_it_should() {
    let period = MS;
    let mut link = Box::new(
        DelayedLink::<Cmd, 1_300>::new(
            initial(),
            config(
                DelaySchedule::Profile(DelayProfile::PaperPiecewise),
                Impairment::NONE,
                period,
                0,
            ),
        )
        .expect("1.2 s at 1 kHz fits in 1300"),
    );
    let mut delay_at = Vec::new();
    for k in 0..=40_000 {
        let t = k * period;
        link.arrive(command(k as u64, t));
        let out = link.output_at(t);
        if t >= 600 * MS {
            delay_at.push((t, t - out.t_send_ns()));
        }
    }
    let measured = |t: i64| {
        delay_at
            .iter()
            .find(|(at, _)| *at == t)
            .map(|&(_, d)| d)
            .expect("on the grid")
    };
    // On the grid the delay is exact; T switches just after 10, 15, 25 and 30 s.
    for (t, expected) in [
        (9_999 * MS, 600 * MS),
        (10 * S, 600 * MS),
        (10 * S + MS, S),
        (15 * S, S),
        (15 * S + MS, 1_200 * MS),
        (25 * S, 1_200 * MS),
        (25 * S + MS, S),
        (30 * S, S),
        (30 * S + MS, 600 * MS),
        (40 * S, 600 * MS),
    ] {
        assert_eq!(measured(t), expected, "delay at t = {t} ns");
    }
    // When T steps up, q_m(t - T(t)) jumps back in time, as in the paper.
    let seen_at = |t: i64| t - measured(t);
    assert!(seen_at(10 * S + MS) < seen_at(10 * S));
    assert_eq!(link.counters().overflows, 0);
}

#[test]
fn a_csv_delay_table_is_followed() {
    let dir = std::env::temp_dir().join(format!("shm-bridge-delay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("delay.csv");
    std::fs::write(
        &path,
        "# t_s, delay_s\nt_s,delay_s\n0,0.020\n0.5,0.005\n1.0,0.040\n",
    )
    .expect("write");
    let table = DelayTable::load(&path).expect("valid table");
    std::fs::remove_dir_all(&dir).expect("remove temp dir");
    assert_eq!((table.len(), table.max_delay_ns()), (3, 40 * MS));

    let mut link = link(config(
        DelaySchedule::Table(Box::new(table)),
        Impairment::NONE,
        MS,
        0,
    ));
    let mut at = Vec::new();
    for k in 0..1_500 {
        link.arrive(command(k as u64, k * MS));
        let out = link.output_at(k * MS);
        at.push(if out.seq() == u64::MAX {
            -1
        } else {
            k * MS - out.t_send_ns()
        });
    }
    assert_eq!(at[19], -1, "nothing sent 20 ms before 19 ms");
    assert_eq!(at[499], 20 * MS);
    assert_eq!(at[500], 5 * MS);
    assert_eq!(at[999], 5 * MS);
    assert_eq!(at[1_000], 40 * MS);
}

#[test]
fn bad_csv_tables_are_rejected_with_line_and_rule() {
    let too_many: String = (0..=MAX_DELAY_TABLE_ROWS)
        .map(|i| format!("{i},0.1\n"))
        .collect();
    let err = DelayTable::from_csv(&too_many, "big.csv").expect_err("too many rows");
    assert!(err.to_string().contains("4097 rows, at most 4096"), "{err}");

    let err =
        DelayTable::from_csv("0,0.1\n1,0.2\n1,0.3\n", "dup.csv").expect_err("t not increasing");
    assert_eq!(
        err.to_string(),
        "delay file dup.csv, line 3: t = 1 s does not increase (previous row: 1 s)"
    );
    let err = DelayTable::from_csv("0,-0.1\n", "neg.csv").expect_err("negative delay");
    assert!(
        err.to_string()
            .contains("line 1: delay = -0.1 s is out of range"),
        "{err}"
    );
    let err = DelayTable::from_csv("t,d\n0,0.1\nx,y\n", "junk.csv").expect_err("junk row");
    assert!(err.to_string().contains("line 3: not two numbers"), "{err}");
    let err = DelayTable::from_csv("0,0.1,7\n", "three.csv").expect_err("three columns");
    assert!(
        err.to_string()
            .contains("expected two comma-separated values"),
        "{err}"
    );
    assert!(DelayTable::from_csv("# only a comment\n", "empty.csv").is_err());
    let err =
        DelayTable::load(std::path::Path::new("/nonexistent/delay.csv")).expect_err("missing file");
    assert!(
        err.to_string()
            .starts_with("delay file /nonexistent/delay.csv: cannot read it"),
        "{err}"
    );
}

#[test]
fn a_link_too_small_for_the_delay_names_the_capacity_it_needs() {
    let err = DelayedLink::<Cmd, 100>::new(
        initial(),
        config(
            DelaySchedule::Profile(DelayProfile::PaperPiecewise),
            Impairment::NONE,
            MS,
            0,
        ),
    )
    .err()
    .expect("100 slots cannot hold 1.2 s at 1 kHz");
    assert!(matches!(err, BridgeError::DelayLine(_)));
    assert!(err.to_string().contains("1205"), "{err}");
    let err = DelayedLink::<Cmd, 2_000>::new(
        initial(),
        config(
            constant(MS),
            Impairment {
                loss_rate: 1.5,
                ..Impairment::NONE
            },
            MS,
            0,
        ),
    )
    .err()
    .expect("loss rate out of range");
    assert!(err.to_string().contains("loss_rate = 1.5"), "{err}");
}

/// Runs `n` samples at 1 ms through a link with `impairment`, queried each ms; returns the
/// counters and the measured delays (query time minus send time of the output).
fn run_link(delay: i64, impairment: Impairment, n: i64) -> (LinkCounters, Vec<i64>) {
    let mut link = Box::new(
        DelayedLink::<Cmd, 256>::new(initial(), config(constant(delay), impairment, MS, 0))
            .expect("link"),
    );
    let mut measured = Vec::new();
    for k in 0..n {
        link.arrive(command(k as u64, k * MS));
        let out = link.output_at(k * MS);
        if out.seq() != u64::MAX {
            measured.push(k * MS - out.t_send_ns());
        }
    }
    (link.counters(), measured)
}

#[test]
fn the_loss_rate_is_followed_and_repeatable_with_the_seed() {
    let n = 20_000;
    let p = 0.2;
    let lossy = Impairment {
        jitter_max_ns: 0,
        loss_rate: p,
        seed: 42,
    };
    let (counters, measured) = run_link(10 * MS, lossy, n);
    let rate = counters.dropped_by_emulation as f64 / n as f64;
    let sigma = (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (rate - p).abs() < 4.0 * sigma,
        "loss rate {rate} for p = {p} (4 sigma = {})",
        4.0 * sigma
    );
    // A lost sample is not seen: the consumer holds the previous one a period longer.
    assert!(
        measured
            .iter()
            .all(|d| *d >= 10 * MS && (*d - 10 * MS) % MS == 0)
    );
    assert!(measured.iter().any(|d| *d > 10 * MS));
    assert_eq!(counters.lost, 0, "emulated loss is not a sequence gap");

    assert_eq!(
        run_link(10 * MS, lossy, n),
        (counters, measured.clone()),
        "same seed, same run"
    );
    let other = run_link(10 * MS, Impairment { seed: 43, ..lossy }, n);
    assert_ne!(other.1, measured, "another seed drops other samples");
}

#[test]
fn small_jitter_follows_its_uniform_distribution() {
    // |jitter| < period / 2: samples cannot overtake each other, so each one's own delay is
    // seen. Query every 10 us to time each sample's first appearance.
    let delay = 20 * MS;
    let jitter = 400 * US;
    let grid = 10 * US;
    let mut link = link(config(
        constant(delay),
        Impairment {
            jitter_max_ns: jitter,
            loss_rate: 0.0,
            seed: 9,
        },
        MS,
        0,
    ));
    let n = 2_000;
    let mut first_seen = vec![i64::MIN; n as usize];
    let mut now = 0;
    for k in 0..n {
        link.arrive(command(k as u64, k * MS));
        while now < (k + 1) * MS {
            let out = link.output_at(now);
            if let Some(slot) = first_seen.get_mut(out.seq() as usize)
                && *slot == i64::MIN
            {
                *slot = now;
            }
            now += grid;
        }
    }
    // Samples whose visibility falls after the last query are not seen; drop the tail.
    let own: Vec<f64> = first_seen[..(n as usize - 30)]
        .iter()
        .enumerate()
        .map(|(k, &seen)| {
            assert!(seen != i64::MIN, "sample {k} never became visible");
            (seen - k as i64 * MS) as f64
        })
        .collect();
    for d in &own {
        assert!(
            (delay - jitter) as f64 <= *d && *d < (delay + jitter + grid) as f64,
            "a sample's delay {d} ns outside D +- J"
        );
    }
    let mean = own.iter().sum::<f64>() / own.len() as f64;
    let var = own.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / own.len() as f64;
    let expected_sd = jitter as f64 / 3f64.sqrt();
    // Seen on a 10 us grid: the first query at or after visibility, on average grid/2 late.
    let expected_mean = delay as f64 + grid as f64 / 2.0;
    let mean_tolerance = 5.0 * expected_sd / (own.len() as f64).sqrt() + grid as f64;
    assert!(
        (mean - expected_mean).abs() < mean_tolerance,
        "mean {mean} ns, expected {expected_mean} +- {mean_tolerance}"
    );
    assert!(
        (var.sqrt() / expected_sd - 1.0).abs() < 0.08,
        "sd {} ns, expected {expected_sd}",
        var.sqrt()
    );
    let c = link.counters();
    assert_eq!(
        (c.overtaken, c.out_of_order, c.dropped_by_emulation),
        (0, 0, 0)
    );
}

#[test]
fn large_jitter_reorders_and_the_view_never_goes_back() {
    let delay = 20 * MS;
    let jitter = 5 * MS;
    let impairment = Impairment {
        jitter_max_ns: jitter,
        loss_rate: 0.0,
        seed: 1,
    };
    let (counters, measured) = run_link(delay, impairment, 10_000);
    assert!(
        counters.overtaken > 0,
        "5 ms jitter at 1 ms spacing must reorder"
    );
    // Bounds: the output was visible (delay >= D - J) and every sample sent before
    // now - (D + J) is visible, so the output is at most one period older than that.
    let (min, max) = (
        *measured.iter().min().expect("some"),
        *measured.iter().max().expect("some"),
    );
    assert!(
        min >= delay - jitter && max < delay + jitter + MS,
        "measured {min}..{max}"
    );
    assert!(
        min <= delay - jitter + MS && max >= delay + jitter - MS,
        "the whole range is used: {min}..{max}"
    );
    // Monotone view: the send time of the output never decreases.
    let mut link = Box::new(
        DelayedLink::<Cmd, 256>::new(initial(), config(constant(delay), impairment, MS, 0))
            .expect("link"),
    );
    let mut last = i64::MIN;
    for k in 0..5_000 {
        link.arrive(command(k as u64, k * MS));
        let t = link.output_at(k * MS).t_send_ns();
        assert!(t >= last, "the view went back in time at k = {k}");
        last = t;
    }
    assert_eq!(
        run_link(delay, impairment, 10_000),
        (counters, measured),
        "same seed, same run"
    );
}

#[test]
fn duplicates_out_of_order_and_gaps_are_counted_by_sequence_number() {
    let run = instance("seq");
    {
        let (_nodes, tx, rx) = master_to_controller(&run);
        let mut link = link(config(constant(5 * MS), Impairment::NONE, MS, 0));
        // (seq, stamp): what a misbehaving transport could deliver.
        let arrivals = [
            (0, 0),          // fresh
            (1, MS),         // fresh
            (2, 2 * MS),     // fresh
            (2, 2 * MS),     // duplicate
            (5, 5 * MS),     // fresh, 3 and 4 lost
            (4, 4 * MS),     // late: fills a gap (lost 2 -> 1), out of order
            (4, 4 * MS),     // duplicate of the late one
            (1, MS),         // duplicate
            (100, 100 * MS), // fresh, 94 lost
            (10, 10 * MS),   // too old to tell (>= 64 behind): out of order
            (101, 99 * MS),  // newer number but an older stamp: out of order
            (102, 102 * MS), // fresh
        ];
        for (seq, t) in &arrivals[..7] {
            tx.send_as_is(command(*seq, *t)).expect("send");
        }
        assert_eq!(rx.receive_into(&mut link).expect("receive"), 7);
        // The view at 4.5 ms (queried at 9.5 ms with D = 5 ms) is seq 2: the late seq 4
        // was dropped, not inserted.
        assert_eq!(link.output_at(9 * MS + MS / 2).seq(), 2);
        for (seq, t) in &arrivals[7..] {
            tx.send_as_is(command(*seq, *t)).expect("send");
        }
        assert_eq!(
            rx.receive_into(&mut link).expect("receive"),
            arrivals.len() - 7
        );
        assert_eq!(
            link.counters(),
            LinkCounters {
                received: 12,
                duplicates: 3,
                out_of_order: 3,
                lost: 1 + 94,
                ..LinkCounters::default()
            }
        );
        // Only accepted samples are in the line: at 101 ms the view is seq 100, not 101.
        assert_eq!(link.output_at(106 * MS).seq(), 100);
        assert_eq!(link.output_at(107 * MS).seq(), 102);
    }
    finish(&run);
}

/// Sequence numbers `0..n`, sent 1 ms apart from `start_ms`: a sender that starts counting.
fn send_counting_from_0(link: &mut DelayedLink<Cmd, 64>, n: u64, start_ms: i64) {
    for k in 0..n {
        link.arrive(command(k, (start_ms + k as i64) * MS));
    }
}

/// A sender restarted at `start_ms` sends `n` numbers from 0: the link counts restart
/// number `restarts` (no out-of-order, duplicate or lost sample) and shows the last one.
fn assert_restart_followed(link: &mut DelayedLink<Cmd, 64>, n: u64, start_ms: i64, restarts: u64) {
    send_counting_from_0(link, n, start_ms);
    let c = link.counters();
    assert_eq!(
        (c.restarts, c.out_of_order, c.duplicates, c.lost),
        (restarts, 0, 0, 0)
    );
    assert_eq!(link.output_at((start_ms + n as i64 - 1) * MS).seq(), n - 1);
}

#[test]
fn a_restarted_sender_is_followed_not_ignored() {
    let mut link = link(config(constant(0), Impairment::NONE, MS, 0));
    send_counting_from_0(&mut link, 500, 0);
    // The master process restarts: numbering from 0 again, on the same monotonic clock.
    assert_restart_followed(&mut link, 10, 600, 1);
    // A restart soon after the previous one (numbers still in the 64-wide window).
    assert_restart_followed(&mut link, 5, 700, 2);
    // A repeated number with an old stamp is still a duplicate, not a restart.
    link.arrive(command(2, 100 * MS));
    assert_eq!(
        (link.counters().restarts, link.counters().duplicates),
        (2, 1)
    );
    assert_eq!(link.output_at(704 * MS).seq(), 4);
}
