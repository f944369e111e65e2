//! `point` agrees with docs/model.md on any combination of factors: the estimate error
//! recomputed here from the physical description (rotations from axis-angle,
//! specific force and drift as phasors at ν, the reference ratio applied to Ŵ_y),
//! without the β_k/B_k decomposition the library uses.

use crate::common::*;
use gyrotol::analysis::point::evaluate;
use gyrotol::model::bench::{Axis, Bench, CrossAxis, EarthRate, Up, EARTH_RATE};
use gyrotol::model::factors::Factors;
use gyrotol::model::gyro::Gyro;
use gyrotol::model::transfer::ClosedLoop;
use gyrotol::model::C64;
use gyrotol::units::STANDARD_GRAVITY as G;
use nalgebra::{Rotation3, Vector3};

type V = Vector3<f64>;

fn phasor(v: V) -> Vector3<C64> {
    v.map(|x| C64::new(x, 0.0))
}

/// Ŵ_y·ρ − W_y0 from first principles, per unit Ω phasor.
pub(crate) fn independent_error(gyro: &Gyro, bench: &Bench, f: &Factors, freq: f64) -> C64 {
    independent_error_and_drift(gyro, bench, f, freq).0
}

/// (Ŵ_y·ρ − W_y0, the drift part T_yx Ω_x^dr + T_yy Ω_y^dr), per unit Ω phasor.
fn independent_error_and_drift(gyro: &Gyro, bench: &Bench, f: &Factors, freq: f64) -> (C64, C64) {
    let (e, drift, _) = independent_outputs(gyro, bench, f, freq);
    (e, drift)
}

/// (Ŵ_y·ρ − W_y0, the y drift part, x̂·ρ): both outputs from first principles.
pub fn independent_outputs(gyro: &Gyro, bench: &Bench, f: &Factors, freq: f64) -> (C64, C64, C64) {
    let cl = ClosedLoop::at(gyro, freq);
    let jnu = C64::new(0.0, std::f64::consts::TAU * freq);
    let r = Rotation3::from_axis_angle(&V::z_axis(), f.spin_axis_rotation)
        * Rotation3::from_axis_angle(&V::x_axis(), f.alpha1)
        * Rotation3::from_axis_angle(&V::y_axis(), f.alpha2);
    let to_case = |v: V| r.inverse() * v;
    let e = V::x();
    let up = match bench.axis {
        Axis::Vertical => V::x(),
        Axis::Horizontal { up: Up::SpinAxis } => V::z(),
        Axis::Horizontal { up: Up::Y } => V::y(),
    };
    let offset = V::new(
        0.0,
        -f.offset * f.offset_azimuth.sin(),
        f.offset * f.offset_azimuth.cos(),
    );
    // Rate seen by the case, per unit Ω: the platform rate plus the Earth rate
    // turned by the platform angle θ ↔ Ω/(jν).
    let rate = phasor(to_case(e)) - phasor(to_case(e.cross(&bench.earth_rate()))) / jnu;
    // Specific force: static g·u; at ν, gravity turned by θ and the tangential term Ω̇ (e × r).
    let f0 = to_case(up) * G;
    let f_nu = -phasor(to_case(e.cross(&up))) * (C64::new(G, 0.0) / jnu)
        + phasor(to_case(e.cross(&offset))) * jnu;
    let (sz, sq, se) = (f.sigma_z, f.sigma_q, f.sigma_eta);
    let xz = f_nu.x * f0.z + f_nu.z * f0.x;
    let yz = f_nu.y * f0.z + f_nu.z * f0.y;
    let drift_x = f_nu.y * (sq / G) - f_nu.x * (sz / G) - xz * (se / (G * G));
    let drift_y = -f_nu.x * (sq / G) - f_nu.y * (sz / G) - yz * (se / (G * G));
    let drift = cl.t_yx * drift_x + cl.t_yy * drift_y;
    let eps = bench.cross_axis.at(freq);
    let measured = cl.w_yx * rate.x + cl.w_yy * rate.y + drift + eps * cl.w_yy;
    // The x output: the same inputs through the x channel (the platform's
    // cross-axis motion ε Ω about nominal y reaches x through W_xy).
    let x =
        cl.w_xx * rate.x + cl.w_xy * rate.y + cl.t_xx * drift_x + cl.t_xy * drift_y + eps * cl.w_xy;
    let rho = (jnu * f.reference_delay).exp() / (1.0 + f.reference_gain_error);
    (measured * rho - cl.w_yx, drift, x * rho)
}

