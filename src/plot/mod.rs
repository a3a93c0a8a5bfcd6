//! `teleop plot` and `teleop compare`: the figures a control engineer judges a run by.
//!
//! - [`write_trace_figures`]: per joint, the paper's Section IV figures from a [`Trace`]
//!   (read from CSV with [`read_trace`], or built in memory with [`TraceBuilder`]).
//! - [`write_comparison`]: one quantity from several runs on one figure.
//! - [`latency::write_cycle_histogram_plot`] / [`latency::write_percentile_plot`]: latency
//!   distributions (HdrHistogram style) against the deadline, from the executor's or any
//!   histograms, or from `.hgrm` files ([`hgrm`]).
//! - The command-line faces: [`PlotOutput`] (`--plot`, `--format` of sim, run and
//!   latency), [`RunOutput`] (the result flags sim and run share) and [`FigureArgs`]
//!   (`--format`, `--zoom`, `--title` of plot and compare).
//!
//! Figures are drawn once, as SVG, by plotters; PNG is that SVG rasterised by resvg. Both
//! use the vendored DejaVu Sans (`assets/fonts/`), so no system font library is needed and
//! text is laid out the same everywhere. Long traces are decimated per pixel (M4, see
//! [`decimate`]) so chattering envelopes stay visible and files stay small.
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod axis;
mod chart;
mod compare;
pub mod decimate;
mod error;
mod figures;
mod font;
pub mod hgrm;
mod image_file;
pub mod latency;
mod time_chart;
mod trace;
mod trace_csv;

pub use compare::write_comparison;
pub use error::PlotError;
pub use figures::{FigureOptions, default_zoom, write_trace_figures};
pub use image_file::ImageFormat;
pub use trace::{Quantity, Trace, TraceBuilder};
pub use trace_csv::{parse_trace, read_trace};

/// `--plot DIR` and its `--format`, flattened into `teleop run`, `teleop sim` and
/// `teleop latency`. The `--plot` help here is `teleop run`'s; `teleop sim` and
/// `teleop latency`, which draw other figures, set theirs with `mut_arg("plot", ...)`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotOutput {
    /// Write figures of the run into DIR: the paper's Section IV figures per joint (as
    /// `teleop sim --plot`), and `latency` — the controller's wake-up and compute time and
    /// the plant's end-to-end latency on HdrHistogram's percentile axis, against the period.
    #[arg(id = "plot", long = "plot", value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Image format of --plot.
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg, requires = "plot")]
    pub format: ImageFormat,
}

/// Where a run of a scenario writes its summary, its trace and its figures: the result
/// flags `teleop sim` and `teleop run` share (their `--plot` help is their own).
#[derive(Debug, Clone, clap::Args)]
pub struct RunOutput {
    /// Write the summary as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Write the per-tick trace CSV here, via FILE.csv.tmp renamed when done (`teleop run`
    /// writes its joined ticks in the same format).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    #[command(flatten)]
    pub plot: PlotOutput,
}

/// Arguments of `teleop plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// Trace CSV written by `teleop sim` (may be omitted when only --hgrm files are plotted).
    pub trace: Option<PathBuf>,
    /// Directory the figures are written to (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub figures: FigureArgs,
    /// Also plot this extra trace column against time (repeatable).
    #[arg(long = "column", value_name = "NAME")]
    pub columns: Vec<String>,
    /// HdrHistogram percentile distribution to plot as latency.svg|png (repeatable).
    #[arg(long, value_name = "FILE.hgrm")]
    pub hgrm: Vec<PathBuf>,
    /// Unit of the values in the --hgrm files.
    #[arg(long, value_enum, default_value_t = HgrmUnit::Us)]
    pub hgrm_unit: HgrmUnit,
    /// Deadline (the control period) to mark on the latency figure, in µs.
    #[arg(long, value_name = "US")]
    pub deadline_us: Option<f64>,
}

/// Unit of `.hgrm` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HgrmUnit {
    Ns,
    Us,
    Ms,
}

impl HgrmUnit {
    fn us_per_value(self) -> f64 {
        match self {
            HgrmUnit::Ns => 1e-3,
            HgrmUnit::Us => 1.0,
            HgrmUnit::Ms => 1e3,
        }
    }
}

