//! Replaying a run's timing in the simulator: `teleop sim --timing-of DIR`.
//!
//! A `teleop run` computes exactly what `teleop sim` computes, tick for tick, except where
//! the machine's timing perturbed it, and each perturbation is recorded in the results
//! directory:
//!
//! - a **skipped controller cycle**: tick `k` has no row in `controller.csv` (the pipeline
//!   was not stepped at `t_k`; the master samples it would have taken wait for the next
//!   cycle);
//! - a **stale state**: the row's `state_seq` is older than `k` (the pipeline was offered
//!   that state, or nothing new, and extrapolated);
//! - a **late torque** (`on_time` = 0 in `plant.csv`): the plant held an older command
//!   over `[t_k, t_{k+1}]` (after a stall of its own, each tick it caught up on took the
//!   command due at it, `plant_sim::drive`); `tau_seq` names the controller tick whose
//!   command it applied, which is what the replay applies, with the drive's damping
//!   `-B_d q'` added where that command was `[safety] drive_damping_after_periods` or
//!   more old (`plant_sim::drive::StaleDamping`, the plant's own computation);
//! - the controller's **overrun escalation** (`escalation` in `controller.json`, the
//!   slot of the cycle whose overrun escalated): from the next cycle that ran on, the
//!   replay requests the safe stop (`StopCause::DeadlineOverruns`) as the controller's
//!   cycle did;
//! - a **skipped master cycle**: tick `k` has no row in `master.csv` (nothing was sent;
//!   the pipeline's delay line holds or extrapolates over the gap; with
//!   `--master-mode surgeon` the master arm integrates over the gap with the feedback
//!   its last cycle read held).
//!
//! The run's master mode and contact come from its `master.json` (`mode`) and
//! `plant.json` (`contact`); the replay builds the same world (`wiring::WorldPlant`,
//! `wiring::ForceSensing`, `wiring::SimMaster`), so the force measured at each state, the
//! feedback each controller cycle forwards (the measurement of the state it used) and
//! the surgeon's arm are replayed too.
//!
//! [`Schedule`] reads these, the simulator runs the scenario under them
//! ([`crate::sim::run_with_schedule`], `replay`), and [`first_divergence`] compares the result with
//! the run's own joined record ([`crate::run::gather::read_record`]) value by value, to
//! the bit. Identical records prove that the three processes computed what the
//! simulator computes, whatever the scheduling did to them; a divergence names the first
//! tick and signal that differ.
//!
//! Two things the run does are not replayed, because they are not recorded: when each
//! master sample and each force feedback arrived (the replay offers a master sample at
//! the first controller cycle at or after its tick, and has the master read the feedback
//! of every controller cycle before its own; both delay lines key a sample by its tick
//! stamp, so only a sample later than the emulated delay would change what is read; with
//! `[delay] kind = "network"` there is no emulated delay, and a sample that reached the
//! controller after its tick's cycle shows up as a divergence) and
//! the clock readings the sample guards
//! compare: the replay stamps a master sample with its tick time and a state with the
//! time it is offered (the plant publishes a state when it has integrated up to it, so
//! a state is never old when it arrives), and a rejection in the run, which is a notice
//! of the run, shows up here as a divergence. Of the plant's brake, only the power-on
//! hold before the first command is replayed (its viscous torque, as the plant applies
//! it); a brake a fault engaged fails the run, and the replay diverges there.

use std::path::Path;

use plant_sim::brake::{Brake, BrakeConfig};
use plant_sim::drive::StaleDamping;
use plant_sim::{PlantError, lumped_disturbance};
use rt_core::pipeline::{MasterArrival, Publish, SlavePipeline, StateArrival};
use rt_core::safety::StopCause;
use rt_core::{Controller, JointState, MasterSample, Vector};

use crate::csv_table::Table;
use crate::scenario::{ArmDynamics, Scenario};
use crate::trace::TraceWriter;
use crate::wiring::{
    ContactKind, ForceSensing, JoinedTick, MasterMode, Record, Run, SafetySummary, SimError,
    SimMaster, TASK_DIM, WorldChoice, build_pipeline, build_world_plant,
};