fn combinations() -> Vec<(Bench, Factors)> {
    let all = Factors {
        spin_axis_rotation: deg(2.0),
        offset: 0.004,
        offset_azimuth: deg(35.0),
        alpha1: arcmin(12.0),
        alpha2: arcmin(-7.0),
        reference_gain_error: 2e-3,
        reference_delay: 3e-5,
        sigma_z: deg_h(15.0),
        sigma_q: deg_h(-11.0),
        sigma_eta: deg_h(2.0),
    };
    let earth = Some(EarthRate {
        latitude: deg(55.75),
        azimuth: deg(20.0),
    });
    let mut out = Vec::new();
    for axis in [
        Axis::Vertical,
        Axis::Horizontal { up: Up::SpinAxis },
        Axis::Horizontal { up: Up::Y },
    ] {
        for cross_axis in [
            CrossAxis::None,
            CrossAxis::Constant(C64::from_polar(1e-3, deg(30.0))),
        ] {
            let bench = Bench {
                axis,
                amplitude: deg(50.0),
                cross_axis: cross_axis.clone(),
                earth,
            };
            out.push((bench.clone(), all));
            out.push((
                bench.clone(),
                Factors {
                    spin_axis_rotation: deg(-9.0),
                    ..all
                },
            ));
            out.push((
                bench,
                Factors {
                    reference_delay: 0.0,
                    reference_gain_error: 0.0,
                    ..all
                },
            ));
        }
    }
    out
}

#[test]
fn point_matches_a_first_principles_computation() {
    let gyro = Gyro::mg4();
    let grid = [0.3, 1.0, 7.5, 30.0, 41.15, 64.0, 100.0, 180.0];
    for (bench, factors) in combinations() {
        let rows = evaluate(&gyro, &bench, &factors, &grid);
        for row in rows {
            let expected = independent_error(&gyro, &bench, &factors, row.freq_hz);
            let tol = 1e-12 * row.w_y0.norm() + 1e-9 * expected.norm();
            assert!(
                (row.e - expected).norm() <= tol,
                "{:?} at {} Hz: point {} vs first principles {} (|diff| {:e}, tol {:e})",
                bench.axis,
                row.freq_hz,
                row.e,
                expected,
                (row.e - expected).norm(),
                tol
            );
        }
    }
}

/// The `absolute` and `drift` metrics of point (and so of the kernels, held to
/// point's model by plan_consistency) against first principles, every bench option.
#[test]
fn absolute_and_drift_match_a_first_principles_computation() {
    let gyro = Gyro::mg4();
    let grid = [0.3, 1.0, 7.5, 30.0, 41.15, 64.0, 100.0, 180.0];
    let deg_per_hour = 180.0 / std::f64::consts::PI * 3600.0;
    for (bench, factors) in combinations() {
        for row in evaluate(&gyro, &bench, &factors, &grid) {
            let (e, drift) = independent_error_and_drift(&gyro, &bench, &factors, row.freq_hz);
            assert_rel("absolute", row.err_absolute, e.norm(), 1e-9);
            assert_rel(
                "drift",
                row.drift_deg_h,
                drift.norm() * bench.amplitude * deg_per_hour,
                1e-9,
            );
        }
    }
}

/// x̂ (docs/model.md §9) against first principles, every bench option, unequal loops too.
#[test]
fn the_x_output_matches_a_first_principles_computation() {
    let grid = [0.3, 1.0, 7.5, 30.0, 41.15, 64.0, 100.0, 180.0];
    let mut unequal = Gyro::mg4();
    unequal.loop_y = gyrotol::model::loops::Loop::from_corners(
        240.0,
        &[],
        &[
            gyrotol::model::loops::Corner::Real { hz: 60.0 },
            gyrotol::model::loops::Corner::Pair {
                hz: 185.0,
                damping: 0.5,
            },
        ],
    );
    for gyro in [Gyro::mg4(), unequal] {
        for (bench, factors) in combinations() {
            for &freq in &grid {
                let cl = ClosedLoop::at(&gyro, freq);
                let x = gyrotol::model::estimate::estimate_x(&bench, &factors, &cl, freq);
                let (_, _, expected) = independent_outputs(&gyro, &bench, &factors, freq);
                assert!(
                    (x - expected).norm() <= 1e-12 * expected.norm(),
                    "{:?} at {freq} Hz: {x} vs {expected}",
                    bench.axis
                );
            }
        }
    }
}

#[test]
fn earth_rate_is_about_1_2_deg_per_hour_at_1_hz_in_moscow() {
    // docs/model.md §7: about 1.2 °/h at 1 Hz and 50 °/s in Moscow, vertical axis.
    let bench = Bench {
        earth: Some(EarthRate {
            latitude: deg(55.75),
            azimuth: 0.0,
        }),
        ..paper_bench()
    };
    let rows = evaluate(&mg4(), &bench, &Factors::default(), &[1.0]);
    let cl = closed_loop(1.0);
    // The rate error per unit Ω is Ω_E cos λ / ν (perpendicular to the axis) through W_yx, W_yy.
    let expected_rate = EARTH_RATE * deg(55.75).cos() / std::f64::consts::TAU;
    let drift_deg_h = rows[0].e.norm() / cl.w_yy.norm()
        * bench.amplitude
        * gyrotol::analysis::point::DEG_PER_HOUR;
    assert_rel(
        "Earth-rate error at 1 Hz",
        drift_deg_h,
        expected_rate * bench.amplitude * gyrotol::analysis::point::DEG_PER_HOUR,
        1e-9,
    );
    assert!((drift_deg_h - 1.2).abs() < 0.1, "{drift_deg_h} deg/h");
}

