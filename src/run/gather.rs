//! Joining the processes' result files into one run: the standard trace, the
//! `teleop sim` metrics (computed by the same code, [`crate::wiring::summarize`]) and the
//! latency and loss figures.
//!
//! `controller.csv` and `plant.csv` are joined on the tick index `k`: the trace row of
//! tick `k` takes `q_s` (the true state at `t_k`), the torque applied on
//! `[t_k, t_{k+1}]`, the lumped disturbance `d` and the brake from the plant (which owns
//! the brake), and `q_ref`, `d_hat` and the mode from the controller (which owns the
//! mode); `e = q_s - q_ref`. When every torque arrived in time (and no state was stale)
//! these are exactly the values `teleop sim` computes.
//!
//! A process that did not finish (killed) left its rows in `ROLE.csv.tmp`
//! ([`crate::atomic_file::read_partial`]): they are joined all the same, and
//! [`Gathered::ended_early`] says which streams end before the run's last tick.

use std::collections::HashMap;
use std::path::Path;

use crate::csv_table::Table;
use crate::scenario::{ArmDynamics, JOINTS, Scenario};
use crate::trace::TraceWriter;
use crate::wiring::{self, JoinedTick, Record, Run, SafetySummary, SimError, Summary};

/// The joined run.
pub struct Gathered<const N: usize = JOINTS> {
    /// The `teleop sim` summary of the joined ticks.
    pub summary: Summary,
    /// The joined ticks' signals, as `teleop sim` records them.
    pub record: Record<N>,
    /// Ticks of `plant.csv` joined, from tick 0 without a gap.
    pub joined_ticks: u64,
    /// Joined ticks without a controller row (skipped controller cycles).
    pub controller_rows_missing: u64,
    /// The processes whose rows end before the run's last tick, with their last tick
    /// (`None`: no row at all).
    pub ended_early: Vec<(&'static str, Option<u64>)>,
}

/// Joins `dir/controller.csv` and `dir/plant.csv`, writes the trace if asked, and computes
/// the metrics. `stopped` is why the run ended early, if it did. A tick without a
/// controller row (the controller skipped that cycle after an overrun) takes `q_ref`
/// from `master.csv` through the delay and carries `d_hat` forward; the plant rows are complete by
/// construction (the plant integrates every tick, also after a skipped cycle).
pub fn join<const N: usize, D: ArmDynamics<N>>(
    dir: &Path,
    sc: &Scenario<N, D>,
    counters: (u64, u64),
    safety: SafetySummary,
    stopped: Option<String>,
    trace: Option<&Path>,
) -> Result<Gathered<N>, String> {
    let files = Files::read(dir)?;
    let observer = sc.controller.observer_x.is_some();
    let mut trace_writer = match trace {
        Some(path) => Some(
            TraceWriter::create_with_mode(path, N, observer, true)
                .map_err(|e| format!("cannot create the trace {}.tmp: {e}", path.display()))?,
        ),
        None => None,
    };
    let joined = files.join_ticks(sc, trace_writer.as_mut())?;
    if let Some(w) = trace_writer {
        w.finish()
            .map_err(|e| format!("finishing the trace: {e}"))?;
    }
    let k = joined.ticks;
    let failure = match stopped {
        Some(why) => Some(SimError::Setup(why)),
        None if k < sc.run.ticks => Some(SimError::Setup(format!(
            "tick {k} is missing from plant.csv"
        ))),
        None => None,
    };
    let record = joined.record;
    let ended_early = files.ended_early(sc.run.ticks)?;
    let run = Run {
        record,
        torque_limit_hits: counters.0,
        controller_faults: counters.1,
        safety,
        failure,
    };
    Ok(Gathered {
        summary: wiring::summarize(sc, &run),
        record: run.record,
        joined_ticks: k,
        controller_rows_missing: joined.controller_rows_missing,
        ended_early,
    })
}

/// The processes' CSVs of one run.
struct Files {
    controller: Table,
    /// `None` when the master left no rows here (`teleop patient` whose console was
    /// lost before it handed them over).
    master: Option<Table>,
    plant: Table,
}

/// The ticks joined from tick 0 on, and what the join counted in them.
struct Joined<const N: usize> {
    record: Record<N>,
    ticks: u64,
    controller_rows_missing: u64,
}

impl Files {
    /// Reads `dir/controller.csv`, `dir/master.csv` and `dir/plant.csv` (or what a killed
    /// process left in its `.tmp`); a missing master file is `None` (the join then has
    /// no reference for a skipped controller cycle: NaN, and the run has failed anyway,
    /// its master having left no results).
    fn read(dir: &Path) -> Result<Self, String> {
        let master_csv = dir.join("master.csv");
        let master_tmp = dir.join("master.csv.tmp");
        Ok(Self {
            controller: Table::read(&dir.join("controller.csv"))?,
            master: (master_csv.exists() || master_tmp.exists())
                .then(|| Table::read(&master_csv))
                .transpose()?,
            plant: Table::read(&dir.join("plant.csv"))?,
        })
    }