/// `F_e` and its measurement at one tick, task frame, N.
type Forces = (Vector<TASK_DIM>, Vector<TASK_DIM>);
pub use crate::wiring::{Divergence, TimingReplay};

/// What the controller's cycle of one tick did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cycle {
    /// The cycle ran; the newest state it had was that of this tick (`None`: none yet).
    Ran {
        /// `controller.csv`'s `state_seq`.
        state_seq: Option<u64>,
    },
    /// No row: the cycle did not run, or ran before the first plant state (then it
    /// only waited, which is the same to the tracking law).
    Skipped,
}

/// The timing a run realised, per tick.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// The controller's cycle of each tick.
    pub cycles: Vec<Cycle>,
    /// The controller tick whose command the plant applied on `[t_k, t_{k+1}]`; `None`
    /// before the first command.
    pub tau_seq: Vec<Option<u64>>,
    /// Whether the master sent the sample of tick `k`.
    pub master_sent: Vec<bool>,
    /// Ticks whose applied torque did not answer the tick's own state (`plant.csv`'s
    /// `on_time` = 0: what `teleop run` counts as late torques).
    pub late_torques: u64,
    /// The grid slot of the controller cycle whose overrun escalated
    /// (`controller.json`'s `escalation.tick`), if the run escalated: every cycle that
    /// ran after it runs the safe stop. [`Schedule::load`] leaves it `None`; `teleop sim
    /// --timing-of` sets it from `controller.json`.
    pub escalation_tick: Option<u64>,
}

impl Schedule {
    /// Reads the schedule of the first `ticks` ticks from a `teleop run` results
    /// directory (`controller.csv`, `plant.csv`).
    pub fn load(dir: &Path, ticks: u64) -> Result<Self, String> {
        let ticks_usize = usize::try_from(ticks).map_err(|_| format!("{ticks} ticks"))?;
        let ctl = Table::read(&dir.join("controller.csv"))?;
        let plant = Table::read(&dir.join("plant.csv"))?;
        let (c_k, c_seq) = (ctl.col("k")?, ctl.col("state_seq")?);
        let mut cycles = vec![Cycle::Skipped; ticks_usize];
        for row in ctl.rows() {
            let k = row[c_k] as u64;
            if k < ticks {
                let seq = row[c_seq];
                cycles[k as usize] = Cycle::Ran {
                    state_seq: seq.is_finite().then_some(seq as u64),
                };
            }
        }
        let p_k = plant.col("k")?;
        let p_seq = plant.col("tau_seq").map_err(|e| {
            format!(
                "{}: {e} (recorded by a teleop older than --timing-of)",
                dir.join("plant.csv").display()
            )
        })?;
        let p_on_time = plant.col("on_time")?;
        let mut late_torques = 0;
        let mut tau_seq = vec![None; ticks_usize];
        let mut seen = vec![false; ticks_usize];
        for row in plant.rows() {
            let k = row[p_k] as u64;
            if k < ticks {
                let seq = row[p_seq];
                tau_seq[k as usize] = seq.is_finite().then_some(seq as u64);
                late_torques += u64::from(row[p_on_time] == 0.0);
                seen[k as usize] = true;
            }
        }
        if let Some(k) = seen.iter().position(|s| !s) {
            return Err(format!(
                "{} has no row for tick {k} of the {ticks} the scenario runs (a run of \
                 another duration or rate, or one that ended early)",
                dir.join("plant.csv").display()
            ));
        }
        let master = Table::read(&dir.join("master.csv"))?;
        let m_k = master.col("k")?;
        let mut master_sent = vec![false; ticks_usize];
        for row in master.rows() {
            if let Some(sent) = master_sent.get_mut(row[m_k] as usize) {
                *sent = true;
            }
        }
        Ok(Self {
            cycles,
            tau_seq,
            master_sent,
            late_torques,
            escalation_tick: None,
        })
    }

    /// Ticks without a controller row.
    pub fn skipped_cycles(&self) -> u64 {
        self.cycles.iter().filter(|c| **c == Cycle::Skipped).count() as u64
    }

