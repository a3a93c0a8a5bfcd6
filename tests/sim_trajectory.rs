//! Trajectory tables: the spline's derivatives on a sine (uniform and non-uniform grids),
//! their convergence order, and a CSV-driven scenario reproducing the analytic one.

use plant_sim::{MasterTrajectory, TableTrajectory};
use rt_core::Vector;
use teleop::scenario::{self, Overrides};

/// Samples q = [sin t, 0.5 cos 2t] at the given times into a CSV table.
fn csv(times: &[f64]) -> String {
    let mut text = String::from("t,q_1,q_2\n");
    for &t in times {
        text.push_str(&format!("{t},{},{}\n", t.sin(), 0.5 * (2.0 * t).cos()));
    }
    text
}

/// Worst errors of (q, q', q'') against the analytic sine over the table's interior.
fn worst_errors(table: &TableTrajectory<2>, t_end: f64) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for k in 0..4000 {
        let t = t_end * (k as f64 + 0.5) / 4000.0;
        let m = table.sample(t);
        let want = [
            Vector::<2>::new(t.sin(), 0.5 * (2.0 * t).cos()),
            Vector::<2>::new(t.cos(), -(2.0 * t).sin()),
            Vector::<2>::new(-t.sin(), -2.0 * (2.0 * t).cos()),
        ];
        for (w, (got, want)) in worst.iter_mut().zip([m.q, m.qd, m.qdd].iter().zip(want)) {
            *w = w.max((got - want).amax());
        }
    }
    worst
}

fn uniform(h: f64, t_end: f64) -> Vec<f64> {
    (0..=(t_end / h).round() as usize)
        .map(|k| k as f64 * h)
        .collect()
}

/// The spline through samples of the analytic sine at `times` (about 10 ms apart, up to
/// 10 s) reproduces q, q' and q'' within the bounds of a ~10 ms grid.
fn assert_spline_within_10_ms_bounds(times: &[f64]) {
    let table = TableTrajectory::<2>::from_csv(&csv(times)).expect("valid");
    let [q, qd, qdd] = worst_errors(&table, 10.0);
    assert!(q < 1e-8, "q {q}");
    assert!(qd < 2e-6, "q' {qd}");
    assert!(qdd < 1e-3, "q'' {qdd}");
}

#[test]
fn spline_derivatives_on_a_uniform_grid() {
    assert_spline_within_10_ms_bounds(&uniform(0.01, 10.0));
}

#[test]
fn spline_derivatives_on_a_non_uniform_grid() {
    // Steps alternate irregularly between 5 and 15 ms.
    let mut times = vec![0.0];
    let mut k = 0u32;
    while *times.last().expect("non-empty") < 10.0 {
        k += 1;
        let h = 0.005 + 0.01 * ((k * 7919 % 13) as f64 / 12.0);
        times.push(times.last().expect("non-empty") + h);
    }
    assert_spline_within_10_ms_bounds(&times);
}

#[test]
fn derivative_errors_converge_at_the_spline_orders() {
    let errors = |h| {
        worst_errors(
            &TableTrajectory::<2>::from_csv(&csv(&uniform(h, 10.0))).expect("valid"),
            10.0,
        )
    };
    let (coarse, fine) = (errors(0.04), errors(0.02));
    // O(h^4), O(h^3), O(h^2): ratios 16, 8, 4 (the ends limit them a little).
    assert!(coarse[0] / fine[0] > 12.0, "{coarse:?} {fine:?}");
    assert!(coarse[1] / fine[1] > 6.0, "{coarse:?} {fine:?}");
    assert!(coarse[2] / fine[2] > 3.0, "{coarse:?} {fine:?}");
}

/// The master table of 0.5 sin t at 1 kHz, replayed through a CSV scenario, gives the
/// analytic scenario's metrics (window from 4 s: after the start-up transient, whose
/// details depend on the exact first samples).
#[test]
fn csv_scenario_reproduces_the_analytic_master() {
    let dir = std::env::temp_dir().join(format!("teleop-sim-traj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mut table = String::from("t,q_1,q_2\n");
    for k in 0..=21_000 {
        let t = k as f64 * 1e-3;
        table.push_str(&format!("{t},{},{}\n", 0.5 * t.sin(), 0.5 * t.sin()));
    }
    std::fs::write(dir.join("master.csv"), table).expect("write table");
    let text = scenario::builtin_text("paper-sim-smc-high")
        .expect("built-in")
        .replace(
            "metrics_window_start_s = 2.0",
            "metrics_window_start_s = 4.0",
        )
        .replace(
            "kind = \"sine\"\namplitude_rad = [0.5, 0.5]\nomega_rad_s = 1.0\n",
            "kind = \"csv\"\nfile = \"master.csv\"\n",
        );
    let path = dir.join("csv-master.toml");
    std::fs::write(&path, text).expect("write scenario");
    let from_csv =
        scenario::load(path.to_str().expect("utf-8"), &Overrides::default()).expect("valid");
    let analytic_text = scenario::builtin_text("paper-sim-smc-high")
        .expect("built-in")
        .replace(
            "metrics_window_start_s = 2.0",
            "metrics_window_start_s = 4.0",
        );
    let analytic =
        scenario::parse(&analytic_text, "analytic", None, &Overrides::default()).expect("valid");
    let run = |s: &scenario::Scenario| {
        teleop::sim::summarize(s, &teleop::sim::run(s, None).expect("starts"))
    };
    let (a, b) = (run(&analytic), run(&from_csv));
    for j in 0..2 {
        let rel = (a.tracking_rms_rad[j] - b.tracking_rms_rad[j]).abs() / a.tracking_rms_rad[j];
        assert!(
            rel < 1e-3,
            "joint {}: {} vs {}",
            j + 1,
            a.tracking_rms_rad[j],
            b.tracking_rms_rad[j]
        );
        let peak = (a.torque_peak_nm[j] - b.torque_peak_nm[j]).abs();
        assert!(
            peak < 0.5,
            "joint {}: peak {} vs {}",
            j + 1,
            a.torque_peak_nm[j],
            b.torque_peak_nm[j]
        );
    }
    std::fs::remove_dir_all(&dir).expect("cleanup");
}
