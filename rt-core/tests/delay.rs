//! The delay line (`q_m(t - T(t))`) and the delay profiles.

mod common;

use common::Rng;
use rt_core::{CoreError, DelayLine, DelayProfile, DelaySegment, MAX_DELAY_SEGMENTS, Stamped};

const MS: i64 = 1_000_000;
const S: i64 = 1_000_000_000;

/// The brute-force answer: latest of `all` stamped <= t, else `initial`.
fn reference_answer(all: &[(i64, f64)], t: i64, initial: f64) -> f64 {
    all.iter()
        .rev()
        .find(|(ts, _)| *ts <= t)
        .map_or(initial, |(_, v)| *v)
}

#[test]
fn holds_the_initial_value_before_the_first_sample() {
    let mut line = DelayLine::<f64, 16>::new(-7.0, 10 * MS, MS).expect("capacity is enough");
    assert_eq!(line.sample_at(i64::MIN), -7.0);
    assert_eq!(line.sample_at(0), -7.0);
    line.push(5 * MS, 1.0).expect("first sample");
    assert_eq!(line.sample_at(5 * MS - 1), -7.0);
    assert_eq!(line.sample_at(5 * MS), 1.0);
}

#[test]
fn is_an_exact_sample_and_hold_of_the_delayed_master() {
    // 1 kHz samples of q_m(k) = k, constant delay 600.5 ms: q_m(t - T) is the sample at
    // floor((t - T) / 1 ms).
    let delay = 600 * MS + MS / 2;
    let mut line = DelayLine::<f64, 700>::new(-1.0, delay, MS).expect("capacity is enough");
    for k in 0..5000i64 {
        let t = k * MS;
        line.push(t, k as f64).expect("increasing");
        let query = t - delay;
        let expected = if query < 0 { -1.0 } else { (query / MS) as f64 };
        assert_eq!(line.sample_at(query), expected, "t = {t}");
    }
    assert_eq!(line.overflows(), 0);
}

#[test]
fn answers_backward_queries_after_the_delay_steps_up() {
    // The paper profile at 1 kHz: at t = 10 s + 1 ms the delay steps 0.6 s -> 1 s, the
    // query jumps back from 9.4 s to 9.001 s; later 15 s -> 1.2 s. Every answer must match
    // the brute-force sample-and-hold over all samples.
    let profile = DelayProfile::PaperPiecewise;
    const CAP: usize = 1300;
    let mut line = DelayLine::<f64, CAP>::new(f64::NAN, profile.max_delay_ns(), MS)
        .expect("capacity is enough");
    let mut all = Vec::new();
    let mut previous_query = i64::MIN;
    let mut went_back = 0;
    for k in 0..40_000i64 {
        let t = k * MS;
        let value = (k as f64 * 1e-3).sin();
        line.push(t, value).expect("increasing");
        all.push((t, value));
        let query = t - profile.delay_ns(t);
        if query < previous_query {
            went_back += 1;
        }
        previous_query = query;
        let got = line.sample_at(query);
        let want = reference_answer(&all, query, f64::NAN);
        assert!(
            got == want || (got.is_nan() && want.is_nan()),
            "t = {t}: {got} != {want}"
        );
    }
    assert_eq!(went_back, 2, "the profile steps up twice (10 s and 15 s)");
    assert_eq!(line.overflows(), 0);
    assert!(line.len() <= DelayLine::<f64, CAP>::required_capacity(profile.max_delay_ns(), MS));
}

#[test]
fn any_query_within_the_horizon_is_exact_with_jittered_stamps() {
    // Stamps at a nominal 1 ms with +-0.3 ms jitter; the line sized exactly as required.
    const CAP: usize = 105;
    let max_delay = 100 * MS;
    assert_eq!(DelayLine::<f64, CAP>::required_capacity(max_delay, MS), CAP);
    let mut line = DelayLine::<f64, CAP>::new(0.0, max_delay, MS).expect("capacity is exact");
    let mut rng = Rng::new(30);
    let mut all = Vec::new();
    for k in 1..3000i64 {
        let t = k * MS + (rng.uniform(-0.3, 0.3) * MS as f64) as i64;
        line.push(t, k as f64).expect("still increasing");
        all.push((t, k as f64));
        for _ in 0..5 {
            let query = t - (rng.uniform(0.0, 1.0) * max_delay as f64) as i64;
            assert_eq!(
                line.sample_at(query),
                reference_answer(&all, query, 0.0),
                "query {query}"
            );
        }
        assert_eq!(
            line.sample_at(t - max_delay),
            reference_answer(&all, t - max_delay, 0.0)
        );
    }
    assert_eq!(line.overflows(), 0);
}

#[test]
fn too_small_a_capacity_is_rejected_at_construction() {
    let err = DelayLine::<f64, 100>::new(0.0, 1200 * MS, MS).unwrap_err();
    assert_eq!(
        err,
        CoreError::DelayLineTooSmall {
            capacity: 100,
            required: 1205,
            max_delay_ns: 1200 * MS,
            period_ns: MS
        }
    );
    assert!(err.to_string().contains("1205"), "{err}");
    assert!(DelayLine::<f64, 1205>::new(0.0, 1200 * MS, MS).is_ok());
    assert!(DelayLine::<f64, 1204>::new(0.0, 1200 * MS, MS).is_err());
    assert!(matches!(
        DelayLine::<f64, 16>::new(0.0, -1, MS),
        Err(CoreError::InvalidDuration {
            parameter: "max_delay_ns",
            ..
        })
    ));
    assert!(matches!(
        DelayLine::<f64, 16>::new(0.0, 5, 0),
        Err(CoreError::InvalidDuration {
            parameter: "period_ns",
            ..
        })
    ));
}

