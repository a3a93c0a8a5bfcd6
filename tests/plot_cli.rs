//! `teleop plot` and `teleop compare` end to end: files appear, parse as SVG/PNG and hold
//! the expected series; bad input exits with 2 and a message naming line and column.
mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::text::assert_contains;
use common::{
    SECTION_IV_FIGURES, Scratch, arg, read_png, read_svg, scratch, teleop_exit_2, teleop_ok,
};

/// The arguments of `teleop {command} {inputs..} --out {out} {extra..}`.
fn args<'a>(
    command: &'a str,
    inputs: &[&'a Path],
    out: &'a Path,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![command];
    args.extend(inputs.iter().map(|p| arg(p)));
    args.extend(["--out", arg(out)]);
    args.extend(extra);
    args
}

/// 2 s at 1 kHz, 2 joints; `dob` adds the d_hat columns; an extra `f_z` column rides along;
/// one torque spike at the second tick like the master start in the paper's runs.
fn write_trace(path: &Path, dob: bool, chatter: f64) {
    let mut s = String::from("t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2");
    if dob {
        s.push_str(",d_hat_1,d_hat_2");
    }
    s.push_str(",f_z\n");
    for i in 0..2000 {
        let t = i as f64 * 1e-3;
        let q_ref = 0.5 * (t - 0.6).max(0.0).sin();
        let q_s = q_ref + 0.01 * (3.0 * t).sin();
        let sw = if i % 2 == 0 { chatter } else { -chatter };
        let tau = if i == 1 { 1300.0 } else { 60.0 * t.cos() + sw };
        let d = (std::f64::consts::PI * t).sin();
        let mut row = vec![t, q_s, 0.8 * q_s, q_ref, 0.8 * q_ref, tau, 0.5 * tau, d, d];
        if dob {
            row.extend([d * 0.9, d * 0.9]);
        }
        row.push(2.0 * t);
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// A trace and its figures, from [`plot_a_trace`].
struct Plotted {
    /// Removed when the test ends.
    _dir: Scratch,
    csv: PathBuf,
    out: PathBuf,
    /// `teleop plot`'s output; it succeeded.
    output: Output,
}

/// A [`write_trace`] trace (`dob`, `chatter`) written as `trace` into a scratch directory
/// `tag`, and `teleop plot` of it with `extra` into the directory's `fig`, which must succeed.
fn plot_a_trace(tag: &str, trace: &str, dob: bool, chatter: f64, extra: &[&str]) -> Plotted {
    let dir = scratch(tag);
    let (csv, out) = (dir.join(trace), dir.join("fig"));
    write_trace(&csv, dob, chatter);
    let output = teleop_ok(&args("plot", &[&csv], &out, extra));
    Plotted {
        _dir: dir,
        csv,
        out,
        output,
    }
}

#[test]
fn plot_writes_every_section_iv_figure_as_well_formed_svg() {
    let plotted = plot_a_trace("svg", "exp3.csv", true, 0.2, &["--column", "f_z"]);
    let out = &plotted.out;
    for j in 1..=2 {
        for kind in SECTION_IV_FIGURES {
            let svg = read_svg(&out.join(format!("joint{j}_{kind}.svg")));
            assert!(
                svg.has_text("exp3"),
                "joint{j}_{kind}: title lacks the scenario name"
            );
            assert!(
                svg.has_text("Time t [s]"),
                "joint{j}_{kind}: no time axis label"
            );
        }
        let tracking = read_svg(&out.join(format!("joint{j}_tracking.svg")));
        assert_eq!(tracking.data_lines(), 2, "master and slave");
        assert!(tracking.has_text("master, delayed: q_ref = q_m(t − T)"));
        assert!(tracking.has_text("slave: q_s"));
        assert!(tracking.has_text("[rad]"));

        let dist = read_svg(&out.join(format!("joint{j}_disturbance.svg")));
        assert_eq!(dist.data_lines(), 2);
        assert!(dist.has_text("disturbance d") && dist.has_text("DOB estimate d_hat"));
        assert!(dist.has_text("[Nm]"));

        let torque = read_svg(&out.join(format!("joint{j}_torque.svg")));
        assert!(
            torque.has_text("off scale"),
            "the 1300 Nm spike must be named, not hidden"
        );
        assert!(torque.has_text("zoom"));
        let zoom = read_svg(&out.join(format!("joint{j}_torque_zoom.svg")));
        assert!(
            zoom.has_text("1.50–1.70 s"),
            "default zoom: 0.2 s at 3/4 of the run"
        );
        assert!(!zoom.has_text("off scale"));
    }
    let extra = read_svg(&out.join("column_f_z.svg"));
    assert_eq!(extra.data_lines(), 1);
    let listed = String::from_utf8(plotted.output.stdout).unwrap();
    assert_eq!(
        listed.lines().count(),
        13,
        "12 joint figures + 1 column figure"
    );
}

#[test]
fn without_an_observer_there_are_no_dob_figures() {
    let plotted = plot_a_trace(
        "smc",
        "exp2.csv",
        false,
        7.0,
        &["--title", "Exp. 2 (SMC, β = 7)", "--zoom", "1.0:1.05"],
    );
    let (csv, out) = (&plotted.csv, &plotted.out);
    assert!(out.join("joint1_torque.svg").exists());
    assert!(!out.join("joint1_disturbance.svg").exists());
    assert!(!out.join("joint1_dob_error.svg").exists());
    let zoom = read_svg(&out.join("joint1_torque_zoom.svg"));
    assert!(zoom.has_text("Exp. 2 (SMC, β = 7)"));
    let err = teleop_exit_2(&args("plot", &[csv], out, &["--column", "f_x"]));
    assert_contains(&err, "column = `f_x`");
    assert_contains(&err, "f_z");
    assert!(zoom.has_text("1.00–1.05 s"));
    // 50 ticks held for one tick each: a staircase of about 2 points per tick.
    let longest = zoom.polylines.iter().max().copied().unwrap_or(0);
    assert!(
        (95..=110).contains(&longest),
        "staircase of 51 samples, got {longest} points"
    );
}

#[test]
fn png_output_is_a_real_png() {
    let plotted = plot_a_trace("png", "run.csv", true, 0.2, &["--format", "png"]);
    let out = &plotted.out;
    let png = read_png(&out.join("joint1_tracking.png"));
    assert!(
        png.len() > 20_000,
        "a 1440x810 figure with text, got {} bytes",
        png.len()
    );
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1440, 810));
    assert!(!out.join("joint1_tracking.svg").exists());
}