/// A Monte Carlo run with the axis-corrected reduction and every factor random
/// (horizontal axis, Earth rate, cross-axis motion, κ and τ): each kept
/// sample's φ̂ and band-worst complex error against first principles from its
/// factor values in samples.parquet: φ̂ = atan2(−Σ Re ŷ, Σ Re x̂) over the
/// calibration frequencies, Ŵ^c = ŷ cos φ̂ + x̂ sin φ̂.
#[test]
fn an_axis_corrected_run_matches_first_principles_sample_by_sample() {
    use gyrotol::model::factors::Factor;
    let dir = scratch("axis-corrected-independent");
    let grid = [5.0, 20.0, 41.15, 100.0];
    let calibration = [0.5, 1.0];
    let study = study_file(
        &dir,
        "ac.toml",
        "[study]\nname = \"ac\"\nkind = \"monte_carlo\"\nsamples = 1024\ndesign = \"mc\"\n\
         [bench]\naxis = \"horizontal\"\nup = \"spin\"\nlatitude = \"55.75 deg\"\nazimuth = \"20 deg\"\n\
         cross_axis = { magnitude = 1e-3, phase = \"30 deg\" }\n\
         [grid]\nhz = [5, 20, 41.15, 100]\n\
         [defects]\nphi = { tol = \"8 deg\", dist = \"normal\" }\n\
         d = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n\
         psi = { dist = \"uniform\", min = \"0 deg\", max = \"360 deg\" }\n\
         alpha1 = { tol = \"20 arcmin\", dist = \"normal\" }\nalpha2 = { tol = \"20 arcmin\", dist = \"uniform\" }\n\
         dz = { tol = \"0.4 um\", dist = \"normal\" }\nq = { tol = \"0.4 um\", dist = \"normal\" }\n\
         eta = { tol = \"0.2 um/N\", dist = \"normal\" }\n\
         kappa = { tol = \"0.5 %\", dist = \"normal\" }\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }\n\
         [spec]\nmax_error = \"5 %\"\nband = [\"20 Hz\", \"100 Hz\"]\nprobability = 0.9\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"0.5 Hz\", \"1 Hz\"]\n\
         [outputs]\nsamples = 64\n",
    );
    let out = dir.join("out");
    run_on_cpu(&study, &out);
    let df = read_parquet(&out.join("samples.parquet"));
    let gyro = Gyro::mg4();
    let bench = Bench {
        axis: Axis::Horizontal { up: Up::SpinAxis },
        amplitude: deg(50.0),
        cross_axis: CrossAxis::Constant(C64::from_polar(1e-3, deg(30.0))),
        earth: Some(EarthRate {
            latitude: deg(55.75),
            azimuth: deg(20.0),
        }),
    };
    let keys = [
        "phi", "d", "psi", "alpha1", "alpha2", "dz", "q", "eta", "kappa", "tau",
    ];
    let columns: Vec<Vec<f64>> = keys.iter().map(|k| f64_column(&df, k)).collect();
    let phi_hat = f64_column(&df, "phi_hat");
    let band_worst = f64_column(&df, "band_worst");
    for i in 0..64 {
        let mut f = Factors::default();
        for (k, col) in keys.iter().zip(&columns) {
            Factor::from_key(k).unwrap().apply(&mut f, col[i], &gyro);
        }
        let outputs = |freq: f64| {
            let (e, _, x) = independent_outputs(&gyro, &bench, &f, freq);
            (ClosedLoop::at(&gyro, freq).w_yx + e, x)
        };
        let (y, x) = calibration.iter().fold((0.0, 0.0), |(y, x), &fc| {
            let (yc, xc) = outputs(fc);
            (y + yc.re, x + xc.re)
        });
        let expected_phi = (-y).atan2(x);
        assert!(
            (phi_hat[i] - expected_phi).abs() < 1e-12,
            "sample {i}: φ̂ {} vs {expected_phi}",
            phi_hat[i]
        );
        let worst = grid[1..]
            .iter()
            .map(|&freq| {
                let (y, x) = outputs(freq);
                let w = ClosedLoop::at(&gyro, freq).w_yx;
                (y * expected_phi.cos() + x * expected_phi.sin() - w).norm() / w.norm()
            })
            .fold(0.0, f64::max);
        assert_rel(
            &format!("sample {i} band-worst"),
            band_worst[i],
            worst,
            1e-9,
        );
    }
}
