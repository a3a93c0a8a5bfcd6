//! The plant's per-step path (integration, disturbances, table sampling) allocates
//! nothing, so a real-time plant process can run it: a counting global allocator watches
//! many steps on this thread (its own test binary; the count is per thread, so the test
//! harness's other threads cannot mask or fake a result).

use alloc_probe::allocations_on_this_thread;

use plant_sim::{
    DisturbanceSum, DisturbanceTerm, Friction, MasterTrajectory, Plant, SineTrajectory, Sinusoid,
    TableTrajectory, lumped_disturbance,
};
use rt_core::{Dynamics, JointState, TwoLinkArm, Vector};

#[path = "common/arm.rs"]
mod arm;

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

#[test]
fn plant_steps_and_trajectory_samples_allocate_nothing() {
    let world = DisturbanceSum::from_terms([
        DisturbanceTerm::PaperEq46,
        DisturbanceTerm::Sinusoid(Sinusoid {
            amplitude_nm: Vector::<2>::new(1.0, 2.0),
            frequency_hz: 5.0,
            phase_rad: 0.0,
        }),
        DisturbanceTerm::Friction(Friction {
            viscous_nm_s_per_rad: Vector::<2>::new(0.3, 0.3),
            coulomb_nm: Vector::<2>::new(0.5, 0.5),
            velocity_scale_rad_s: 0.01,
        }),
    ])
    .expect("three terms");
    let mut plant = Plant::new(
        TwoLinkArm::PAPER,
        world,
        JointState::at_rest(Vector::zeros()),
        4,
    )
    .expect("valid");
    let times: Vec<f64> = (0..2000).map(|k| k as f64 * 0.01).collect();
    let positions = times
        .iter()
        .map(|t| Vector::<2>::new(t.sin(), t.cos()))
        .collect();
    let table = TableTrajectory::from_samples(times, positions).expect("valid");
    let sine = SineTrajectory::paper();

    let before = allocations_on_this_thread();
    let mut checksum = 0.0;
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        let m = table.sample(t);
        let s = sine.sample(t);
        let state = *plant.state();
        let tau = TwoLinkArm::PAPER.gravity(&state.q) + (m.q - state.q) * 50.0 - state.qd * 5.0;
        let qdd = plant.advance(t, &tau, 1e-3).expect("finite");
        let d = lumped_disturbance(&TwoLinkArm::PAPER, &state, &qdd, &tau);
        checksum += d[0] + s.qdd[1];
    }
    let after = allocations_on_this_thread();
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "allocations in 20 000 plant steps");
    // The counter is live: a real allocation is seen.
    std::hint::black_box(Vec::<u8>::with_capacity(8));
    assert!(allocations_on_this_thread() > after);
}

/// The same for the 6-joint world plant of `puma560-smc-dob` (the PUMA 560's
/// `SerialChain<6>` under the scenario's disturbance), stepped as the plant process steps
/// it, with the lumped disturbance the plant records.
#[test]
fn the_6_joint_world_plant_steps_allocate_nothing() {
    use teleop::scenario::Overrides;
    use teleop::wiring::{ContactKind, ForceSensing, build_world_plant};
    let sc = arm::puma560_scenario(&Overrides::simulated());
    let mut plant = build_world_plant(&*sc, ContactKind::None).expect("valid");
    let mut sensing = ForceSensing::new(sc.run.period_ns, ContactKind::None).expect("valid");
    let dt = sc.run.period_ns as f64 * 1e-9;
    let before = allocations_on_this_thread();
    let mut checksum = 0.0;
    for k in 0..4000 {
        let t = k as f64 * dt;
        let state = *plant.state();
        // Gravity compensation on the nominal model: the heavier true arm sinks slowly.
        let tau = sc.arm.nominal.gravity(&state.q);
        let qdd = plant.advance(t, &tau, dt).expect("finite");
        let d = lumped_disturbance(&sc.arm.nominal, &state, &qdd, &tau);
        let (f_e, _) = sensing.sense(plant.disturbance(), plant.state());
        checksum += d[1] + f_e[0];
    }
    let after = allocations_on_this_thread();
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "allocations in 4000 6-joint plant steps");
}
