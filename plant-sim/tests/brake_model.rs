//! The plant's brake: the watchdog's ticks and latching, and the brake model on the
//! paper's arm (RK4 sub-steps, the brake torque and the locked-joint constraint evaluated
//! inside them): a controller that dies leaves the arm braked to rest and held.

#[path = "../../rt-core/tests/common/wild.rs"]
mod wild;

use plant_sim::brake::{
    Brake, BrakeCause, BrakeConfig, BrakeEvent, BrakeRelease, BrakeState, CommandArrival,
};
use proptest::prelude::*;
use rt_core::{Dynamics, JointState, TwoLinkArm, Vector};
use wild::wild_f64;

const DT: f64 = 1e-3;
const SUBSTEPS: usize = 4;

fn friction_brake(after: u32) -> BrakeConfig<2> {
    BrakeConfig {
        brake_after_periods: after,
        damping_nm_s_per_rad: Vector::<2>::new(60.0, 10.0),
        // Above the gravity loads (~125 and ~25 N m), as a real arm's brakes are.
        friction_nm: Vector::<2>::new(200.0, 40.0),
        lock_below_radps: 0.01,
        holding_torque_nm: Vector::<2>::repeat(f64::INFINITY),
        release: BrakeRelease::Latch,
    }
}

/// What [`Brake::on_tick`] reports when the brake engages at `tick` for `cause`.
fn engaged(tick: u64, cause: BrakeCause) -> Option<BrakeEvent> {
    Some(BrakeEvent::Engaged { tick, cause })
}

#[test]
fn engages_after_the_configured_periods_and_reports_the_tick() {
    let mut b = Brake::new(friction_brake(5)).expect("valid config");
    assert_eq!(
        b.state(),
        BrakeState::Engaged {
            since_tick: None,
            cause: BrakeCause::PowerOn
        }
    );
    // Power-on: nothing arrives, nothing changes (the arm stays held).
    assert_eq!(b.on_tick(0, CommandArrival::Nothing), None);
    assert_eq!(
        b.on_tick(1, CommandArrival::Torque),
        Some(BrakeEvent::Released { tick: 1 })
    );
    for k in 2..=10 {
        assert_eq!(b.on_tick(k, CommandArrival::Torque), None);
    }
    for k in 11..15 {
        assert_eq!(b.on_tick(k, CommandArrival::Nothing), None, "tick {k}");
    }
    assert_eq!(
        b.on_tick(15, CommandArrival::Nothing),
        engaged(15, BrakeCause::StaleCommand { missed_periods: 5 })
    );
    assert_eq!(
        b.on_tick(16, CommandArrival::Nothing),
        None,
        "reported once"
    );
    // Latched: a fresh command does not release it...
    assert_eq!(b.on_tick(17, CommandArrival::Torque), None);
    assert!(b.is_engaged());
    // ...an operator's reset does, at the next command.
    b.reset();
    assert!(b.is_engaged());
    assert_eq!(
        b.on_tick(18, CommandArrival::Torque),
        Some(BrakeEvent::Released { tick: 18 })
    );
}

#[test]
fn a_brake_request_engages_at_once_and_release_on_fresh_torque_is_opt_in() {
    let mut cfg = friction_brake(50);
    cfg.release = BrakeRelease::OnFreshTorque;
    let mut b = Brake::new(cfg).expect("valid config");
    b.on_tick(0, CommandArrival::Torque);
    assert_eq!(
        b.on_tick(1, CommandArrival::BrakeRequest),
        engaged(1, BrakeCause::Requested)
    );
    assert_eq!(b.on_tick(2, CommandArrival::BrakeRequest), None);
    assert_eq!(
        b.on_tick(3, CommandArrival::Torque),
        Some(BrakeEvent::Released { tick: 3 })
    );
}

#[test]
fn a_brake_request_during_power_on_latches() {
    let mut b = Brake::new(friction_brake(5)).expect("valid config");
    assert_eq!(
        b.on_tick(0, CommandArrival::BrakeRequest),
        engaged(0, BrakeCause::Requested)
    );
    assert_eq!(b.on_tick(1, CommandArrival::Torque), None);
    assert!(b.is_engaged());
}