    /// Rows whose state was not the tick's own.
    pub fn stale_states(&self) -> u64 {
        (0..self.cycles.len())
            .filter(|&k| matches!(self.cycles[k], Cycle::Ran { state_seq } if state_seq != Some(k as u64)))
            .count() as u64
    }

    /// Ticks the master did not send.
    pub fn skipped_master_cycles(&self) -> u64 {
        self.master_sent.iter().filter(|s| !**s).count() as u64
    }
}

/// What one controller cycle published and recorded.
#[derive(Clone, Copy)]
struct CycleOut<const N: usize> {
    publish: Publish,
    tau: Vector<N>,
    reference_q: Vector<N>,
    d_hat: Option<Vector<N>>,
    mode: u8,
}

/// The scenario in `world` under `schedule`: the controller's cycles and the plant's
/// ticks in the order their inputs allow (a cycle needs the state it used, a plant tick
/// the command it applied, from a cycle at or before its tick that may have run after
/// the plant ticks before it), then the
/// record as `teleop run` joins its CSVs ([`crate::run::gather`]): `e = q_s - q_ref` with
/// the true state; a tick without a cycle takes `q_ref` through the delay from the
/// master's samples and carries `d_hat` and the mode forward. The master's cycles that
/// ran are replayed once the controller needs their samples ([`MasterCycles`]). `CAP` is
/// the delay line's capacity.
pub(crate) fn replay<const CAP: usize, const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    world: WorldChoice,
    schedule: &Schedule,
    trace: Option<&mut TraceWriter>,
) -> Result<Run<N>, SimError> {
    if sc.faults.is_some() {
        return Err(SimError::Setup(
            "--timing-of replays scenarios without [faults] (the processes inject them \
             on their own streams, which the replay does not model)"
                .into(),
        ));
    }
    let period_ns = sc.run.period_ns;
    let dt_s = crate::ticks::period_s(period_ns);
    let ticks = schedule.cycles.len();
    let mut plant = build_world_plant(sc, world.contact)?;
    let mut sensing = ForceSensing::new(period_ns, world.contact)
        .map_err(|e| SimError::Setup(format!("force sensor: {e}")))?;
    let mut pipeline = build_pipeline::<CAP, _, _>(sc, 0)?;
    let mut masters = MasterCycles::new(sc, world.master_mode, ticks)?;
    let mut done = Replayed {
        states: vec![*plant.state()],
        forces: vec![sensing.sense(plant.disturbance(), plant.state())],
        outputs: Vec::with_capacity(ticks),
        offered_seq: None,
    };
    let mut plant_rows = Vec::with_capacity(ticks);
    let mut failure = None;
    let power_on = Brake::new(BrakeConfig::viscous(
        sc.safety.brake_after_periods,
        sc.safety.brake_damping_nm_s_per_rad,
    ))
    .map_err(|e| SimError::Setup(format!("brake: {e}")))?;
    let stale = StaleDamping::new(
        sc.safety.drive_damping_after_periods,
        sc.safety.drive_damping_nm_s_per_rad,
    )
    .map_err(|e| SimError::Setup(format!("drive: {e}")))?;
    while plant_rows.len() < ticks {
        if let Err(e) = done.run_cycles(sc, schedule, &mut pipeline, &mut masters) {
            failure = Some(SimError::Master(e));
            break;
        }
        // The next plant tick, with the command its run applied.
        let k = plant_rows.len();
        let before = done.states[k];
        let tau = match schedule.tau_seq[k] {
            // Before the first command the plant's brake holds the arm (power-on).
            None => power_on.joint_torque(&Vector::zeros(), &before.qd),
            // The drive damps a stale command, as the plant did.
            Some(j) => match done.outputs.get(j as usize) {
                Some(Some(o)) if o.publish == Publish::Torque => {
                    stale.torque(&o.tau, (k as u64).saturating_sub(j), &before.qd)
                }
                Some(_) => Vector::zeros(),
                None => {
                    return Err(SimError::Setup(format!(
                        "plant.csv tick {k} applied the command of controller tick {j}, \
                         which used a state the plant had not reached"
                    )));
                }
            },
        };
        let qdd = match plant.advance(crate::ticks::tick_s(k as u64, period_ns), &tau, dt_s) {
            Ok(qdd) => qdd,
            Err(e) => {
                failure = Some(SimError::Plant(e));
                break;
            }
        };
        plant_rows.push((
            tau,
            lumped_disturbance(&sc.arm.nominal, &before, &qdd, &tau),
        ));
        done.states.push(*plant.state());
        done.forces
            .push(sensing.sense(plant.disturbance(), plant.state()));
    }
    // The master's cycles after the last controller cycle (a skipped cycle's reference).
    if failure.is_none()
        && let Err(e) = masters.run_to(schedule, ticks as u64)
    {
        failure = Some(SimError::Master(e));
    }
    let ticks = Ticks {
        states: &done.states,
        forces: (world.contact != ContactKind::None).then_some(&done.forces[..]),
        plant_rows: &plant_rows,
        outputs: &done.outputs,
        masters: &masters.samples,
    };
    let record = joined_record(sc, &ticks, trace)?;
    let ctl = pipeline.controller();
    Ok(Run {
        record,
        torque_limit_hits: ctl.torque_limit_hits(),
        controller_faults: ctl.fault_count(),
        safety: SafetySummary::of(&pipeline),
        failure,
    })
}

