//! `teleop sim --plot`: the Section IV figures of the run, drawn from the in-memory trace,
//! identical to plotting the run's trace CSV.
mod common;

use std::path::Path;
use std::process::Output;

use common::{
    SECTION_IV_FIGURES, arg, read_png, read_svg, scratch, stderr, teleop_exit_2, teleop_ok,
};

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `teleop sim --scenario {scenario} --duration {duration_s}`, tracing to `dir/run.csv` and
/// plotting to `dir/fig`; it must succeed.
fn sim_with_plot(scenario: &str, duration_s: &str, dir: &Path) -> Output {
    let (csv, fig) = (dir.join("run.csv"), dir.join("fig"));
    teleop_ok(&[
        "sim",
        "--scenario",
        scenario,
        "--duration",
        duration_s,
        "--trace",
        arg(&csv),
        "--plot",
        arg(&fig),
    ])
}

/// `teleop plot dir/run.csv --out dir/replot {extra..}` draws every file in `names` the same,
/// byte for byte, as `teleop sim --plot` drew it in `dir/fig`.
fn assert_replot_is_identical(dir: &Path, extra: &[&str], names: &[String]) {
    let (csv, replot) = (dir.join("run.csv"), dir.join("replot"));
    let mut args = vec!["plot", arg(&csv), "--out", arg(&replot)];
    args.extend(extra);
    teleop_ok(&args);
    for name in names {
        let a = std::fs::read(dir.join("fig").join(name)).unwrap();
        let b = std::fs::read(replot.join(name)).unwrap();
        assert!(a == b, "{name} differs from the CSV's figure");
    }
}

#[test]
fn sim_plot_writes_every_figure_and_matches_plotting_the_csv() {
    let dir = scratch("sim-plot");
    let fig = dir.join("fig");
    let stderr = stderr(&sim_with_plot("paper-sim-smc-dob", "2", &dir));
    assert_eq!(
        stderr.matches("teleop sim: figure ").count(),
        12,
        "{stderr}"
    );
    let mut want: Vec<String> = (1..=2)
        .flat_map(|j| {
            SECTION_IV_FIGURES
                .iter()
                .map(move |f| format!("joint{j}_{f}.svg"))
        })
        .collect();
    want.sort();
    assert_eq!(names_in(&fig), want);
    for name in &want {
        let svg = read_svg(&fig.join(name));
        assert!(
            svg.has_text("paper-sim-smc-dob"),
            "{name}: no scenario name"
        );
        assert!(svg.has_text("Time t [s]"), "{name}: no time axis");
    }
    assert_eq!(read_svg(&fig.join("joint1_tracking.svg")).data_lines(), 2);

    // The same figures from the CSV the run wrote: the in-memory trace holds the same
    // values (the CSV's numbers round-trip exactly), so the files are identical.
    assert_replot_is_identical(&dir, &["--title", "paper-sim-smc-dob"], &want);
}

#[test]
fn sim_plot_without_an_observer_has_no_dob_figures() {
    let dir = scratch("sim-plot-smc");
    let fig = dir.join("fig");
    teleop_ok(&[
        "sim",
        "--scenario",
        "paper-sim-smc-high",
        "--duration",
        "2",
        "--plot",
        arg(&fig),
        "--format",
        "png",
    ]);
    let names = names_in(&fig);
    assert_eq!(names.len(), 8, "{names:?}");
    assert!(names.iter().all(|n| n.ends_with(".png")), "{names:?}");
    assert!(
        !names
            .iter()
            .any(|n| n.contains("disturbance") || n.contains("dob"))
    );
    read_png(&fig.join("joint2_torque_zoom.png"));
}

#[test]
fn sim_format_needs_plot() {
    teleop_exit_2(&["sim", "--duration", "0.1", "--format", "png"]);
}

#[test]
fn sim_plot_of_a_fault_run_adds_the_mode_and_brake_figures() {
    let dir = scratch("sim-plot-faults");
    let toml = dir.join("stall.toml");
    let text = format!(
        "{}\n[limits]\nq_min_rad = [-3.2, -3.2]\nq_max_rad = [3.2, 3.2]\ntorque_nm = [2000.0, 2000.0]\n\
         \n[faults]\nmaster_stall = {{ start_s = 1.5, duration_s = 0.8 }}\n",
        teleop::scenario::builtin_text("paper-sim-smc-dob").unwrap()
    );
    std::fs::write(&toml, text).unwrap();
    let fig = dir.join("fig");
    sim_with_plot(arg(&toml), "3", &dir);
    let names = names_in(&fig);
    assert_eq!(names.len(), 14, "{names:?}");
    let mode = read_svg(&fig.join("column_mode.svg"));
    assert_eq!(mode.data_lines(), 1);
    assert!(fig.join("column_brake.svg").exists());
    let title = mode
        .texts
        .iter()
        .find(|t| t.contains(" — "))
        .and_then(|t| t.split(" — ").next())
        .expect("a title")
        .to_string();
    let columns = ["--column", "mode", "--column", "brake"];
    assert_replot_is_identical(&dir, &[&["--title", &title][..], &columns].concat(), &names);
    assert_eq!(names_in(&dir.join("replot")), names);
}
