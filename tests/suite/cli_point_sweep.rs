//! `gyrotol point` and the paper-figures sweep against docs/model.md.

use crate::common::*;

fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        // An empty field is a null (phi_hat under the direct reduction).
        .map(|l| {
            l.split(',')
                .map(|c| {
                    if c.is_empty() {
                        f64::NAN
                    } else {
                        c.parse().unwrap()
                    }
                })
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn point_gives_the_fig5_error_and_writes_every_column() {
    let dir = scratch("point");
    let out = dir.join("p.csv");
    let o = gyrotol(&[
        "point",
        "--phi",
        "5deg",
        "--freq",
        "30,40",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = csv(&out);
    assert_eq!(
        header,
        [
            "freq_hz",
            "w_xx_re",
            "w_xx_im",
            "w_y0_re",
            "w_y0_im",
            "x_re",
            "x_im",
            "e_re",
            "e_im",
            "err_complex",
            "err_magnitude",
            "err_phase_deg",
            "err_absolute",
            "drift_deg_h",
            "noise_sigma",
            "phi_hat"
        ]
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows[0][col("freq_hz")], 30.0);
    assert_rel(
        "err_complex at 30 Hz",
        rows[0][col("err_complex")],
        0.4329,
        1e-3,
    );
    let w40 = (rows[1][col("w_y0_re")].powi(2) + rows[1][col("w_y0_im")].powi(2)).sqrt();
    assert_rel("|W_y0| at 40 Hz", w40, 0.2649, 1e-3);
    // The absolute error is |e| itself: |e|/|W_y0| times |W_y0|.
    assert!(
        rows[0][col("phi_hat")].is_nan(),
        "the direct reduction has no φ̂"
    );
    let w30 = (rows[0][col("w_y0_re")].powi(2) + rows[0][col("w_y0_im")].powi(2)).sqrt();
    let e30 = (rows[0][col("e_re")].powi(2) + rows[0][col("e_im")].powi(2)).sqrt();
    assert_rel(
        "err_absolute at 30 Hz",
        rows[0][col("err_absolute")],
        e30,
        1e-12,
    );
    assert_rel(
        "err_absolute / |W_y0|",
        rows[0][col("err_absolute")] / w30,
        0.4329,
        1e-3,
    );
    assert!(o.stdout.contains("err_complex"), "{}", o.stdout);
}

#[test]
fn point_drift_matches_fig7_in_parquet() {
    let dir = scratch("point-parquet");
    let out = dir.join("p.parquet");
    let o = gyrotol(&[
        "point",
        "--d",
        "1cm",
        "--alpha2",
        "10arcmin",
        "--sigma-z",
        "15deg/h/g",
        "--sigma-q",
        "15deg/h/g",
        "--sigma-eta",
        "2deg/h/g^2",
        "--freq",
        "1:100:991",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let df = read_parquet(&out);
    let drift = f64_column(&df, "drift_deg_h");
    let max = drift.iter().cloned().fold(0.0, f64::max);
    assert_rel("max drift, Fig. 7 case 2", max, 5.346, 1e-3);
    assert_eq!(df.height(), 991);
}

#[test]
fn paper_figures_sweep_writes_the_table_and_four_figures() {
    let dir = scratch("sweep");
    let o = gyrotol(&[
        "run",
        "studies/paper_figures.toml",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let df = read_parquet(&dir.join("sweep.parquet"));
    for name in [
        "factor",
        "value",
        "value_unit",
        "freq_hz",
        "w_xx_re",
        "w_xx_im",
        "w_y0_re",
        "w_y0_im",
        "e_re",
        "e_im",
        "err_complex",
        "err_magnitude",
        "err_phase_deg",
        "drift_deg_h",
    ] {
        assert!(df.column(name).is_ok(), "sweep.parquet lacks {name}");
    }
    let case = str_column(&df, "case");
    let value = f64_column(&df, "value");
    let freq = f64_column(&df, "freq_hz");
    let err = f64_column(&df, "err_complex");
    let drift = f64_column(&df, "drift_deg_h");
    let at = |c: &str, v: f64, f: f64| {
        (0..df.height())
            .find(|&i| case[i] == c && value[i] == v && (freq[i] - f).abs() < 1e-9)
            .unwrap()
    };
    // With the MG-4 drifts present the φ error moves by under 1e-4.
    assert_rel(
        "Fig. 5 at 30 Hz, phi = +5",
        err[at("fig5_phi", 5.0, 30.0)],
        0.4329,
        1e-3,
    );
    assert_rel(
        "Fig. 5 at 30 Hz, phi = -5",
        err[at("fig5_phi", -5.0, 30.0)],
        0.4263,
        1e-3,
    );
    let max_drift = |c: &str| {
        (0..df.height())
            .filter(|&i| case[i] == c)
            .map(|i| drift[i])
            .fold(0.0, f64::max)
    };
    assert_rel("Fig. 7 case 1", max_drift("fig7_case1"), 5.345, 1e-3);
    assert_rel("Fig. 7 case 2", max_drift("fig7_case2"), 5.346, 1e-3);
    for png in [
        "fig1_ratio.png",
        "fig3_dynamic_error.png",
        "fig5_phi_error.png",
        "fig7_drift.png",
    ] {
        let bytes = std::fs::read(dir.join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png} is a PNG");
        assert!(bytes.len() > 20_000, "{png} has content");
    }
}

/// A case with more values than a plot tells apart gets no default figure, with
/// a warning that says where its rows are; a smaller case beside it gets its own.
#[test]
fn a_sweep_case_of_many_values_is_not_drawn_by_default() {
    let dir = scratch("sweep-many-values");
    let values: Vec<String> = (1..=17).map(|v| format!("\"{v} arcmin\"")).collect();
    let body = format!(
        "[study]\nname = \"many\"\nkind = \"sweep\"\n[grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
         [[sweep]]\nname = \"many\"\nfactor = \"phi\"\nvalues = [{}]\n\
         [[sweep]]\nname = \"few\"\nfactor = \"phi\"\nvalues = [\"5 arcmin\", \"10 arcmin\"]\n",
        values.join(", ")
    );
    let study = study_file(&dir, "many.toml", &body);
    let out = dir.join("out");
    let o = gyrotol(&["run", &study, "--quiet", "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stderr.contains("\"many\" has 17 values") && o.stderr.contains("sweep.parquet"),
        "{}",
        o.stderr
    );
    assert!(!out.join("many.png").exists());
    assert!(out.join("few.png").exists());
    assert_eq!(read_parquet(&out.join("sweep.parquet")).height(), 19 * 20);
}

/// A line of rounding noise (the phase error of a tilt, about 1e-20°) is said
/// to be 0, with no advice to refine the grid drawn from its noise.
#[test]
fn a_line_of_rounding_noise_is_zero_not_a_sharp_peak() {
    let dir = scratch("sweep-noise");
    let body = "[study]\nname = \"noise\"\nkind = \"sweep\"\n[grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 100\n\
         [[sweep]]\nname = \"tilt\"\nfactor = \"alpha2\"\nvalues = [\"10 arcmin\", \"60 arcmin\"]\n\
         [[plot]]\nfile = \"phase.png\"\nquantity = \"err_phase_deg\"\ncases = [\"tilt\"]\nmark_max = true\n";
    let study = study_file(&dir, "noise.toml", body);
    let out = dir.join("out");
    let o = gyrotol(&["run", &study, "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let said = format!("{}{}", o.stdout, o.stderr);
    assert!(!said.contains("refine the grid"), "{said}");
    let rows = read_parquet(&out.join("sweep.parquet"));
    let phase = f64_column(&rows, "err_phase_deg");
    assert!(
        phase.iter().all(|p| p.abs() < 1e-12),
        "the tilts' phase error is rounding"
    );
}