/// What the replay has computed so far: `states[k]`, `forces[k]` the true state at
/// `t_k`, `F_e` and its measurement there; `outputs[k]` controller cycle `k` (`None`:
/// skipped); the newest state offered to the pipeline.
struct Replayed<const N: usize> {
    states: Vec<JointState<N>>,
    forces: Vec<Forces>,
    outputs: Vec<Option<CycleOut<N>>>,
    offered_seq: Option<u64>,
}

impl<const N: usize> Replayed<N> {
    /// Runs every controller cycle whose state exists by now: offers the master samples
    /// and the state, steps the pipeline, forwards the newest state's measured force.
    fn run_cycles<C, D: ArmDynamics<N>, const CAP: usize>(
        &mut self,
        sc: &Scenario<N, D>,
        schedule: &Schedule,
        pipeline: &mut SlavePipeline<C, D, N, CAP>,
        masters: &mut MasterCycles<N>,
    ) -> Result<(), PlantError>
    where
        C: Controller<N>,
    {
        while let Some(cycle) = schedule.cycles.get(self.outputs.len()) {
            let j = self.outputs.len() as u64;
            let Cycle::Ran { state_seq } = *cycle else {
                self.outputs.push(None);
                continue;
            };
            if state_seq.is_some_and(|s| s as usize >= self.states.len()) {
                return Ok(());
            }
            let t_ns = j as i64 * sc.run.period_ns;
            // The controller's cycle requested the safe stop on every cycle after the
            // overrun that escalated (the first request latches it).
            if schedule.escalation_tick.is_some_and(|e| j > e) {
                pipeline.request_safe_stop(StopCause::DeadlineOverruns);
            }
            masters.offer(sc, schedule, pipeline, j)?;
            if let Some(s) = state_seq
                && self.offered_seq.is_none_or(|o| s > o)
            {
                self.offered_seq = Some(s);
                let arrival = StateArrival {
                    seq: s,
                    t_send_ns: t_ns,
                    t_tick_ns: s as i64 * sc.run.period_ns,
                    state: self.states[s as usize],
                    force_n: self.forces[s as usize].1.norm(),
                };
                let _ = pipeline.offer_state(t_ns, &arrival);
            }
            let out = pipeline.step(t_ns);
            while pipeline.pop_event().is_some() {}
            if let Some(s) = state_seq {
                masters.master.forward(j, &self.forces[s as usize].1);
            }
            self.outputs.push(Some(CycleOut {
                publish: out.publish,
                tau: out.tau,
                reference_q: out.reference.q,
                d_hat: out.d_hat,
                mode: out.mode.code(),
            }));
        }
        Ok(())
    }
}

