//! The world models' per-step calls allocate nothing (a counting global allocator; this
//! file is its own test binary so no other test's allocations are counted, and the count
//! is per thread so the test harness's own threads do not show up either).

use alloc_probe::allocations_on_this_thread;
use plant_sim::{
    Contact, ForceSensor, ForceSensorParams, MasterArm, NeedleInsertion, NeedleParams, Surface,
    Surgeon, SurgeonGains, TissueContact, Wall, WallLaw, Xoshiro256StarStar, contact_on_arm,
};
use rt_core::{MasterSample, TwoLinkArm, Vector};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

#[test]
fn world_steps_allocate_nothing() {
    // The counter sees this thread's allocations (so a zero below means something).
    let probe = allocations_on_this_thread();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(
        allocations_on_this_thread() > probe && v.len() == 64,
        "the counting allocator is not in use"
    );

    let arm = TwoLinkArm::PAPER;
    let surface =
        Surface::new(Vector::<2>::new(0.0, -0.27), Vector::<2>::new(0.0, 1.0)).expect("valid");
    let mut contacts = [
        TissueContact::Free,
        TissueContact::Wall(Wall::new(surface, WallLaw::SOFT_TISSUE_HUNT_CROSSLEY).expect("valid")),
        TissueContact::Needle(
            NeedleInsertion::new(surface, NeedleParams::SOFT_TISSUE).expect("valid"),
        ),
    ];
    let mut sensor = ForceSensor::new(ForceSensorParams::<2>::NANO17_LIKE, 1e-3, 1).expect("valid");
    let desired = |t: f64| MasterSample {
        q: Vector::<2>::new(-0.3 - 0.05 * t.sin(), 0.2),
        qd: Vector::<2>::new(-0.05 * t.cos(), 0.0),
        qdd: Vector::<2>::new(0.05 * t.sin(), 0.0),
    };
    let surgeon = Surgeon::new(SurgeonGains::DEFAULT, desired).expect("valid");
    let mut master = MasterArm::new(arm, surgeon, Vector::<2>::new(-0.3, 0.2)).expect("valid");
    let mut rng = Xoshiro256StarStar::seed_from_u64(3);
    let mut checksum = 0.0;
    let mut peak_force = 0.0f64;

    let before = allocations_on_this_thread();
    let mut feedback = Vector::<2>::zeros();
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let sample = master.step(t, 1e-3, &feedback).expect("finite");
        for contact in &mut contacts {
            let out = contact_on_arm(&arm, contact, &sample.q, &sample.qd);
            contact.commit(&out.tip);
            checksum += out.joint_torque_nm.sum();
            peak_force = peak_force.max(out.force_n.norm());
        }
        feedback =
            sensor.measure(&contact_on_arm(&arm, &contacts[2], &sample.q, &sample.qd).force_n);
        checksum += rng.standard_normal() * 1e-9;
    }
    let after = allocations_on_this_thread();
    assert!(checksum.is_finite());
    assert!(
        peak_force > 1.0,
        "the tip never pressed on the tissue ({peak_force} N)"
    );
    assert!(
        matches!(contacts[2], TissueContact::Needle(n) if n.phase() != plant_sim::NeedlePhase::Intact),
        "no puncture"
    );
    assert_eq!(
        after - before,
        0,
        "allocations in the world's per-step calls"
    );
}
