//! The library surface the simulator and the latency tools call.
use teleop::plot::{
    FigureOptions, ImageFormat, PlotError, Trace, TraceBuilder, hgrm, latency, parse_trace,
};

#[test]
fn a_long_in_memory_trace_plots_small_files_with_the_chattering_envelope() {
    // 40 s at 4 kHz, one joint, the switching term flipping every tick.
    let mut b = TraceBuilder::new(1, true);
    let rows = 160_001;
    b.reserve(rows);
    for i in 0..rows {
        let t = i as f64 / 4000.0;
        let sw = if i % 2 == 0 { 7.0 } else { -7.0 };
        b.push_row(&[
            t,
            0.5 * t.sin(),
            0.5 * t.sin(),
            20.0 * t.cos() + sw,
            t.sin(),
            t.sin(),
        ])
        .unwrap();
    }
    let trace = b.build().unwrap();
    let dir = std::env::temp_dir().join(format!("teleop-plot-api-{}", std::process::id()));
    let written =
        teleop::plot::write_trace_figures(&trace, &dir, &FigureOptions::new("long")).unwrap();
    assert_eq!(written.len(), 6);
    let torque = std::fs::read_to_string(dir.join("joint1_torque.svg")).unwrap();
    assert!(
        torque.len() < 150_000,
        "decimated figure is {} bytes",
        torque.len()
    );
    let doc = roxmltree::Document::parse(&torque).unwrap();
    let ys: Vec<f64> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .max_by_key(|n| n.attribute("points").unwrap_or("").len())
        .unwrap()
        .attribute("points")
        .unwrap()
        .split_whitespace()
        .map(|p| p.split(',').nth(1).unwrap().parse::<f64>().unwrap())
        .collect();
    assert!(ys.len() <= 4 * 850 + 2, "{} points", ys.len());
    // Envelope kept: the line spans ~ ±27 Nm in pixels, i.e. it reaches both ±(20+7) edges.
    let span =
        ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        span > 300.0,
        "the chattering envelope fills the plot height, got {span} px"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn from_columns_checks_the_trace_csv_columns() {
    let col = |n: &str, v: &[f64]| (n.to_string(), v.to_vec());
    let err = Trace::from_columns(vec![
        col("t", &[0.0]),
        col("q_s_1", &[0.0]),
        col("q_ref_1", &[0.0]),
        col("d_1", &[0.0]),
    ])
    .unwrap_err();
    assert!(err.to_string().contains("missing column `tau_1`"), "{err}");
    let err = parse_trace(
        "t,q_s_1,q_ref_1,tau_1,d_1,d_hat_1,d_hat_2\n0,0,0,0,0,0,0\n",
        "x.csv",
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "x.csv:1: column `d_hat_2` is for joint 2, but the q_s columns give joints 1..=1"
    );
    let err = parse_trace(
        "t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2,d_hat_1\n",
        "y.csv",
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .starts_with("y.csv:1: missing column `d_hat_2`"),
        "{err}"
    );
    let err = parse_trace("# made by hand\nt,q_s_1,q_ref_1,tau_1,d_1\n", "z.csv").unwrap_err();
    assert_eq!(
        err.to_string(),
        "z.csv:2: the header is followed by no data rows"
    );
    assert!(matches!(err, PlotError::Parse { line: 2, .. }));
    // Columns in any order, comments and CRLF tolerated, extra columns kept.
    let t = parse_trace(
        "# scenario exp1\r\nd_1,tau_1,t,q_ref_1,q_s_1,f_z\r\n1,2,0,4,5,6\r\n",
        "ok.csv",
    )
    .unwrap();
    assert_eq!((t.joints(), t.has_d_hat(), t.len()), (1, false, 1));
    assert_eq!(t.column("f_z"), Some(&[6.0][..]));
}

#[test]
fn hgrm_round_trip_keeps_the_distribution() {
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    for i in 1..=10_000u64 {
        h.record(i * 1_000).unwrap(); // 1 µs .. 10 ms, uniform
    }
    let mut text = Vec::new();
    hgrm::write_hgrm(&h, &mut text).unwrap();
    let text = String::from_utf8(text).unwrap();
    assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)"));
    let curve = hgrm::parse_hgrm(&text, "u.hgrm", "uniform", 1.0).unwrap();
    let direct = hgrm::PercentileCurve::from_histogram("uniform", &h);
    assert_eq!(curve.total_count, 10_000);
    assert_eq!(curve.points.len(), direct.points.len());
    for (a, b) in curve.points.iter().zip(&direct.points) {
        assert!(
            (a.0 - b.0).abs() < 1e-11 && (a.1 - b.1).abs() < 1e-3,
            "{a:?} vs {b:?}"
        );
    }
    assert!(
        (curve.value_at(0.5) - 5000.0).abs() < 10.0,
        "{}",
        curve.value_at(0.5)
    );
    assert!((curve.max_us() - 10_000.0).abs() < 10.0);
}

#[test]
fn malformed_hgrm_names_line_and_column() {
    let head = "       Value     Percentile TotalCount 1/(1-Percentile)\n\n";
    let bad = format!(
        "{head}      10.000 0.000000000000          1           1.00\n      12.000 0.5x          2           2.00\n"
    );
    let err = hgrm::parse_hgrm(&bad, "w.hgrm", "w", 1.0).unwrap_err();
    assert_eq!(
        err.to_string(),
        "w.hgrm:4: column `Percentile`: `0.5x` is not a number"
    );
    let bad = format!(
        "{head}      10.000 0.900000000000          1           1.00\n      12.000 0.500000000000          2           2.00\n"
    );
    let err = hgrm::parse_hgrm(&bad, "w.hgrm", "w", 1.0).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("w.hgrm:4: column `Percentile`: 0.5 is below"),
        "{err}"
    );
    let err = hgrm::parse_hgrm("garbage here\n", "g.hgrm", "g", 1.0).unwrap_err();
    assert!(
        err.to_string().starts_with("g.hgrm:1: expected the header"),
        "{err}"
    );
    let err = hgrm::parse_hgrm(head, "e.hgrm", "e", 1.0).unwrap_err();
    assert!(err.to_string().contains("no rows"), "{err}");
}

#[test]
fn histograms_plot_directly() {
    let mut wake = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    let mut e2e = wake.clone();
    for i in 0..20_000u64 {
        wake.record(5_000 + i % 700).unwrap();
        e2e.record(40_000 + i % 3_000).unwrap();
    }
    let path = std::env::temp_dir().join(format!("teleop-latency-{}.png", std::process::id()));
    latency::write_percentile_plot(
        &[("wake-up", &wake), ("end-to-end", &e2e)],
        Some(250.0),
        "latency",
        &path,
        ImageFormat::Png,
    )
    .unwrap();
    let png = std::fs::read(&path).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    std::fs::remove_file(&path).unwrap();
    let err =
        latency::write_percentile_plot(&[("w", &wake)], Some(-1.0), "x", &path, ImageFormat::Svg)
            .unwrap_err();
    assert!(err.to_string().contains("deadline-us"), "{err}");
}
