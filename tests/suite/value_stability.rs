//! Value stability (issue 9, item 6; rand_distr's habit): for each design and
//! distribution, the first values for a fixed seed, pinned as literals.
//!
//! The literals are pinned outputs of the current implementation (regression
//! pins), printed once with `{:?}` and pasted here; they are not independent
//! truths. Their correctness is established by the reference tests
//! (tests/suite/sampling_reference.rs, against the known answers in
//! tests/data). What these catch is a change: to key derivation, the
//! Philox stream, the LHS permutation, the Sobol' scramble or an inverse CDF,
//! even when every self-consistency test still passes. A deliberate change
//! re-pins them (run with PRINT_PINS=1 to print the new values).

use gyrotol::sampling::design::Design;
use gyrotol::sampling::distributions::{
    Distribution, LogNormal, Normal, Triangular, TruncatedNormal, Uniform,
};
use gyrotol::study::DesignName;

const SEED: u64 = 2024;
const SAMPLES: u64 = 1000;
const FIRST: u64 = 4;

fn distributions() -> [(&'static str, Distribution); 6] {
    [
        ("constant", Distribution::constant(0.25)),
        (
            "uniform",
            Distribution::Uniform(Uniform::new(-2.0, 3.0).unwrap()),
        ),
        (
            "normal",
            Distribution::Normal(Normal::new(1.0, 0.5).unwrap()),
        ),
        (
            "truncated_normal",
            Distribution::TruncatedNormal(TruncatedNormal::new(0.0, 1.0, -0.5, 2.0).unwrap()),
        ),
        (
            "triangular",
            Distribution::Triangular(Triangular::new(-1.0, 0.5, 2.0).unwrap()),
        ),
        (
            "lognormal",
            Distribution::LogNormal(LogNormal::new(0.1, 0.5).unwrap()),
        ),
    ]
}

/// The first FIRST values of dimension 1 (not 0, so the per-dimension keys count).
fn first_values(design: DesignName, d: &Distribution) -> Vec<f64> {
    let des = Design::new(design, SEED, SAMPLES, 3).unwrap();
    (0..FIRST).map(|i| d.quantile(&des.draw(i, 1))).collect()
}

fn check(design: DesignName, pins: &[(&str, [f64; FIRST as usize])]) {
    let print = std::env::var("PRINT_PINS").is_ok_and(|v| v == "1");
    let mut bad = Vec::new();
    for ((name, d), (pin_name, pin)) in distributions().iter().zip(pins) {
        assert_eq!(name, pin_name);
        let got = first_values(design, d);
        if print {
            println!("(\"{name}\", {got:?}),");
        }
        if got != pin {
            bad.push(format!("{design:?} {name}: got {got:?}, pinned {pin:?}"));
        }
    }
    assert!(bad.is_empty(), "values changed:\n{}", bad.join("\n"));
}

/// The 32-bit words behind the draws, pinned too: a change there is a change of
/// the design, not of an inverse CDF. (mc and lhs share the Philox word; lhs
/// uses it as the jitter within its permuted stratum.)
fn bits(design: DesignName) -> Vec<u32> {
    let des = Design::new(design, SEED, SAMPLES, 3).unwrap();
    (0..FIRST).map(|i| des.bits(i, 1)).collect()
}

#[test]
fn mc_values_are_stable() {
    check(DesignName::Mc, &MC);
}

#[test]
fn lhs_values_are_stable() {
    check(DesignName::Lhs, &LHS);
}

#[test]
fn sobol_values_are_stable() {
    check(DesignName::Sobol, &SOBOL);
}

#[test]
fn design_words_are_stable() {
    let got = [
        bits(DesignName::Mc),
        bits(DesignName::Lhs),
        bits(DesignName::Sobol),
    ];
    if std::env::var("PRINT_PINS").is_ok_and(|v| v == "1") {
        println!("{got:?}");
    }
    assert_eq!(got, BITS);
}

const BITS: [[u32; 4]; 3] = [
    [1153470534, 1872151666, 211703533, 2070274135],
    [1153470534, 1872151666, 211703533, 2070274135],
    [2593239460, 392383187, 3279316791, 1218335128],
];

const MC: [(&str, [f64; 4]); 6] = [
    ("constant", [0.25, 0.25, 0.25, 0.25]),
    (
        "uniform",
        [
            -0.6571835650829598,
            0.17947138764429837,
            -1.7535446501569822,
            0.41011629754211754,
        ],
    ),
    (
        "normal",
        [
            0.691418011856833,
            0.9193064683201798,
            0.17411670004308843,
            0.9774618668994695,
        ],
    ),
    (
        "truncated_normal",
        [
            -0.02976027601338773,
            0.2534128908804476,
            -0.40837529252732413,
            0.33416489940602506,
        ],
    ),
    (
        "triangular",
        [
            0.099333794361538,
            0.40054426880404903,
            -0.5290331064090428,
            0.4727880593581364,
        ],
    ),
    (
        "lognormal",
        [
            0.07344877304452709,
            0.09224763579080514,
            0.04378480704242557,
            0.0977713953217996,
        ],
    ),
];

const LHS: [(&str, [f64; 4]); 6] = [
    ("constant", [0.25, 0.25, 0.25, 0.25]),
    (
        "uniform",
        [
            1.096342816434917,
            -0.7878205286123556,
            2.380246455349843,
            1.012410116297542,
        ],
    ),
    (
        "normal",
        [
            1.1517801681408852,
            0.6507557830167954,
            1.5777308379308912,
            1.129888396218508,
        ],
    ),
    (
        "truncated_normal",
        [
            0.590732190564445,
            -0.07361740616875209,
            1.2500672050672545,
            0.5575516091022324,
        ],
    ),
    (
        "triangular",
        [
            0.6910723987903018,
            0.04449103598301862,
            1.2531545071534933,
            0.6625281702659258,
        ],
    ),
    (
        "lognormal",
        [
            0.11639043450505998,
            0.07052208823214999,
            0.17819902148550776,
            0.11387012928625927,
        ],
    ),
];

const SOBOL: [(&str, [f64; 4]); 6] = [
    ("constant", [0.25, 0.25, 0.25, 0.25]),
    (
        "uniform",
        [
            1.0189280636841431,
            -1.54320584947709,
            1.817627196549438,
            -0.5816712392261252,
        ],
    ),
    (
        "normal",
        [
            1.131579017352906,
            0.33378306760321874,
            1.358844456122535,
            0.7140070331931325,
        ],
    ),
    (
        "truncated_normal",
        [
            0.560105974491921,
            -0.3328326251613217,
            0.9120029350447,
            -0.004440946250034249,
        ],
    ),
    (
        "triangular",
        [
            0.6647229715582346,
            -0.35881770496167076,
            0.9684305534257494,
            0.12982117376887903,
        ],
    ),
    (
        "lognormal",
        [
            0.11406280335694344,
            0.051364807223565914,
            0.1431674096111697,
            0.07512678997405382,
        ],
    ),
];

/// Each code path of each inverse CDF (rand_distr picks parameters per path):
/// its value at fixed probabilities against the exact quantile, to 1e-14
/// relative as rand_distr's `assert_almost_eq!` does, so that a change in one
/// branch is found even where the seeded draws above never reach it.
#[test]
fn every_branch_of_every_distribution_is_pinned() {
    use gyrotol::sampling::UnitDraw;
    let normal = |m, s| Distribution::Normal(Normal::new(m, s).unwrap());
    let uniform = |a, b| Distribution::Uniform(Uniform::new(a, b).unwrap());
    let cases: Vec<(&str, Distribution, f64)> = vec![
        // The anchor nearest zero: the centre, the minimum, the maximum.
        ("uniform about its centre", uniform(-2.0, 3.0), 0.3),
        ("uniform from its minimum", uniform(1.0, 3.0), 0.3),
        ("uniform from its maximum", uniform(-3.0, -1.0), 0.3),
        // Wichura's AS 241's central, near-tail and far-tail rational forms, both sides.
        ("normal, centre", normal(1.0, 0.5), 0.6),
        ("normal, near lower tail", normal(1.0, 0.5), 0.02),
        ("normal, near upper tail", normal(1.0, 0.5), 0.97),
        ("normal, far lower tail", normal(1.0, 0.5), 1e-12),
        ("normal, far upper tail", normal(1.0, 0.5), 1.0 - 1e-9),
        (
            "truncated normal, inside",
            Distribution::TruncatedNormal(TruncatedNormal::new(0.0, 1.0, -0.5, 2.0).unwrap()),
            0.4,
        ),
        (
            "truncated normal, in the far upper tail",
            Distribution::TruncatedNormal(TruncatedNormal::new(0.0, 1.0, 3.0, 6.0).unwrap()),
            0.7,
        ),
        (
            "truncated normal, in the far lower tail",
            Distribution::TruncatedNormal(TruncatedNormal::new(0.0, 1.0, -7.0, -4.0).unwrap()),
            0.2,
        ),
        (
            "triangular, below the mode",
            Distribution::Triangular(Triangular::new(-1.0, 0.5, 2.0).unwrap()),
            0.2,
        ),
        (
            "triangular, above the mode",
            Distribution::Triangular(Triangular::new(-1.0, 0.5, 2.0).unwrap()),
            0.9,
        ),
        (
            "lognormal",
            Distribution::LogNormal(LogNormal::new(0.1, 0.5).unwrap()),
            0.05,
        ),
    ];
    // The exact quantile at each probability as f64 gives it (1 − 1e-9 is
    // 0.999999999000000028), computed independently with mpmath at 40 digits:
    // uniform and triangular in closed form, the normal as √2 erf⁻¹(2p − 1),
    // the truncated normal as Φ⁻¹(Φ(a) + p (Φ(b) − Φ(a))), the lognormal as
    // median·exp(σ Φ⁻¹(p)).
    let pins: [f64; 14] = [
        -0.5,
        1.6,
        -2.4,
        1.1266735515678999,
        -0.02687445531591152,
        1.9403968040756253,
        -2.517241912650566,
        3.9989035098008187,
        0.19172827183389667,
        3.349375248713735,
        -4.365754008860824,
        -0.0513167019494862,
        1.3291796067500631,
        0.04393641049274924,
    ];
    let print = std::env::var("PRINT_PINS").is_ok_and(|v| v == "1");
    let mut bad = Vec::new();
    for ((name, d, p), pin) in cases.iter().zip(pins) {
        let got = d.quantile(&UnitDraw::from_probability(*p));
        if print {
            println!("{name}: {got:?}");
        }
        if (got - pin).abs() > 1e-14 * pin.abs() {
            bad.push(format!("{name} at p = {p}: got {got:?}, pinned {pin:?}"));
        }
    }
    assert!(bad.is_empty(), "values changed:\n{}", bad.join("\n"));
}