    /// Joins the rows tick by tick (see [`join`]) until the first tick without a plant
    /// row, writing each joined tick to `trace` too.
    fn join_ticks<const N: usize, D>(
        &self,
        sc: &Scenario<N, D>,
        mut trace: Option<&mut TraceWriter>,
    ) -> Result<Joined<N>, String> {
        let (ctl, plant) = (&self.controller, &self.plant);
        let m_rows = self.master.as_ref().map(Table::by_tick).transpose()?;
        let m_q = match &self.master {
            Some(m) => m.cols::<N>("q_m")?,
            None => [0; N],
        };
        let c_rows = ctl.by_tick()?;
        let p_rows = plant.by_tick()?;
        let c_ref = ctl.cols::<N>("q_ref")?;
        let c_dhat = ctl.cols::<N>("d_hat")?;
        let c_mode = ctl.col("mode")?;
        let p_brake = plant.col("brake")?;
        let p_q = plant.cols::<N>("q_s")?;
        let p_tau = plant.cols::<N>("tau")?;
        let p_d = plant.cols::<N>("d")?;
        let observer = sc.controller.observer_x.is_some();
        let mut joined = Joined {
            record: Record::default(),
            ticks: 0,
            controller_rows_missing: 0,
        };
        // Before the controller's first row: no estimate, waiting.
        let mut d_hat = [0.0; N];
        let mut mode = 0u8;
        while joined.ticks < sc.run.ticks {
            let k = joined.ticks;
            let Some(p) = p_rows.get(&k) else {
                break;
            };
            let q_ref = match c_rows.get(&k) {
                Some(c) => {
                    d_hat = std::array::from_fn(|j| c[c_dhat[j]]);
                    mode = c[c_mode] as u8;
                    std::array::from_fn(|j| c[c_ref[j]])
                }
                // A skipped controller cycle: the plant held the last torque and the last
                // estimate stands.
                None => {
                    joined.controller_rows_missing += 1;
                    match &m_rows {
                        Some(rows) => delayed_master_q(sc, k, rows, m_q),
                        None => [f64::NAN; N],
                    }
                }
            };
            let tick = JoinedTick {
                q_s: std::array::from_fn(|j| p[p_q[j]]),
                q_ref,
                tau: std::array::from_fn(|j| p[p_tau[j]]),
                d: std::array::from_fn(|j| p[p_d[j]]),
                d_hat,
                mode,
                brake: p[p_brake] != 0.0,
            };
            joined.record.push_joined(&tick, observer);
            if let Some(w) = trace.as_mut() {
                tick.write(w, crate::ticks::tick_s(k, sc.run.period_ns), observer)
                    .map_err(|e| format!("writing the trace: {e}"))?;
            }
            joined.ticks += 1;
        }
        Ok(joined)
    }

    /// The processes whose rows end before tick `ticks - 1`, with their last tick. The
    /// plant integrates ticks 0..ticks, the controller and master run 0..ticks.
    fn ended_early(&self, ticks: u64) -> Result<Vec<(&'static str, Option<u64>)>, String> {
        let mut ended_early = Vec::new();
        for (role, table) in [
            ("controller", Some(&self.controller)),
            ("plant", Some(&self.plant)),
            ("master", self.master.as_ref()),
        ] {
            let Some(table) = table else {
                ended_early.push((role, None));
                continue;
            };
            let k = table.col("k")?;
            let last = table.rows().iter().map(|r| r[k] as u64).max();
            if last.is_none_or(|l| l + 1 < ticks) {
                ended_early.push((role, last));
            }
        }
        Ok(ended_early)
    }
}

/// The reference the controller would have read at tick `k`, `q_m(t_k - T(t_k))`, from
/// the master's own record (the latest tick sent by then; the master's rest before any).
fn delayed_master_q<const N: usize, D>(
    sc: &Scenario<N, D>,
    k: u64,
    m_rows: &HashMap<u64, &Vec<f64>>,
    m_q: [usize; N],
) -> [f64; N] {
    let t_ns = k as i64 * sc.run.period_ns;
    (0..=sc.newest_delayed_tick(t_ns))
        .rev()
        .find_map(|j| m_rows.get(&(j as u64)))
        .map_or(sc.master_rest.q.into(), |m| {
            std::array::from_fn(|i| m[m_q[i]])
        })
}

/// The joined record of the results in `dir` (what [`join`] computes its metrics from).
pub fn read_record<const N: usize, D: ArmDynamics<N>>(
    dir: &Path,
    sc: &Scenario<N, D>,
) -> Result<Record<N>, String> {
    join(dir, sc, (0, 0), SafetySummary::default(), None, None).map(|g| g.record)
}

/// The `teleop sim` safety summary from the controller's results, with the brake ticks
/// the plant (which owns the brake) counted.
pub fn safety_summary(
    ctl: &crate::process::report::ControllerResults,
    plant_braked_ticks: u64,
) -> SafetySummary {
    SafetySummary {
        brake_ticks: plant_braked_ticks,
        ..ctl.safety.counters.clone()
    }
}

/// `v` without the bulky `.hgrm` texts (they are in the per-process files).
pub fn without_hgrm(v: &serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(map) => Value::Object(
            map.iter()
                .filter(|(k, _)| k.as_str() != "hgrm")
                .map(|(k, v)| (k.clone(), without_hgrm(v)))
                .collect(),
        ),
        other => other.clone(),
    }
}