#[test]
fn commanded_torque_is_ignored_while_engaged() {
    let b = Brake::new(friction_brake(1)).expect("valid config");
    let tau = b.joint_torque(
        &Vector::<2>::new(100.0, -100.0),
        &Vector::<2>::new(1.0, -0.005),
    );
    // Joint 0: -B v - F; joint 1 inside the saturation band: -B v + F v / v_lock.
    assert_eq!(tau[0], -60.0 - 200.0);
    assert!((tau[1] - (0.05 + 40.0 * 0.5)).abs() < 1e-12);
}

/// RK4 over one sub-step with the brake's torque and constraint inside each stage.
fn rk4(
    arm: &TwoLinkArm,
    brake: &Brake<2>,
    x: &JointState<2>,
    commanded: &Vector<2>,
    h: f64,
) -> JointState<2> {
    let f = |q: &Vector<2>, qd: &Vector<2>| {
        let tau = brake.joint_torque(commanded, qd);
        let qdd = brake
            .acceleration(arm, q, qd, &tau)
            .expect("the arm's inertia is positive definite");
        (*qd, qdd)
    };
    let (k1q, k1v) = f(&x.q, &x.qd);
    let (k2q, k2v) = f(&(x.q + k1q * (h / 2.0)), &(x.qd + k1v * (h / 2.0)));
    let (k3q, k3v) = f(&(x.q + k2q * (h / 2.0)), &(x.qd + k2v * (h / 2.0)));
    let (k4q, k4v) = f(&(x.q + k3q * h), &(x.qd + k3v * h));
    JointState {
        q: x.q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0),
        qd: x.qd + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0),
    }
}

struct Run {
    engaged_at: Option<u64>,
    all_locked_at: Option<u64>,
    end: JointState<2>,
    q_at_engage: Vector<2>,
    max_speed_after_lock: f64,
}

/// The arm moves under gravity compensation until the controller dies at `dies_at`;
/// the plant runs `ticks` ticks.
fn controller_dies(config: BrakeConfig<2>, qd0: Vector<2>, dies_at: u64, ticks: u64) -> Run {
    let arm = TwoLinkArm::PAPER;
    let mut brake = Brake::new(config).expect("valid config");
    let mut x = JointState {
        q: Vector::<2>::new(0.3, 0.2),
        qd: qd0,
    };
    let mut run = Run {
        engaged_at: None,
        all_locked_at: None,
        end: x,
        q_at_engage: x.q,
        max_speed_after_lock: 0.0,
    };
    for k in 0..ticks {
        let arrival = if k < dies_at {
            CommandArrival::Torque
        } else {
            CommandArrival::Nothing
        };
        if let Some(BrakeEvent::Engaged { tick, .. }) = brake.on_tick(k, arrival) {
            run.engaged_at = Some(tick);
            run.q_at_engage = x.q;
        }
        let commanded = arm.gravity(&x.q);
        for _ in 0..SUBSTEPS {
            x = rk4(&arm, &brake, &x, &commanded, DT / SUBSTEPS as f64);
            let tau = brake.joint_torque(&commanded, &x.qd);
            brake.update_locks(&arm, &x.q, &mut x.qd, &tau);
        }
        assert!(x.q.iter().chain(x.qd.iter()).all(|v| v.is_finite()));
        if run.all_locked_at.is_some() {
            run.max_speed_after_lock = run.max_speed_after_lock.max(x.qd.amax());
        } else if brake.locked().iter().all(|&l| l) {
            run.all_locked_at = Some(k);
        }
    }
    run.end = x;
    run
}

#[test]
fn a_dead_controller_leaves_the_arm_braked_to_rest_and_held() {
    let run = controller_dies(friction_brake(5), Vector::<2>::new(0.8, -1.0), 100, 2000);
    // Last command at tick 99: engaged 5 periods later.
    assert_eq!(run.engaged_at, Some(104));
    let locked = run.all_locked_at.expect("every joint locked");
    assert!(locked < 104 + 500, "locked at tick {locked}");
    // Held: no motion after the lock, against gravity, for the rest of the run.
    assert_eq!(run.max_speed_after_lock, 0.0);
    assert_eq!(run.end.qd, Vector::<2>::zeros());
    // It stopped within a short distance of where the brake engaged.
    let travel = (run.end.q - run.q_at_engage).amax();
    assert!(travel < 0.1, "travelled {travel} rad after engaging");
}