/// The master's cycles of the run, replayed in tick order ([`SimMaster`]): each cycle the
/// run's master ran (its row in `master.csv`) steps the master to its tick and reads the
/// feedback that controller cycles before it forwarded; a cycle it skipped sends nothing
/// and reads nothing, and the arm integrates over it with the feedback held.
struct MasterCycles<const N: usize> {
    master: SimMaster<N>,
    /// The sample of each master cycle replayed so far (`None`: not sent).
    samples: Vec<Option<MasterSample<N>>>,
    /// Master samples offered to the pipeline so far.
    offered: u64,
}

impl<const N: usize> MasterCycles<N> {
    fn new<D: ArmDynamics<N>>(
        sc: &Scenario<N, D>,
        mode: MasterMode,
        ticks: usize,
    ) -> Result<Self, SimError> {
        Ok(Self {
            master: SimMaster::new(sc, mode)?,
            samples: Vec::with_capacity(ticks),
            offered: 0,
        })
    }

    /// Replays the master's cycles before tick `end`.
    fn run_to(&mut self, schedule: &Schedule, end: u64) -> Result<(), PlantError> {
        while (self.samples.len() as u64) < end {
            let c = self.samples.len() as u64;
            let sample = match schedule.master_sent.get(c as usize) {
                Some(true) => Some(self.master.cycle(c)?),
                _ => None,
            };
            self.samples.push(sample);
        }
        Ok(())
    }

    /// Offers the master samples of ticks up to `j` that the master sent, at controller
    /// cycle `j`: each stamped with its tick time, as in `teleop sim` (the run's clock
    /// readings are not recorded).
    fn offer<C, D: ArmDynamics<N>, const CAP: usize>(
        &mut self,
        sc: &Scenario<N, D>,
        schedule: &Schedule,
        pipeline: &mut SlavePipeline<C, D, N, CAP>,
        j: u64,
    ) -> Result<(), PlantError>
    where
        C: Controller<N>,
    {
        self.run_to(schedule, j + 1)?;
        while self.offered <= j {
            let m = self.offered;
            self.offered += 1;
            let Some(sample) = self.samples[m as usize] else {
                continue;
            };
            let m_ns = m as i64 * sc.run.period_ns;
            let arrival = MasterArrival {
                seq: m,
                t_send_ns: m_ns,
                t_tick_ns: m_ns,
                sample,
            };
            let _ = pipeline.offer_master(j as i64 * sc.run.period_ns, &arrival);
        }
        Ok(())
    }
}

/// What the replay computed, per tick: the true states (and the forces there, with a
/// contact), the plant's rows (applied torque, `d`), the controller's cycles and the
/// master's samples.
struct Ticks<'a, const N: usize> {
    states: &'a [JointState<N>],
    forces: Option<&'a [Forces]>,
    plant_rows: &'a [(Vector<N>, Vector<N>)],
    outputs: &'a [Option<CycleOut<N>>],
    masters: &'a [Option<MasterSample<N>>],
}

/// The replay's ticks as `teleop run` joins its CSVs ([`crate::run::gather`]), written to
/// `trace` too if given; with a contact, the forces too.
fn joined_record<const N: usize, D>(
    sc: &Scenario<N, D>,
    t: &Ticks<'_, N>,
    mut trace: Option<&mut TraceWriter>,
) -> Result<Record<N>, SimError> {
    let period_ns = sc.run.period_ns;
    let observer = sc.controller.observer_x.is_some();
    let mut record = Record::default();
    let (mut d_hat, mut mode) = ([0.0; N], 0u8);
    for (k, (tau, d)) in t.plant_rows.iter().enumerate() {
        let t_ns = k as i64 * period_ns;
        let q_ref = match t.outputs.get(k).copied().flatten() {
            Some(o) => {
                d_hat = o.d_hat.map_or([f64::NAN; N], Vector::into);
                mode = o.mode;
                o.reference_q
            }
            None => skipped_reference(sc, t.masters, t_ns),
        };
        let tick = JoinedTick {
            q_s: t.states[k].q.into(),
            q_ref: q_ref.into(),
            tau: (*tau).into(),
            d: (*d).into(),
            d_hat,
            mode,
            brake: false,
        };
        record.push_joined(&tick, observer);
        if let Some((f_e, f_meas)) = t.forces.map(|f| f[k]) {
            for j in 0..TASK_DIM {
                record.f_e_n[j].push(f_e[j]);
                record.f_meas_n[j].push(f_meas[j]);
            }
        }
        if let Some(w) = trace.as_deref_mut() {
            tick.write(w, crate::ticks::tick_s(k as u64, period_ns), observer)
                .map_err(SimError::Trace)?;
        }
    }
    Ok(record)
}

