//! The summary of one run: what it found ([`judge`]), the joined trace and metrics
//! ([`super::gather`]), the table on stdout, the `--json` file and the `--plot` figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use shm_bridge::Instance;

use super::gather::{self, Gathered};
use super::supervisor::{Ending, Supervision};
use super::{
    EndedEarly, Outcome, ROLES, Results, RunArgs, StreamRecord, culprit, describe_ending, say,
};
use crate::process::report;
use crate::scenario::{self, ArmDynamics, DelayMode};

/// Gathers, prints and writes the summary; `true` if nothing unsafe happened and
/// nothing is missing.
pub(super) fn report<const N: usize, D: ArmDynamics<N>>(
    args: &RunArgs,
    sc: &scenario::Scenario<N, D>,
    instance: &Instance,
    out_dir: &Path,
    s: &Supervision,
    problems: &mut Vec<String>,
) -> bool {
    let results = Results::read(out_dir);
    let judged = judge(sc, s, &results);
    let mut findings = judged.findings;
    let counters = results
        .controller
        .as_ref()
        .map_or((0, 0), |c| (c.torque_limit_hits, c.controller_faults));
    let safety = results
        .controller
        .as_ref()
        .map(|c| gather::safety_summary(c, judged.plant_braked_ticks))
        .unwrap_or_default();
    let stopped = judged
        .failure_text
        .as_ref()
        .and_then(|t| t.lines().next())
        .map(|l| l.trim_start_matches("teleop run: ").to_string());
    // The joined trace is written on every ending; --plot draws from it.
    let trace_path = args
        .output
        .trace
        .clone()
        .unwrap_or_else(|| out_dir.join("trace.csv"));
    let gathered = match gather::join(
        out_dir,
        sc,
        counters,
        safety,
        stopped.clone(),
        Some(&trace_path),
    ) {
        Ok(g) => Some(g),
        Err(e) => {
            findings.push(format!("cannot join the results: {e}"));
            None
        }
    };
    let ended_early = ended_early(gathered.as_ref());
    if !ended_early.is_empty() && s.ending == Ending::Completed {
        findings.push(format!(
            "rows end early: {}",
            ended_early
                .iter()
                .map(|e| format!(
                    "{} at tick {}",
                    e.process,
                    e.last_tick.map_or("none".into(), |t| t.to_string())
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    findings.extend(problems.iter().cloned());
    let summary = Summary {
        ok: s.ending == Ending::Completed && findings.is_empty(),
        sc,
        instance,
        out_dir,
        s,
        results: &results,
        trace_path,
        gathered,
        findings,
        notices: judged.notices,
        streams: judged.streams,
        telemetry_lost: judged.telemetry_lost,
        stopped,
        ended_early,
    };
    print!("{}", summary.table());
    if let Some(path) = &args.output.json
        && let Err(e) = crate::atomic_file::write_json(path, &summary.json())
    {
        problems.push(format!("cannot write {}: {e}", path.display()));
    }
    if let Some(dir) = &args.output.plot.dir {
        match summary.figures(dir, args.output.plot.format) {
            Ok(paths) => {
                for p in paths {
                    say(format!("figure {}", p.display()));
                }
            }
            Err(e) => problems.push(format!("cannot write --plot {}: {e}", dir.display())),
        }
    }
    summary.ok && problems.is_empty()
}

/// What [`judge`] found in the supervision and the results.
struct Judged {
    /// What fails the run, first cause first.
    findings: Vec<String>,
    /// What it handled safely but reports.
    notices: Vec<String>,
    plant_braked_ticks: u64,
    streams: Vec<StreamRecord>,
    telemetry_lost: u64,
    /// How the run ended, if not completed ([`describe_ending`]).
    failure_text: Option<String>,
}

/// The findings and notices of the ending, the processes' results and the streams.
fn judge<const N: usize, D>(
    sc: &scenario::Scenario<N, D>,
    s: &Supervision,
    results: &Results,
) -> Judged {
    let period_s = sc.run.period_ns as f64 * 1e-9;
    let at = |tick: u64| format!("t = {:.3} s (tick {tick})", tick as f64 * period_s);
    let mut findings: Vec<String> = Vec::new();
    let mut notices: Vec<String> = Vec::new();
    let failure_text = describe_ending(s, results);
    if let Some(text) = failure_text.as_ref().and_then(|t| t.lines().next()) {
        findings.push(text.trim_start_matches("teleop run: ").to_string());
    }
    for (role, e) in [
        ("controller", results.controller.as_ref().err()),
        ("plant", results.plant.as_ref().err()),
        ("master", results.master.as_ref().err()),
    ] {
        if let Some(e) = e {
            findings.push(format!("the {role} left no results: {e}"));
        }
    }
    let mut plant_braked_ticks = 0;
    if let Ok(p) = &results.plant {
        plant_braked_ticks = p.brake.braked_ticks;
        if let (Some(k), Some(cause)) = (p.brake.engaged_at_tick, p.brake.cause.as_deref()) {
            let why = match (cause, p.record.failure.as_deref()) {
                ("shutdown", _) => "the plant was stopped".to_string(),
                (_, Some(f)) if f.starts_with("plant brake") => {
                    f.split_once(": ").map_or(f, |(_, why)| why).to_string()
                }
                (cause, _) => cause.to_string(),
            };
            findings.push(format!(
                "plant brake at {}: {why}; {} braked ticks",
                at(k),
                p.brake.braked_ticks
            ));
        }
        if p.torque_rejected.total > 0 {
            notices.push(format!(
                "{} torque commands rejected by the plant's guard (the previous torque held)",
                p.torque_rejected.total
            ));
        }
    }
    if let Ok(c) = &results.controller {
        if let Some(text) = c.safety.counters.following_error.describe_stop() {
            findings.push(text);
        }
        if let Some(e) = &c.escalation {
            findings.push(format!(
                "safe stop at {}: deadline overruns ({} deadlines missed; \
                 safety.escalation_periods = {})",
                at(e.tick),
                e.missed_total,
                sc.safety.escalation_periods
            ));
        }
        for e in &c.safety.events {
            if e.event.starts_with("safe stop engaged (MasterLost")
                || e.event.starts_with("safe stop engaged (Requested")
                || e.event.starts_with("plant state lost")
            {
                findings.push(format!(
                    "controller at {}: {}",
                    at(e.tick.max(0) as u64),
                    e.event
                ));
            }
        }
        let rejected = c.safety.counters.master_rejected + c.safety.counters.states_rejected;
        if rejected > 0 {
            notices.push(format!(
                "{rejected} samples rejected by the controller's guards"
            ));
        }
    }
    if let Ok(m) = &results.master
        && m.feedback_rejected.total > 0
    {
        notices.push(format!(
            "{} force-feedback samples rejected by the master's guard",
            m.feedback_rejected.total
        ));
    }
    let streams = results.streams();
    for st in &streams {
        if let Some(lost) = st.lost.filter(|l| *l > 0) {
            findings.push(format!(
                "{lost} {} samples lost in transport ({} -> {})",
                st.stream, st.from, st.to
            ));
        }
    }
    let telemetry_lost: u64 = ROLES
        .iter()
        .filter_map(|r| results.executor(r))
        .map(|e| e.telemetry_lost)
        .sum();
    if telemetry_lost > 0 {
        findings.push(format!("{telemetry_lost} telemetry rows lost"));
    }
    Judged {
        findings,
        notices,
        plant_braked_ticks,
        streams,
        telemetry_lost,
        failure_text,
    }
}

/// The processes whose rows end before the last tick.
fn ended_early<const N: usize>(gathered: Option<&Gathered<N>>) -> Vec<EndedEarly> {
    gathered.map_or_else(Vec::new, |g| {
        g.ended_early
            .iter()
            .map(|(role, last)| EndedEarly {
                process: (*role).into(),
                last_tick: *last,
            })
            .collect()
    })
}

/// Everything the table, the JSON and the figures are made of.
struct Summary<'a, const N: usize, D> {
    ok: bool,
    sc: &'a scenario::Scenario<N, D>,
    instance: &'a Instance,
    out_dir: &'a Path,
    s: &'a Supervision,
    results: &'a Results,
    trace_path: PathBuf,
    gathered: Option<Gathered<N>>,
    findings: Vec<String>,
    notices: Vec<String>,
    streams: Vec<StreamRecord>,
    telemetry_lost: u64,
    stopped: Option<String>,
    ended_early: Vec<EndedEarly>,
}

fn pct(r: Option<&report::LatencyRecord>) -> Value {
    r.map(|r| json!({"p50": r.us.p50, "p99": r.us.p99, "p999": r.us.p999, "max": r.us.max}))
        .unwrap_or(Value::Null)
}

impl<const N: usize, D> Summary<'_, N, D> {
    fn misses(&self, role: &str) -> Option<u64> {
        self.results.executor(role).map(|e| e.deadline_misses)
    }

    fn latency(&self) -> Value {
        let exec = |role: &str| self.results.executor(role);
        json!({
            "wakeup": pct(exec("controller").map(|e| &e.wakeup)),
            "compute": pct(exec("controller").map(|e| &e.compute)),
            "end_to_end": pct(self.results.plant.as_ref().ok().map(|p| &p.end_to_end)),
            // `[delay] kind = "network"` only: T(t), the age of the master sample tracked.
            "measured_delay": pct(self.results.controller.as_ref().ok().and_then(|c| c.measured_delay.as_ref())),
        })
    }

    fn samples_lost(&self) -> u64 {
        self.streams.iter().filter_map(|s| s.lost).sum::<u64>() + self.telemetry_lost
    }

    /// The summary table printed on stdout.
    fn table(&self) -> String {
        let (sc, ok, findings, notices) = (self.sc, self.ok, &self.findings, &self.notices);
        let gathered = &self.gathered;
        let exec = |role: &str| self.results.executor(role);
        let misses = |role: &str| self.misses(role);
        let plant = self.results.plant.as_ref().ok();
        let ctl = self.results.controller.as_ref().ok();
        let latency = self.latency();
        let (streams, telemetry_lost) = (&self.streams, self.telemetry_lost);
        let samples_lost = self.samples_lost();
        let mut table = String::new();
        let _ = writeln!(
            table,
            "teleop run: {}",
            if ok {
                "ok: completed, no brake, no safe stop, no sample lost".to_string()
            } else {
                format!("FAILED ({} finding(s)):", findings.len())
            }
        );
        for f in findings {
            let _ = writeln!(table, "  - {f}");
        }
        for n in notices {
            let _ = writeln!(table, "  note: {n}");
        }
        let _ = writeln!(table, "  {}", sc.safety.describe(sc.run.rate_hz));
        table.push('\n');
        if let Some(g) = &gathered {
            table.push_str(&crate::wiring::render_table(&g.summary));
        }
        let cell = |v: &Value| match v.as_f64() {
            Some(x) => format!("{x:>10.1}"),
            None => format!("{:>10}", "-"),
        };
        let _ = writeln!(
            table,
            "\n  latency (µs)              {:>10}{:>10}{:>10}{:>10}",
            "p50", "p99", "p99.9", "max"
        );
        let mut rows = vec![
            ("wake-up (controller)", "wakeup"),
            ("compute (controller)", "compute"),
            ("end-to-end (plant)", "end_to_end"),
        ];
        if sc.delay.mode == DelayMode::Network {
            rows.push(("T(t) measured (controller)", "measured_delay"));
        }
        for (label, key) in rows {
            let l = &latency[key];
            let _ = writeln!(
                table,
                "  {label:<26}{}{}{}{}",
                cell(&l["p50"]),
                cell(&l["p99"]),
                cell(&l["p999"]),
                cell(&l["max"])
            );
        }
        let show = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
        let _ = writeln!(
            table,
            "\n  deadline misses: controller {}, plant {}, master {}",
            show(misses("controller")),
            show(misses("plant")),
            show(misses("master"))
        );
        let _ = writeln!(
            table,
            "  late torques {}, stale states {}, samples lost {samples_lost} (telemetry {telemetry_lost})",
            show(plant.map(|p| p.late_torques)),
            show(ctl.map(|c| c.stale_states)),
        );
        for st in streams {
            let _ = writeln!(
                table,
                "    {:<15} sent {:>8} received {:>8} lost {:>3}  longest silence {} periods",
                st.stream,
                show(st.sent),
                show(st.received),
                show(st.lost),
                show(st.longest_silence_periods)
            );
        }
        if let Some(g) = &gathered {
            let _ = writeln!(
                table,
                "  joined {} of {} ticks; {} without a controller row (skipped cycles)",
                g.joined_ticks, sc.run.ticks, g.controller_rows_missing
            );
        }
        for role in ROLES {
            let _ = writeln!(
                table,
                "  {role:<11} {}",
                exec(role).map_or("(no results)", |e| e.rt.as_str())
            );
        }
        let _ = writeln!(
            table,
            "  instance {}, results in {}, trace {}",
            self.instance.name(),
            self.out_dir.display(),
            self.trace_path.display()
        );
        // The master link's lines when the run had gateways (none without zenoh).
        #[cfg(feature = "zenoh")]
        table.push_str(&crate::gateway::summary::table_lines(self.out_dir));
        table
    }

    /// The `--json` summary: the gathered metrics plus the run's own figures.
    fn json(&self) -> Value {
        let (s, sc, instance, results) = (self.s, self.sc, self.instance, self.results);
        let gathered = &self.gathered;
        let misses = |role: &str| self.misses(role);
        let plant = results.plant.as_ref().ok();
        let ctl = results.controller.as_ref().ok();
        let (streams, telemetry_lost) = (&self.streams, self.telemetry_lost);
        let mut out = match gathered.as_ref().map(|g| serde_json::to_value(&g.summary)) {
            Some(Ok(Value::Object(m))) => m,
            _ => serde_json::Map::new(),
        };
        let outcome = Outcome {
            ok: self.ok,
            ending: format!("{:?}", s.ending),
            failed_process: culprit(s, results).map(|(i, _)| s.children[i].role.to_string()),
            reason: self.stopped.clone(),
            findings: self.findings.clone(),
            notices: self.notices.clone(),
            ended_early: self.ended_early.clone(),
        };
        out.insert(
            "safety_profile".into(),
            sc.safety.describe(sc.run.rate_hz).into(),
        );
        out.insert("latency_us".into(), self.latency());
        out.insert("deadline_misses".into(), json!(misses("controller")));
        out.insert(
        "deadline_misses_by_process".into(),
        json!({"controller": misses("controller"), "plant": misses("plant"), "master": misses("master")}),
    );
        out.insert("samples_lost".into(), self.samples_lost().into());
        out.insert("telemetry_lost".into(), telemetry_lost.into());
        out.insert("streams".into(), json!(streams));
        out.insert("late_torques".into(), json!(plant.map(|p| p.late_torques)));
        out.insert("plant_brake".into(), json!(plant.map(|p| &p.brake)));
        out.insert(
            "escalation".into(),
            json!(ctl.and_then(|c| c.escalation.as_ref())),
        );
        if let Some(g) = &gathered {
            out.insert(
                "controller_rows_missing".into(),
                g.controller_rows_missing.into(),
            );
            out.insert("joined_ticks".into(), g.joined_ticks.into());
        }
        out.insert("stale_states".into(), json!(ctl.map(|c| c.stale_states)));
        out.insert("instance".into(), instance.name().into());
        out.insert(
            "results_dir".into(),
            self.out_dir.display().to_string().into(),
        );
        out.insert("trace".into(), self.trace_path.display().to_string().into());
        let processes: serde_json::Map<String, Value> = s
            .children
            .iter()
            .map(|c| {
                let results = match c.role {
                    "controller" => json!(results.controller.as_ref().ok()),
                    "plant" => json!(results.plant.as_ref().ok()),
                    _ => json!(results.master.as_ref().ok()),
                };
                (
                    c.role.to_string(),
                    json!({
                        "pid": c.pid,
                        "status": c.describe(),
                        "exit_code": c.status.and_then(|s| s.code()),
                        "results": gather::without_hgrm(&results),
                    }),
                )
            })
            .collect();
        out.insert("processes".into(), Value::Object(processes));
        #[cfg(feature = "zenoh")]
        out.extend(crate::gateway::summary::json_fields(self.out_dir));
        out.insert("outcome".into(), json!(outcome));
        Value::Object(out)
    }

    /// The `--plot` figures in `dir`; their paths.
    fn figures(
        &self,
        dir: &Path,
        format: crate::plot::ImageFormat,
    ) -> Result<Vec<PathBuf>, crate::plot::PlotError> {
        let sc = self.sc;
        let exec = |role: &str| self.results.executor(role);
        let plant = self.results.plant.as_ref().ok();
        let period_us = sc.run.period_ns as f64 * 1e-3;
        let hgrm =
            |r: Option<&report::LatencyRecord>| r.map_or(Value::Null, |r| json!({"hgrm": r.hgrm}));
        let wake = hgrm(exec("controller").map(|e| &e.wakeup));
        let comp = hgrm(exec("controller").map(|e| &e.compute));
        let e2e = hgrm(plant.map(|p| &p.end_to_end));
        let ctl = self.results.controller.as_ref().ok();
        let delay = hgrm(ctl.and_then(|c| c.measured_delay.as_ref()));
        let latencies = [
            ("wake-up (controller)", &wake),
            ("compute (controller)", &comp),
            ("end-to-end (plant)", &e2e),
        ];
        let mut written = write_run_figures(
            dir,
            format,
            &sc.name,
            Some(self.trace_path.as_path()).filter(|_| self.gathered.is_some()),
            &latencies,
            period_us,
        )?;
        // T(t) is not held to the period: its own figure, without the deadline line.
        if let Some(text) = delay["hgrm"].as_str() {
            let label = "T(t) measured (controller)";
            let curve = crate::plot::hgrm::parse_hgrm(text, label, label, 1.0)?;
            let path = dir.join(format!("measured_delay.{}", format.extension()));
            crate::plot::latency::write_curves_plot(
                &[curve],
                None,
                &format!("{}: delay T(t) the controller tracked under", sc.name),
                &path,
                format,
            )?;
            written.push(path);
        }
        Ok(written)
    }
}

/// The figures of `teleop run --plot`: the trace's Section IV figures (when the run's
/// trace could be joined) and the latency percentile figure from the processes' `.hgrm`
/// histograms (values in µs).
fn write_run_figures(
    dir: &Path,
    format: crate::plot::ImageFormat,
    title: &str,
    trace: Option<&Path>,
    latencies: &[(&str, &Value)],
    period_us: f64,
) -> Result<Vec<PathBuf>, crate::plot::PlotError> {
    use crate::plot::{self, FigureOptions};
    let mut written = Vec::new();
    if let Some(path) = trace {
        let trace = plot::read_trace(path)?;
        written.extend(plot::write_trace_figures(
            &trace,
            dir,
            &FigureOptions::new(title).format(format),
        )?);
    }
    let curves = latencies
        .iter()
        .filter_map(|(label, record)| {
            let text = record["hgrm"].as_str()?;
            Some(plot::hgrm::parse_hgrm(text, label, label, 1.0))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !curves.is_empty() {
        let path = dir.join(format!("latency.{}", format.extension()));
        plot::latency::write_curves_plot(
            &curves,
            Some(period_us),
            &format!("{title}: latency of teleop run"),
            &path,
            format,
        )?;
        written.push(path);
    }
    Ok(written)
}