#[test]
fn viscous_damping_alone_does_not_stop_a_gravity_loaded_joint() {
    // The documented limitation of a pure -B q' brake: joint 0, already falling when the
    // brake engages, never slows into the lock band; it falls (at about G / B) until it
    // hangs near the bottom, far from where the brake engaged.
    let mut cfg = friction_brake(5);
    cfg.friction_nm = Vector::<2>::zeros();
    let run = controller_dies(cfg, Vector::<2>::new(-0.8, 0.0), 100, 1500);
    assert!(run.all_locked_at.is_none());
    let fall = run.q_at_engage[0] - run.end.q[0];
    assert!(fall > 1.0, "fell {fall} rad");
    // With a friction torque above the gravity load, the same start ends locked, close by.
    let run = controller_dies(friction_brake(5), Vector::<2>::new(-0.8, 0.0), 100, 1500);
    assert!(run.all_locked_at.is_some());
    assert!((run.end.q - run.q_at_engage).amax() < 0.1);
}

#[test]
fn a_locked_joint_slips_when_its_load_exceeds_the_holding_torque() {
    let arm = TwoLinkArm::PAPER;
    let mut cfg = friction_brake(1);
    // Joint 0 holds 50 N m: well below its ~125 N m gravity load at this pose.
    cfg.holding_torque_nm = Vector::<2>::new(50.0, f64::INFINITY);
    let mut brake = Brake::new(cfg).expect("valid config");
    let q = Vector::<2>::new(0.0, 0.0);
    let mut qd = Vector::<2>::new(0.001, 0.001);
    let n = brake.update_locks(&arm, &q, &mut qd, &Vector::<2>::zeros());
    assert_eq!(n, 1);
    assert_eq!(brake.locked(), &[false, true]);
    assert_eq!(
        qd,
        Vector::<2>::new(0.001, 0.0),
        "the slipping joint keeps its speed"
    );
}

#[test]
fn config_is_range_checked() {
    let mut c = friction_brake(1);
    c.damping_nm_s_per_rad[1] = -1.0;
    let e = Brake::new(c).unwrap_err();
    assert_eq!((e.parameter, e.joint), ("damping_nm_s_per_rad", Some(1)));
    let mut c = friction_brake(1);
    c.holding_torque_nm[0] = 0.0;
    assert_eq!(c.validate().unwrap_err().parameter, "holding_torque_nm");
    let mut c = friction_brake(1);
    c.lock_below_radps = f64::NAN;
    assert_eq!(c.validate().unwrap_err().parameter, "lock_below_radps");
}

fn wild() -> impl Strategy<Value = f64> {
    wild_f64(10.0, 3, &[f64::NAN, f64::INFINITY])
}

proptest! {
    #[test]
    fn the_brake_never_panics_and_its_torque_is_finite_for_finite_speeds(
        arrivals in prop::collection::vec(0u8..3, 1..50),
        qd in [-100.0..100.0f64, -100.0..100.0f64],
        junk in [wild(), wild(), wild(), wild()],
    ) {
        let arm = TwoLinkArm::PAPER;
        let mut b = Brake::new(friction_brake(3)).expect("valid config");
        for (k, a) in arrivals.iter().enumerate() {
            let arrival = [CommandArrival::Nothing, CommandArrival::Torque, CommandArrival::BrakeRequest][*a as usize];
            let _ = b.on_tick(k as u64, arrival);
        }
        let qd = Vector::<2>::from(qd);
        let tau = b.joint_torque(&Vector::<2>::new(1.0, 2.0), &qd);
        prop_assert!(tau.iter().all(|t| t.is_finite()));
        if b.is_engaged() {
            // The brake only ever opposes the motion.
            prop_assert!((0..2).all(|i| tau[i] * qd[i] <= 0.0));
        }
        // Non-finite inputs: no panic.
        let q = Vector::<2>::new(junk[0], junk[1]);
        let mut qd2 = Vector::<2>::new(junk[2], junk[3]);
        let _ = b.update_locks(&arm, &q, &mut qd2, &Vector::<2>::zeros());
        let _ = b.acceleration(&arm, &q, &qd2, &Vector::<2>::zeros());
    }
}