#[test]
fn compare_overlays_runs_on_one_figure() {
    let dir = scratch("compare");
    let (a, b) = (dir.join("smc.csv"), dir.join("smcdob.csv"));
    write_trace(&a, false, 7.0);
    write_trace(&b, true, 0.2);
    let out = dir.join("fig");
    teleop_ok(&args(
        "compare",
        &[&a, &b],
        &out,
        &[
            "--quantity",
            "tau",
            "--joint",
            "2",
            "--labels",
            "SMC β = 7,SMC-DOB δ = 0.2",
        ],
    ));
    let svg = read_svg(&out.join("compare_joint2_tau.svg"));
    assert!(svg.has_text("SMC β = 7") && svg.has_text("SMC-DOB δ = 0.2"));
    let zoom = read_svg(&out.join("compare_joint2_tau_zoom.svg"));
    assert_eq!(zoom.data_lines(), 2);

    let err = teleop_exit_2(&args(
        "compare",
        &[&a, &b],
        &out,
        &["--quantity", "dob_error"],
    ));
    assert_contains(&err, "smc");
    assert_contains(&err, "d_hat");

    teleop_exit_2(&args("compare", &[&a], &out, &["--labels", "x,y"]));
}

#[test]
fn malformed_traces_name_file_line_and_column() {
    let dir = scratch("bad");
    let out = dir.join("fig");
    let cases: [(&str, &str, &str); 5] = [
        (
            "missing.csv",
            "t,q_s_1,q_ref_1,d_1\n0,0,0,0\n",
            ":1: missing column `tau_1`",
        ),
        (
            "cell.csv",
            "t,q_s_1,q_ref_1,tau_1,d_1\n0,0,0,0,0\n0.001,0,0,1.5x,0\n",
            ":3: column `tau_1`: `1.5x` is not a number",
        ),
        (
            "fields.csv",
            "t,q_s_1,q_ref_1,tau_1,d_1\n0,0,0,0,0\n0.001,0,0,0\n",
            ":3: 4 fields, but the header (line 1) has 5 columns",
        ),
        ("empty.csv", "", ":1: the file has no header"),
        (
            "time.csv",
            "t,q_s_1,q_ref_1,tau_1,d_1\n0,0,0,0,0\n0,0,0,0,0\n",
            ":3: column `t`: t = 0 s does not come after",
        ),
    ];
    for (name, content, want) in cases {
        let path = dir.join(name);
        std::fs::write(&path, content).unwrap();
        let err = teleop_exit_2(&args("plot", &[&path], &out, &[]));
        assert!(
            err.contains(&format!("{name}{want}")),
            "{name}: got `{err}`"
        );
    }
    assert!(!out.exists(), "nothing is written for bad input");
}

#[test]
fn hgrm_files_plot_against_the_deadline() {
    let dir = scratch("hgrm");
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    for i in 0..100_000u64 {
        h.record(10_000 + (i % 1000) * 10 + if i % 50_000 == 0 { 300_000 } else { 0 })
            .unwrap();
    }
    let file = dir.join("wakeup.hgrm");
    let mut text = Vec::new();
    teleop::plot::hgrm::write_hgrm(&h, &mut text).unwrap();
    std::fs::write(&file, text).unwrap();
    let out = dir.join("fig");
    teleop_ok(&[
        "plot",
        "--hgrm",
        arg(&file),
        "--deadline-us",
        "250",
        "--out",
        arg(&out),
    ]);
    let svg = read_svg(&out.join("latency.svg"));
    for tick in ["0%", "90%", "99%", "99.9%", "99.99%"] {
        assert!(
            svg.texts.iter().any(|t| t == tick),
            "tick {tick} missing: {:?}",
            svg.texts
        );
    }
    assert!(svg.has_text("deadline: control period 250 µs"));
    assert!(svg.has_text("wakeup: median"));
    assert!(
        svg.has_text("over the deadline"),
        "the 310 µs outliers miss a 250 µs deadline"
    );
    assert!(svg.has_text("Latency [µs]"));
}
