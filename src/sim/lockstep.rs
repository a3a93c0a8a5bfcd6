//! The lockstep loop of `teleop sim` ([`simulate`]; the module docs of [`crate::sim`] list
//! what each tick does), and the delay model's view of the master that `e_target` needs.

use plant_sim::lumped_disturbance;
use rt_core::pipeline::{MasterArrival, Publish, StateArrival};
use rt_core::{Controller, JointState, MasterSample, Vector};

use super::recorder::{Recorder, Tick};
use crate::plot::TraceBuilder;
use crate::scenario::{ArmDynamics, Scenario};
use crate::trace::TraceWriter;
use crate::wiring::{
    FaultLink, ForceSensing, Record, Run, SafetySummary, SimError, SimMaster, WorldChoice,
    build_pipeline, build_world_plant,
};

/// The lockstep loop: each tick runs the master's cycle, the controller's (offer, step,
/// forward the force feedback) and the plant's, in the processes' order.
pub(super) fn simulate<const CAP: usize, const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run<N>, SimError> {
    let period_ns = sc.run.period_ns;
    let dt_s = crate::ticks::period_s(period_ns);
    let mut plant = build_world_plant(sc, world.contact)?;
    let mut sensing = ForceSensing::new(period_ns, world.contact)
        .map_err(|e| SimError::Setup(format!("force sensor: {e}")))?;
    let mut master = SimMaster::new(sc, world.master_mode)?;
    let mut pipeline = build_pipeline::<CAP, _, _>(sc, 0)?;
    let ticks = usize::try_from(sc.run.ticks).unwrap_or(usize::MAX);
    let mut recorder = Recorder::new(sc, ticks, world.contact, trace, figures);
    let mut view = TargetView::new(sc, ticks);
    let mut link = FaultLink::<MasterArrival<N>>::new(sc.faults.as_ref());
    let state_stall = sc.faults.as_ref().and_then(|f| f.plant_state_stall);
    let mut failure = None;
    // What the plant applies: the last published torque (ZOH), zero before the first.
    let mut applied = Vector::<N>::zeros();
    // F_e and its measurement at the plant's state; the newest measurement offered.
    let mut force = sensing.sense(plant.disturbance(), plant.state());
    let mut newest_force = None;
    for k in 0..sc.run.ticks {
        let t_ns = k as i64 * period_ns;
        let t_s = crate::ticks::tick_s(k, period_ns);
        let state: JointState<N> = *plant.state();
        let sample = match master.cycle(k) {
            Ok(sample) => sample,
            Err(e) => {
                failure = Some(SimError::Master(e));
                break;
            }
        };
        let target_q = view.target(sc, k, &sample, &mut recorder.record);
        let arrival = MasterArrival {
            seq: k,
            t_send_ns: t_ns,
            t_tick_ns: t_ns,
            sample,
        };
        // Not sent or corrupted: the pipeline's guards and watchdog see to it.
        let _ = link.send(k, t_ns, t_ns, arrival);
        while let Some(arrival) = link.receive(t_ns) {
            // Rejections are counted by the pipeline.
            let _ = pipeline.offer_master(t_ns, &arrival);
        }
        if !state_stall.is_some_and(|w| w.contains(t_ns)) {
            let arrival = StateArrival {
                seq: k,
                t_send_ns: t_ns,
                t_tick_ns: t_ns,
                state,
                force_n: force.1.norm(),
            };
            let _ = pipeline.offer_state(t_ns, &arrival);
            newest_force = Some(force.1);
        }
        let out = pipeline.step(t_ns);
        if let Some(f) = &newest_force {
            master.forward(k, f);
        }
        match out.publish {
            Publish::Torque => applied = out.tau,
            // The sim has no brake physics: the drive's torque is off (see docs/safety.md).
            Publish::Brake => applied = Vector::zeros(),
            Publish::Nothing => {}
        }
        // Advance first: the first RK4 stage is the tick's true q'', which the lumped
        // disturbance needs; the row is then written from the pre-advance `state`.
        let qdd = match plant.advance(t_s, &applied, dt_s) {
            Ok(qdd) => qdd,
            Err(e) => {
                failure = Some(SimError::Plant(e));
                break;
            }
        };
        let tick = Tick {
            t_s,
            state: &state,
            out: &out,
            applied: &applied,
            d: &lumped_disturbance(&sc.arm.nominal, &state, &qdd, &applied),
            target_q: &target_q,
            force: &force,
        };
        if let Err(e) = recorder.push(&tick) {
            failure = Some(e);
            break;
        }
        force = sensing.sense(plant.disturbance(), plant.state());
        while pipeline.pop_event().is_some() {}
    }
    let ctl = pipeline.controller();
    Ok(Run {
        record: recorder.record,
        torque_limit_hits: ctl.torque_limit_hits(),
        controller_faults: ctl.fault_count(),
        safety: SafetySummary::of(&pipeline),
        failure,
    })
}

/// The delay model's view of the master (for `e_target`), independent of the pipeline:
/// the latest master tick at or before it, or the master at rest before the first; and
/// the ticks at which the delay changed or the first sample arrived.
struct TargetView<const N: usize> {
    with_target: bool,
    view_ns: i64,
    last_delay_ns: Option<i64>,
    /// `q_m` of every tick so far (only with the target).
    masters_q: Vec<Vector<N>>,
}

impl<const N: usize> TargetView<N> {
    fn new<D>(sc: &Scenario<N, D>, ticks: usize) -> Self {
        let with_target = sc.delay_change_settle_s.is_some();
        Self {
            with_target,
            view_ns: i64::MIN,
            last_delay_ns: None,
            masters_q: Vec::with_capacity(if with_target { ticks } else { 0 }),
        }
    }

    /// The target `q_m(view)` of tick `k`, whose master sample is `sample` (zero without
    /// the target); records the tick in `record.delay_changes` if the view changed so.
    fn target<D>(
        &mut self,
        sc: &Scenario<N, D>,
        k: u64,
        sample: &MasterSample<N>,
        record: &mut Record<N>,
    ) -> Vector<N> {
        let period_ns = sc.run.period_ns;
        let t_ns = k as i64 * period_ns;
        let delay_ns = sc.delay.profile.delay_ns(t_ns);
        let previous_view_ns = self.view_ns;
        self.view_ns = sc
            .delay
            .model
            .view(t_ns.saturating_sub(delay_ns), self.view_ns);
        let first_arrival = self.view_ns >= 0 && previous_view_ns < 0;
        if self.last_delay_ns.is_some_and(|d| d != delay_ns) || first_arrival {
            record.delay_changes.push(k);
        }
        self.last_delay_ns = Some(delay_ns);
        if !self.with_target {
            return Vector::zeros();
        }
        self.masters_q.push(sample.q);
        match (self.view_ns >= 0).then(|| self.view_ns.div_euclid(period_ns)) {
            Some(v) => self.masters_q.get(v as usize).copied().unwrap_or(sample.q),
            None => sc.master_rest.q,
        }
    }
}
