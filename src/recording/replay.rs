//! Replaying a recording through the controller's pipeline, offline, tick by tick.
//!
//! The pipeline is built from the recording's scenario as the controller process built
//! it (`wiring::build_pipeline`, tick 0 at the recorded `t0_ns`, the controller's delay
//! line capacity), and given the recorded inputs in their recorded order, with their
//! recorded clock readings: every master sample and plant state offered, every plant
//! brake report and safe-stop request, and each tick's step. The pipeline is a pure
//! function of these, so the same build gives back every recorded step bit for bit:
//! what it published, its mode, each torque's bits and the step's safety events. The
//! first value that differs is the divergence.
//!
//! A **what-if** replay changes the scenario first ([`Change`]): `--set` one or more
//! fields of the recorded scenario's TOML, or `--scenario` another file. The recorded
//! inputs stay as they were: the plant states are those the original torques produced,
//! so a what-if replay is open loop. It answers "what would the changed controller have
//! commanded at these inputs", and its first divergence is the first tick the change
//! affects.

use std::collections::VecDeque;
use std::path::Path;

use rt_core::pipeline::SlaveOutput;
use rt_core::safety::SafetyEvent;
use rt_core::{JointState, Vector};
use serde::Serialize;

use super::format::{Entry, Header, RecordedScenario};
use super::reader::Recording;
use crate::scenario::{self, DelayOverride, JOINTS, Overrides, ProfileChoice, Scenario};
use crate::trace::TraceWriter;
use crate::wiring::{LINK_CAPACITY, build_pipeline};

/// How a what-if replay changes the recorded scenario.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Change {
    /// None: the replay must reproduce the recording.
    #[default]
    None,
    /// `--set FIELD=VALUE`, in order: dotted TOML paths into the recorded scenario.
    Set(Vec<(String, String)>),
    /// `--scenario NAME|FILE.toml`, with the recording's overrides.
    Scenario(String),
}

/// The first recorded value the replay did not reproduce.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// The controller tick.
    pub tick: u64,
    /// What differed: `publish`, `mode`, `tau_J` (joint J, from 1) or `event`.
    pub signal: String,
    /// The recorded value, as text.
    pub recorded: String,
    /// The replayed value, as text.
    pub replayed: String,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayOutcome {
    /// Steps replayed.
    pub ticks: u64,
    /// Every step replayed matches the recording, bit for bit.
    pub identical: bool,
    /// The tick of the first mismatch (`null` when identical).
    pub first_divergence_tick: Option<u64>,
    /// The first mismatch: its tick and what differed.
    pub first_divergence: Option<Divergence>,
}

/// The scenario to replay `header`'s recording with, after `change`.
pub fn scenario_of(header: &Header, change: &Change) -> Result<Scenario, String> {
    let r = &header.scenario;
    let overrides = overrides_of(r)?;
    let sc = match change {
        Change::None => parse_recorded(r, &r.text, &overrides)?,
        Change::Set(fields) => {
            let text = set_fields(&r.text, fields)?;
            parse_recorded(r, &text, &overrides)?
        }
        Change::Scenario(name) => {
            scenario::load(name, &overrides).map_err(|e| format!("--scenario {name}: {e}"))?
        }
    };
    if sc.run.period_ns != header.period_ns {
        return Err(format!(
            "the scenario's period is {} ns; the recording's tick grid is {} ns",
            sc.run.period_ns, header.period_ns
        ));
    }
    Ok(sc)
}

fn overrides_of(r: &RecordedScenario) -> Result<Overrides, String> {
    let delay = r
        .delay
        .as_deref()
        .map(str::parse::<DelayOverride>)
        .transpose()
        .map_err(|e| format!("the recording's delay override: {e}"))?;
    let profile: ProfileChoice = r
        .safety_profile
        .parse()
        .map_err(|e| format!("the recording's safety profile: {e}"))?;
    Ok(Overrides {
        rate_hz: r.rate_hz,
        duration_s: r.duration_s,
        delay,
        safety_profile: Some(profile),
        auto_profile: None,
    })
}

fn parse_recorded(r: &RecordedScenario, text: &str, o: &Overrides) -> Result<Scenario, String> {
    scenario::parse(text, &r.origin, r.base_dir.as_deref().map(Path::new), o)
        .map_err(|e| e.to_string())
}

