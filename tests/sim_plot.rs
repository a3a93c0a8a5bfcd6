//! `teleop sim --plot`: the Section IV figures of the run, drawn from the in-memory trace,
//! identical to plotting the run's trace CSV.
mod common;

use common::{read_svg, scratch, teleop, teleop_ok};

const FIGURES: [&str; 6] = [
    "tracking",
    "error",
    "torque",
    "torque_zoom",
    "disturbance",
    "dob_error",
];

fn names_in(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn sim_plot_writes_every_figure_and_matches_plotting_the_csv() {
    let dir = scratch("sim-plot");
    let (fig, csv, replot) = (dir.join("fig"), dir.join("run.csv"), dir.join("replot"));
    let o = teleop(&[
        "sim",
        "--scenario",
        "paper-sim-smc-dob",
        "--duration",
        "2",
        "--trace",
        csv.to_str().unwrap(),
        "--plot",
        fig.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {stderr}");
    assert_eq!(
        stderr.matches("teleop sim: figure ").count(),
        12,
        "{stderr}"
    );
    let mut want: Vec<String> = (1..=2)
        .flat_map(|j| FIGURES.iter().map(move |f| format!("joint{j}_{f}.svg")))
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
    let o = teleop(&[
        "plot",
        csv.to_str().unwrap(),
        "--out",
        replot.to_str().unwrap(),
        "--title",
        "paper-sim-smc-dob",
    ]);
    assert!(o.status.success());
    for name in &want {
        let a = std::fs::read(fig.join(name)).unwrap();
        let b = std::fs::read(replot.join(name)).unwrap();
        assert!(a == b, "{name} differs from the CSV's figure");
    }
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
        fig.to_str().unwrap(),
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
    let png = std::fs::read(fig.join("joint2_torque_zoom.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn sim_format_needs_plot() {
    let o = teleop(&["sim", "--duration", "0.1", "--format", "png"]);
    assert_eq!(o.status.code(), Some(2));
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
    let (fig, csv, replot) = (dir.join("fig"), dir.join("run.csv"), dir.join("replot"));
    teleop_ok(&[
        "sim",
        "--scenario",
        toml.to_str().unwrap(),
        "--duration",
        "3",
        "--trace",
        csv.to_str().unwrap(),
        "--plot",
        fig.to_str().unwrap(),
    ]);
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
    let o = teleop(&[
        "plot",
        csv.to_str().unwrap(),
        "--out",
        replot.to_str().unwrap(),
        "--title",
        &title,
        "--column",
        "mode",
        "--column",
        "brake",
    ]);
    assert!(o.status.success());
    assert_eq!(names_in(&replot), names);
    for name in &names {
        let a = std::fs::read(fig.join(name)).unwrap();
        let b = std::fs::read(replot.join(name)).unwrap();
        assert!(a == b, "{name} differs from the CSV's figure");
    }
}