#[test]
fn non_increasing_stamps_are_handed_back() {
    let mut line = DelayLine::<u32, 16>::new(0, 5 * MS, MS).expect("capacity is enough");
    line.push(10, 1).expect("first");
    assert_eq!(line.push(10, 2), Err(Stamped { t_ns: 10, value: 2 }));
    assert_eq!(line.push(3, 3), Err(Stamped { t_ns: 3, value: 3 }));
    assert_eq!(line.sample_at(100), 1);
    assert_eq!(line.len(), 1);
}

#[test]
fn denser_stamps_than_sized_for_are_counted_not_a_panic() {
    let mut line = DelayLine::<u32, 8>::new(0, 3 * MS, MS).expect("capacity is enough");
    for k in 0..100u32 {
        line.push(i64::from(k) * 1000, k).expect("increasing");
    }
    assert!(line.overflows() > 0);
    assert_eq!(line.len(), 8);
    assert_eq!(line.sample_at(99_000), 99);
    // Queries older than what is kept get the oldest kept sample, not the initial value.
    assert_eq!(line.sample_at(0), 92);
}

#[test]
fn zero_max_delay_keeps_only_the_newest() {
    let mut line = DelayLine::<u32, 8>::new(0, 0, MS).expect("capacity is enough");
    for k in 1..10u32 {
        line.push(i64::from(k) * MS, k).expect("increasing");
    }
    assert_eq!(line.len(), 1);
    assert_eq!(line.sample_at(9 * MS), 9);
}

#[test]
fn paper_profile_boundaries_are_inclusive_on_the_left_segment() {
    let p = DelayProfile::PaperPiecewise;
    let cases = [
        (i64::MIN, 600 * MS),
        (0, 600 * MS),
        (10 * S, 600 * MS),
        (10 * S + 1, 1000 * MS),
        (15 * S, 1000 * MS),
        (15 * S + 1, 1200 * MS),
        (25 * S, 1200 * MS),
        (25 * S + 1, 1000 * MS),
        (30 * S, 1000 * MS),
        (30 * S + 1, 600 * MS),
        (40 * S, 600 * MS),
        (i64::MAX, 600 * MS),
    ];
    for (t, want) in cases {
        assert_eq!(p.delay_ns(t), want, "t = {t}");
    }
    assert_eq!(p.max_delay_ns(), 1200 * MS);
    assert!(p.validate().is_ok());
}

#[test]
fn constant_and_step_profiles() {
    let c = DelayProfile::Constant { delay_ns: S };
    assert_eq!(
        (c.delay_ns(-5), c.delay_ns(5 * S), c.max_delay_ns()),
        (S, S, S)
    );
    let steps = DelayProfile::steps(&[
        DelaySegment {
            until_ns: S,
            delay_ns: 100 * MS,
        },
        DelaySegment {
            until_ns: 2 * S,
            delay_ns: 300 * MS,
        },
        DelaySegment {
            until_ns: 3 * S,
            delay_ns: 50 * MS,
        },
    ])
    .expect("valid");
    assert_eq!(steps.delay_ns(S), 100 * MS);
    assert_eq!(steps.delay_ns(S + 1), 300 * MS);
    assert_eq!(steps.delay_ns(3 * S), 50 * MS);
    assert_eq!(
        steps.delay_ns(100 * S),
        50 * MS,
        "the last segment holds after its end"
    );
    assert_eq!(steps.max_delay_ns(), 300 * MS);
}

#[test]
fn invalid_profiles_are_rejected() {
    assert!(matches!(
        DelayProfile::steps(&[]),
        Err(CoreError::DelaySegmentCount { count: 0, .. })
    ));
    let many = [DelaySegment {
        until_ns: 0,
        delay_ns: 0,
    }; MAX_DELAY_SEGMENTS + 1];
    assert!(matches!(
        DelayProfile::steps(&many),
        Err(CoreError::DelaySegmentCount { count, .. }) if count == MAX_DELAY_SEGMENTS + 1
    ));
    let unordered = [
        DelaySegment {
            until_ns: 2 * S,
            delay_ns: 0,
        },
        DelaySegment {
            until_ns: S,
            delay_ns: 0,
        },
    ];
    let err = DelayProfile::steps(&unordered).unwrap_err();
    assert!(err.to_string().contains("until_ns"), "{err}");
    let negative = [DelaySegment {
        until_ns: S,
        delay_ns: -1,
    }];
    assert!(matches!(
        DelayProfile::steps(&negative),
        Err(CoreError::InvalidDuration {
            parameter: "delay_ns",
            ..
        })
    ));
    assert!(DelayProfile::Constant { delay_ns: -1 }.validate().is_err());
}
