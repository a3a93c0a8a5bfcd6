//! `teleop latency --plot`: the percentile figure of a short run, with both distributions,
//! the period drawn as the deadline and clamped samples named in the legend; the progress
//! line of a longer run on a terminal.
mod common;

use std::path::Path;
use std::process::Output;

use common::{arg, on_a_terminal, read_png, read_svg, scratch, stderr, teleop_exit_2, teleop_ok};

/// First two colours of the plot palette: wake-up lateness, then compute time.
const WAKEUP: &str = "#0072B2";
const COMPUTE: &str = "#D55E00";
/// The deadline's colour.
const DEADLINE: &str = "#C80000";

/// `teleop latency` for 0.3 s at 1 kHz (no DMA latency request), plotting to `out`, with
/// `extra` arguments; it must succeed.
fn latency_plot(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "latency",
        "--rate-hz",
        "1000",
        "--duration",
        "0.3",
        "--no-dma-latency",
        "--plot",
        arg(out),
    ];
    args.extend(extra);
    teleop_ok(&args)
}

#[test]
fn latency_plot_draws_wakeup_and_compute_against_the_period() {
    let dir = scratch("latency-plot");
    let out = dir.join("fig");
    let stderr = stderr(&latency_plot(&out, &[]));
    assert!(
        stderr.contains("figure"),
        "the figure is announced: {stderr}"
    );
    let svg = read_svg(&out.join("latency.svg"));
    assert!(svg.has_text("teleop latency: 1000 Hz"));
    assert!(svg.has_text("deadline: control period 1000 µs"));
    assert!(svg.has_text("wake-up lateness: median"));
    assert!(svg.has_text("compute time: median"));
    assert!(svg.has_text("Latency [µs]"));
    for tick in ["0%", "50%", "90%", "99%"] {
        assert!(svg.texts.iter().any(|t| t == tick), "tick {tick} missing");
    }
    // ~300 samples: the HdrHistogram iteration gives tens of points per curve; the
    // legend samples are 2-point lines of the same colours.
    for (name, colour) in [("wake-up", WAKEUP), ("compute", COMPUTE)] {
        let longest = svg.lines_in(colour).into_iter().max().unwrap_or(0);
        assert!(longest >= 10, "{name} curve has {longest} points");
    }
    // The deadline is dashed: many short segments in its colour.
    assert!(svg.lines_in(DEADLINE).len() >= 10, "no dashed deadline");
    assert!(!out.join("latency.png").exists());
}

#[test]
fn clamped_samples_show_their_exact_max_in_the_legend() {
    let dir = scratch("latency-clamped");
    let out = dir.join("fig");
    // A 1 µs histogram range: every wake-up is later than that, so every sample is
    // clamped; the legend must give the exact max, not the bound.
    let clamp = ["--histogram-max-us", "1"];
    latency_plot(&out, &[&clamp[..], &["--format", "png"]].concat());
    read_png(&out.join("latency.png"));
    latency_plot(&out, &clamp);
    let svg = read_svg(&out.join("latency.svg"));
    let legend = svg
        .texts
        .iter()
        .find(|t| t.starts_with("wake-up lateness: median"))
        .expect("a wake-up legend entry");
    assert!(
        legend.contains("above the 1 µs range, drawn at it"),
        "{legend}"
    );
    let max_us: f64 = legend
        .split("max ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("a max value");
    assert!(max_us > 1.0, "the exact max, not the 1 µs bound: {legend}");
}

#[test]
fn format_needs_plot() {
    teleop_exit_2(&["latency", "--duration", "0.1", "--format", "png"]);
}

/// A run over 2 s on a pseudo-terminal (util-linux `script`) draws the progress line.
#[test]
fn long_runs_show_progress_on_a_terminal() {
    let inner = format!(
        "{} latency --rate-hz 500 --duration 2.3 --no-dma-latency",
        env!("CARGO_BIN_EXE_teleop")
    );
    let Some(text) = on_a_terminal(&inner, &[]) else {
        return;
    };
    assert!(
        text.contains("latency 500 Hz ["),
        "no progress line: {text:?}"
    );
    assert!(
        text.contains("/2.3 s") && text.contains("misses "),
        "{text:?}"
    );
    assert!(text.contains("cycles "), "the report follows: {text:?}");
}
