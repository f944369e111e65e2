//! The plan's folded linear form and the CPU kernels against the model's direct
//! estimate error, for every extension and metric.

use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::Backend;
use gyrotol::model::estimate::estimate_error;
use gyrotol::model::metrics::Metric;
use gyrotol::model::transfer::ClosedLoop;
use gyrotol::stats::accumulator::Accumulators;
use gyrotol::study::DesignName;
use gyrotol::Study;

fn study(extra_defects: &str, bench: &str, metric: &str) -> Study {
    let text = format!(
        "[study]\nname = \"all\"\nkind = \"monte_carlo\"\n[bench]\n{bench}\n[grid]\nhz = [0.5, 3, 17, 41, 95, 150]\n\
         [defects]\nphi = {{ tol = \"1 deg\", dist = \"normal\" }}\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"8 mm\" }}\n\
         psi = {{ dist = \"uniform\", min = \"0 deg\", max = \"360 deg\" }}\nalpha1 = {{ dist = \"triangular\", min = \"-20 arcmin\", mode = \"0 arcmin\", max = \"30 arcmin\" }}\n\
         alpha2 = {{ dist = \"truncated_normal\", mean = \"0 arcmin\", sd = \"10 arcmin\", min = \"-15 arcmin\", max = \"25 arcmin\" }}\n\
         dz = {{ tol = \"0.4 um\", dist = \"uniform\" }}\nsigma_q = {{ dist = \"normal\", mean = \"2 deg/h/g\", sd = \"5 deg/h/g\" }}\n\
         eta = {{ dist = \"lognormal\", median = \"0.1 um/N\", sigma = 0.4 }}\n{extra_defects}\n\
         [spec]\nmetric = \"{metric}\"\nmax_error = \"{}\"\nprobability = 0.9\n",
        if metric == "phase" { "1 deg" } else { "2 %" }
    );
    Study::parse(&text, "all.toml", "all").unwrap_or_else(|e| panic!("{e}"))
}

fn benches() -> Vec<&'static str> {
    vec![
        "axis = \"vertical\"",
        "axis = \"horizontal\"\nup = \"spin\"\nlatitude = \"55.75 deg\"\nazimuth = \"30 deg\"\ncross_axis = { magnitude = 2e-3, phase = \"40 deg\" }",
        "axis = \"horizontal\"\nup = \"y\"\ncross_axis = { table_hz = [1, 200], table_magnitude = [1e-3, 3e-3], table_phase = [\"0 deg\", \"90 deg\"] }",
    ]
}

fn reference_defects() -> Vec<&'static str> {
    vec![
        "",
        "kappa = { tol = \"0.5 %\", dist = \"normal\" }\ntau = \"0.05 ms\"",
        "kappa = \"0.2 %\"\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.3 ms\" }",
    ]
}

#[test]
fn plan_error_equals_the_model_estimate_error() {
    for bench in benches() {
        for extra in reference_defects() {
            let s = study(extra, bench, "complex");
            let plan = Plan::new(&s, 64, 3, DesignName::Mc).unwrap();
            for i in 0..64 {
                let f = plan.factors(i);
                let c = plan.coefficients(&f);
                for (k, &freq) in plan.freqs.iter().enumerate() {
                    let direct =
                        estimate_error(&s.bench, &f, &ClosedLoop::at(&s.gyro, freq), freq).total;
                    let folded = plan.error(&c, k);
                    let tol = 1e-12 * (direct.norm() + 1e-6 * plan.w_y0[k].norm());
                    assert!(
                        (folded - direct).norm() <= tol,
                        "{bench} / {extra}: sample {i} at {freq} Hz: {folded} vs {direct}"
                    );
                }
            }
        }
    }
}

#[test]
fn kernels_compute_each_metric_of_the_plan_error() {
    let cpu = CpuBackend::new(Some(1), None).unwrap();
    for metric in ["complex", "magnitude", "phase"] {
        for extra in reference_defects() {
            let s = study(extra, benches()[1], metric);
            let plan = Plan::new(&s, 1, 8, DesignName::Mc).unwrap();
            let mut acc = Accumulators::new(plan.freqs.len());
            cpu.evaluate(&plan, 0..1, &mut acc, &|_| {}).unwrap();
            let c = plan.coefficients(&plan.factors(0));
            let m = match metric {
                "complex" => Metric::Complex,
                "magnitude" => Metric::Magnitude,
                _ => Metric::Phase,
            };
            for k in 0..plan.freqs.len() {
                let expected = m.value(plan.error(&c, k), plan.w_y0[k]);
                let a = &acc.frequencies[k];
                assert!(
                    (a.max() - expected.abs()).abs() <= 1e-12 * expected.abs(),
                    "{metric}: {} vs {expected}",
                    a.max()
                );
                assert!(
                    (a.mean() - expected).abs() <= 1e-12 * expected.abs(),
                    "{metric}: signed mean"
                );
            }
        }
    }
}