/// The reference a cycle skipped at `t_ns` would have read: `q_m` of the newest master
/// tick sent at or before `t - T(t)`, or the master at rest before the first (as
/// `teleop run`'s join takes it from `master.csv`).
fn skipped_reference<const N: usize, D>(
    sc: &Scenario<N, D>,
    masters: &[Option<MasterSample<N>>],
    t_ns: i64,
) -> Vector<N> {
    (0..=sc.newest_delayed_tick(t_ns))
        .rev()
        .find_map(|m| masters.get(m as usize).copied().flatten())
        .map_or(sc.master_rest.q, |m| m.q)
}

/// The first tick and signal at which `sim` and `run` differ (bit for bit; NaN equals
/// NaN), comparing `e`, the applied torque, `d`, `d_hat` and the mode; `None` if they
/// are identical (a record that stops early differs at its first missing tick).
pub fn first_divergence<const N: usize>(run: &Record<N>, sim: &Record<N>) -> Option<Divergence> {
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    let get = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    let ticks = run.len().max(sim.len());
    for k in 0..ticks {
        if k >= run.len() || k >= sim.len() {
            return Some(Divergence {
                tick: k as u64,
                signal: "ticks".into(),
                run: run.len() as f64,
                sim: sim.len() as f64,
            });
        }
        for j in 0..N {
            let signals = [
                ("e", &run.e_rad[j], &sim.e_rad[j]),
                ("tau", &run.tau_nm[j], &sim.tau_nm[j]),
                ("d", &run.d_nm[j], &sim.d_nm[j]),
                ("d_hat", &run.d_hat_nm[j], &sim.d_hat_nm[j]),
            ];
            for (name, r, s) in signals {
                if r.is_empty() && s.is_empty() {
                    continue;
                }
                let (a, b) = (get(r, k), get(s, k));
                if !same(a, b) {
                    return Some(Divergence {
                        tick: k as u64,
                        signal: format!("{name}_{}", j + 1),
                        run: a,
                        sim: b,
                    });
                }
            }
        }
        if run.mode[k] != sim.mode[k] {
            return Some(Divergence {
                tick: k as u64,
                signal: "mode".into(),
                run: f64::from(run.mode[k]),
                sim: f64::from(sim.mode[k]),
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::JOINTS;

    fn record(ticks: usize) -> Record {
        let mut r = Record::default();
        for k in 0..ticks {
            for j in 0..JOINTS {
                r.e_rad[j].push(k as f64 * 1e-3);
                r.tau_nm[j].push(1.0);
                r.d_nm[j].push(0.5);
                r.d_hat_nm[j].push(f64::NAN);
            }
            r.mode.push(1);
            r.brake.push(false);
        }
        r
    }

    #[test]
    fn identical_records_do_not_diverge_and_nan_equals_nan() {
        assert_eq!(first_divergence(&record(5), &record(5)), None);
    }

    #[test]
    fn the_first_differing_bit_is_named() {
        let run = record(5);
        let mut sim = record(5);
        sim.tau_nm[1][3] = f64::from_bits(1.0f64.to_bits() + 1);
        sim.d_nm[0][4] = 0.0;
        let d = first_divergence(&run, &sim).expect("diverges");
        assert_eq!((d.tick, d.signal.as_str(), d.run), (3, "tau_2", 1.0));
    }

    #[test]
    fn a_shorter_record_diverges_at_its_end() {
        let d = first_divergence(&record(5), &record(3)).expect("diverges");
        assert_eq!((d.tick, d.signal.as_str()), (3, "ticks"));
    }

    #[test]
    fn a_mode_change_is_a_divergence() {
        let run = record(2);
        let mut sim = record(2);
        sim.mode[1] = 4;
        assert_eq!(
            first_divergence(&run, &sim).expect("diverges").signal,
            "mode"
        );
    }
}
