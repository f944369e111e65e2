//! The closed-loop stability check (MODEL.md §2): the MG-4 loop is stable; a
//! proportional loop or a single lag is unstable at any gain, refused with the
//! unstable poles named in Hz.

use gyrotol::model::gyro::Gyro;
use gyrotol::model::loops::{Corner, Loop};
use gyrotol::model::stability::ClosedLoopPoles;
use gyrotol::{Error, Study};

fn with_loop(l: Loop) -> Gyro {
    Gyro {
        loop_x: l.clone(),
        loop_y: l,
        ..Gyro::mg4()
    }
}

#[test]
fn mg4_default_loop_is_stable() {
    let poles = ClosedLoopPoles::of(&Gyro::mg4()).unwrap();
    assert!(poles.unstable().is_empty());
    // den_x den_y Δ has degree 2·3 + 4 = 10.
    assert_eq!(poles.roots.len(), 10);
}

#[test]
fn proportional_and_single_lag_loops_are_unstable_at_any_gain() {
    for gain in [1.0, 30.0, 219.0, 1e3, 1e4, 1e5] {
        let p = ClosedLoopPoles::of(&with_loop(Loop::from_coefficients(
            gain,
            vec![1.0],
            vec![1.0],
        )))
        .unwrap();
        assert!(!p.unstable().is_empty(), "proportional loop, K = {gain}");
        for lag in [5.0, 56.0, 500.0] {
            let p = ClosedLoopPoles::of(&with_loop(Loop::from_corners(
                gain,
                &[],
                &[Corner::Real { hz: lag }],
            )))
            .unwrap();
            assert!(!p.unstable().is_empty(), "lag at {lag} Hz, K = {gain}");
        }
    }
}

fn study_with_loop(section: &str) -> Result<Study, Error> {
    let text = format!("[study]\nname = \"t\"\nkind = \"point\"\n[gyro.loop]\n{section}\n");
    Study::parse(&text, "loop.toml", "loop")
}

#[test]
fn an_unstable_loop_in_a_study_is_refused_with_its_poles_in_hz() {
    let err = study_with_loop(
        "gain = \"219 1/s\"\nnumerator = [1.0]\ndenominator = [1.0]\ncoefficients = \"ascending\"",
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::UnstableLoop { .. }), "{msg}");
    assert!(
        msg.contains("loop.toml") && msg.contains("Hz") && msg.contains('±'),
        "{msg}"
    );
    let err = study_with_loop("gain = \"219 1/s\"\npoles = [\"56 Hz\"]").unwrap_err();
    assert!(matches!(err, Error::UnstableLoop { .. }), "{err}");
}

#[test]
fn the_mg4_loop_written_three_ways_is_accepted() {
    let w1 = std::f64::consts::TAU * 56.0;
    let wf = std::f64::consts::TAU * 190.0;
    // (1 + s/ω1)(1 + 2ζ s/ωf + s²/ωf²) expanded in ascending powers.
    let (a1, b1, b2) = (1.0 / w1, 2.0 * 0.47 / wf, 1.0 / (wf * wf));
    let den = format!("[1.0, {}, {}, {}]", a1 + b1, b2 + a1 * b1, a1 * b2);
    for section in [
        "lag = \"56 Hz\"\nfilter = \"190 Hz\"\nfilter_damping = 0.47".to_string(),
        "gain = \"219 1/s\"\npoles = [\"56 Hz\", { freq = \"190 Hz\", damping = 0.47 }]".to_string(),
        format!("gain = \"219 1/s\"\nnumerator = [1.0]\ndenominator = {den}\ncoefficients = \"ascending\""),
    ] {
        let study = study_with_loop(&section).unwrap_or_else(|e| panic!("{section}: {e}"));
        let s = gyrotol::model::C64::new(0.0, 300.0);
        let expected = Loop::mg4_default().shaping(s);
        assert!((study.gyro.loop_x.shaping(s) - expected).norm() < 1e-12, "{section}");
    }
}