/// Arguments of `teleop compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// Trace CSVs to overlay, in drawing order (later ones on top).
    #[arg(required = true, value_name = "TRACE.csv")]
    pub traces: Vec<PathBuf>,
    /// Directory the figure is written to (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The quantity to compare.
    #[arg(long, value_enum, default_value_t = Quantity::Tau)]
    pub quantity: Quantity,
    /// Joint to compare, from 1.
    #[arg(long, default_value_t = 1)]
    pub joint: usize,
    /// Legend labels, one per trace, comma separated (default: the file stems).
    #[arg(long, value_delimiter = ',')]
    pub labels: Vec<String>,
    #[command(flatten)]
    pub figures: FigureArgs,
}

/// How `teleop plot` and `teleop compare` draw their figures.
#[derive(Debug, Clone, clap::Args)]
pub struct FigureArgs {
    /// Image format.
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg)]
    pub format: ImageFormat,
    /// Time window of the zoom figures, in seconds (default: 0.2 s at 3/4 of the run;
    /// `teleop compare` draws one for tau, or for any quantity when this is given).
    #[arg(long, value_name = "T0:T1", value_parser = parse_window)]
    pub zoom: Option<(f64, f64)>,
    /// Title, or title prefix (default: the trace's file stem for `teleop plot`, "compare"
    /// for `teleop compare`).
    #[arg(long)]
    pub title: Option<String>,
}

impl FigureArgs {
    /// The figure options these give, titled `default_title` unless `--title` is given.
    fn options(&self, default_title: impl FnOnce() -> String) -> FigureOptions {
        FigureOptions {
            title: self.title.clone().unwrap_or_else(default_title),
            format: self.format,
            zoom: self.zoom,
            extra_columns: Vec::new(),
        }
    }
}

/// Parses `T0:T1` (seconds).
fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let bad = || {
        format!("`{s}` is not a time window: expected T0:T1 in seconds with T0 < T1, e.g. 30:30.2")
    };
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let (t0, t1): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if t0.is_finite() && t1.is_finite() && t1 > t0 {
        Ok((t0, t1))
    } else {
        Err(bad())
    }
}

fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

fn report(result: Result<Vec<PathBuf>, PlotError>, command: &str) -> ExitCode {
    match result {
        Ok(paths) => {
            for p in paths {
                println!("{}", p.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("teleop {command}: {e}");
            e.exit_code()
        }
    }
}

/// `teleop plot`: the trace's figures and/or the latency figure of the --hgrm files.
pub fn main(args: &PlotArgs) -> ExitCode {
    report(run_plot(args), "plot")
}

fn run_plot(args: &PlotArgs) -> Result<Vec<PathBuf>, PlotError> {
    if args.trace.is_none() && args.hgrm.is_empty() {
        return Err(PlotError::option(
            "TRACE",
            "",
            "give a trace CSV, one or more --hgrm files, or both",
        ));
    }
    let mut written = Vec::new();
    if let Some(path) = &args.trace {
        let trace = read_trace(path)?;
        let options = FigureOptions {
            extra_columns: args.columns.clone(),
            ..args.figures.options(|| stem(path))
        };
        written.extend(write_trace_figures(&trace, &args.out, &options)?);
    }
    if !args.hgrm.is_empty() {
        let curves = args
            .hgrm
            .iter()
            .map(|p| hgrm::read_hgrm(p, args.hgrm_unit.us_per_value()))
            .collect::<Result<Vec<_>, _>>()?;
        let figures = args.figures.options(|| "Latency distribution".into());
        let path = args
            .out
            .join(format!("latency.{}", figures.format.extension()));
        latency::write_curves_plot(
            &curves,
            args.deadline_us,
            &figures.title,
            &path,
            figures.format,
        )?;
        written.push(path);
    }
    Ok(written)
}

/// `teleop compare`: one quantity of several traces on one figure.
pub fn compare_main(args: &CompareArgs) -> ExitCode {
    report(run_compare(args), "compare")
}

fn run_compare(args: &CompareArgs) -> Result<Vec<PathBuf>, PlotError> {
    if !args.labels.is_empty() && args.labels.len() != args.traces.len() {
        return Err(PlotError::option(
            "labels",
            args.labels.join(","),
            format!("one label per trace ({} traces)", args.traces.len()),
        ));
    }
    let traces = args
        .traces
        .iter()
        .map(|p| read_trace(p))
        .collect::<Result<Vec<_>, _>>()?;
    let labels: Vec<String> = if args.labels.is_empty() {
        args.traces.iter().map(|p| stem(p)).collect()
    } else {
        args.labels.clone()
    };
    let runs: Vec<(&str, &Trace)> = labels.iter().map(String::as_str).zip(&traces).collect();
    let options = args.figures.options(|| "compare".into());
    write_comparison(&runs, args.quantity, args.joint, &args.out, &options)
}