/// `text` with each `path = value` set: `path` is dotted (`controller.switching_gain`),
/// `value` a TOML value (`0.5`, `"sign"`, `[1.0, 2.0]`), or else taken as a string.
pub fn set_fields(text: &str, fields: &[(String, String)]) -> Result<String, String> {
    let mut doc: toml::Table =
        toml::from_str(text).map_err(|e| format!("the recorded scenario: {e}"))?;
    for (path, raw) in fields {
        let value = parse_value(raw);
        let mut keys = path.split('.').peekable();
        let mut table = &mut doc;
        let mut walked = String::new();
        while let Some(key) = keys.next() {
            if key.is_empty() {
                return Err(format!("--set {path}: empty key"));
            }
            if keys.peek().is_none() {
                table.insert(key.to_string(), value.clone());
                break;
            }
            walked = if walked.is_empty() {
                key.to_string()
            } else {
                format!("{walked}.{key}")
            };
            let next = table
                .entry(key.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = next
                .as_table_mut()
                .ok_or_else(|| format!("--set {path}: `{walked}` is a value, not a table"))?;
        }
    }
    toml::to_string(&doc).map_err(|e| format!("--set: {e}"))
}

fn parse_value(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// Replays `rec` with scenario `sc`, writing the replay's trace to `trace` if given.
pub fn replay(
    rec: &Recording<JOINTS>,
    sc: &Scenario,
    trace: Option<&mut TraceWriter>,
) -> Result<ReplayOutcome, String> {
    let mut pipeline = Box::new(
        build_pipeline::<LINK_CAPACITY, _, _>(sc, rec.header.t0_ns).map_err(|e| e.to_string())?,
    );
    let mut check = Checker::default();
    let mut trace = trace;
    let mut newest_state: Option<JointState<JOINTS>> = None;
    for &entry in &rec.entries {
        match entry {
            Entry::Master {
                now_ns, arrival, ..
            } => {
                let _ = pipeline.offer_master(now_ns, &arrival);
            }
            Entry::State {
                now_ns, arrival, ..
            } => {
                newest_state = Some(arrival.state);
                let _ = pipeline.offer_state(now_ns, &arrival);
            }
            Entry::PlantBraked {
                t_ns, plant_tick, ..
            } => pipeline.plant_braked(t_ns, plant_tick),
            Entry::SafeStop { cause, .. } => pipeline.request_safe_stop(cause),
            Entry::Step { k, t_ns, .. } => {
                let out = pipeline.step(t_ns);
                while pipeline.pop_event().is_some() {}
                check.step(k, &entry, &out);
                if let Some(w) = trace.as_deref_mut() {
                    write_row(w, sc, k, &out, newest_state.as_ref())?;
                }
            }
            Entry::Event { k, event } => check.event(k, &event),
            Entry::End { .. } => {}
        }
    }
    check.finish();
    Ok(ReplayOutcome {
        ticks: check.ticks,
        identical: check.first.is_none(),
        first_divergence_tick: check.first.as_ref().map(|d| d.tick),
        first_divergence: check.first,
    })
}

/// The safety events a step's output reports, in the order the pipeline logs them.
pub fn step_events<const N: usize>(out: &SlaveOutput<N>) -> impl Iterator<Item = SafetyEvent> {
    let plant = out.plant_transition.map(SafetyEvent::PlantState);
    let master = out.master_transition.map(SafetyEvent::Master);
    let stop = out
        .safe_stop_engaged
        .map(|cause| SafetyEvent::SafeStopEngaged {
            t_ns: out.t_ns,
            cause,
        });
    [plant, master, stop].into_iter().flatten()
}

/// Compares replayed steps and events with the recorded ones; keeps the first mismatch.
#[derive(Default)]
struct Checker {
    ticks: u64,
    first: Option<Divergence>,
    /// The replayed events of the last step not yet matched by a recorded one.
    pending: VecDeque<(u64, SafetyEvent)>,
}

impl Checker {
    fn diverge(&mut self, tick: u64, signal: &str, recorded: String, replayed: String) {
        if self.first.is_none() {
            self.first = Some(Divergence {
                tick,
                signal: signal.into(),
                recorded,
                replayed,
            });
        }
    }

    /// Compares the recorded step of tick `k` with the replayed `out` (stepped at the
    /// recorded tick time).
    fn step<const N: usize>(&mut self, k: u64, recorded: &Entry<N>, out: &SlaveOutput<N>) {
        self.unmatched_events();
        self.ticks += 1;
        let (
            Entry::Step {
                publish, mode, tau, ..
            },
            Entry::Step {
                publish: p2,
                mode: m2,
                tau: tau2,
                ..
            },
        ) = (*recorded, Entry::step(k, out))
        else {
            return;
        };
        if p2 != publish {
            self.diverge(k, "publish", publish.to_string(), p2.to_string());
        }
        if m2 != mode {
            self.diverge(k, "mode", mode.to_string(), m2.to_string());
        }
        for j in 0..N {
            if tau[j].to_bits() != tau2[j].to_bits() {
                let signal = format!("tau_{}", j + 1);
                let (r, p) = (format!("{:e}", tau[j]), format!("{:e}", tau2[j]));
                self.diverge(k, &signal, r, p);
            }
        }
        self.pending.extend(step_events(out).map(|e| (k, e)));
    }

    fn event(&mut self, k: u64, recorded: &SafetyEvent) {
        match self.pending.pop_front() {
            Some((_, replayed)) if replayed == *recorded => {}
            Some((_, replayed)) => {
                self.diverge(k, "event", format!("{recorded:?}"), format!("{replayed:?}"))
            }
            None => self.diverge(k, "event", format!("{recorded:?}"), "none".into()),
        }
    }

    fn unmatched_events(&mut self) {
        if let Some((k, replayed)) = self.pending.pop_front() {
            self.diverge(k, "event", "none".into(), format!("{replayed:?}"));
            self.pending.clear();
        }
    }

    fn finish(&mut self) {
        self.unmatched_events();
    }
}

/// One row of the replay's trace: the tick's time, the state the controller used (its
/// newest), the reference, the torque; `d` is NaN (the controller does not know the
/// plant's disturbance) and `d_hat` the observer's estimate.
fn write_row<const N: usize>(
    w: &mut TraceWriter,
    sc: &Scenario,
    k: u64,
    out: &SlaveOutput<N>,
    newest: Option<&JointState<N>>,
) -> Result<(), String> {
    let t_s = crate::ticks::tick_s(k, sc.run.period_ns);
    let q_s = out
        .state
        .map(|s| s.q)
        .or(newest.map(|s| s.q))
        .unwrap_or(out.reference.q);
    let d = Vector::<N>::repeat(f64::NAN);
    let d_hat = sc
        .controller
        .observer_x
        .map(|_| out.d_hat.unwrap_or_else(Vector::zeros));
    w.write_row(
        t_s,
        q_s.as_slice(),
        out.reference.q.as_slice(),
        out.tau.as_slice(),
        d.as_slice(),
        d_hat.as_ref().map(|v| v.as_slice()),
    )
    .map_err(|e| format!("--trace: {e}"))
}
