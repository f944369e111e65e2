//! A study that is wrong says so before it runs: `check` and `run` alike refuse
//! (exit 2) or warn (exit 0, `warning:` on stderr), naming the keys and values.

use crate::common::*;
use std::path::Path;

const MC: &str = "[study]\nname = \"t\"\nkind = \"monte_carlo\"\nsamples = 1000\n\
                  [defects]\nphi = { tol = \"5 arcmin\", dist = \"normal\" }\n";
const SWEEP: &str =
    "[study]\nname = \"t\"\nkind = \"sweep\"\n[[sweep]]\nname = \"c\"\nfactor = \"phi\"\nvalues = [\"5 deg\"]\n";

/// `check` and `run` (into a scratch dir) both exit 2 with every piece of `expect`.
fn refused_by_both(dir: &Path, file: &str, expect: &[&str]) {
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for args in [
        vec!["check", file],
        vec!["run", file, "--out", out, "--force"],
    ] {
        let o = gyrotol(&args);
        assert_eq!(o.code, 2, "gyrotol {args:?} should exit 2:\n{}", o.stderr);
        for e in expect {
            assert!(
                o.stderr.contains(e),
                "gyrotol {args:?}: lacks {e:?}:\n{}",
                o.stderr
            );
        }
    }
}

/// `check` exits 0 and warns with every piece of `expect`.
fn warned(file: &str, expect: &[&str]) -> String {
    let o = gyrotol(&["check", file]);
    assert_eq!(o.code, 0, "check {file} should pass:\n{}", o.stderr);
    assert!(o.stderr.contains("warning:"), "{}", o.stderr);
    for e in expect {
        assert!(
            o.stderr.contains(e),
            "check {file}: lacks {e:?}:\n{}",
            o.stderr
        );
    }
    o.stderr
}

#[test]
fn a_bare_number_above_one_for_a_fraction_is_refused_with_the_percent_hint() {
    let dir = scratch("fraction-bare");
    let f = study_file(
        &dir,
        "f.toml",
        &format!("{MC}[spec]\nmax_error = 3\nprobability = 0.9\n"),
    );
    refused_by_both(
        &dir,
        &f,
        &[
            &format!("{f}:8:13"),
            "`spec.max_error` = 3",
            "\"300 %\"",
            "\"3 %\"",
        ],
    );
    // The bench's cross-axis magnitude is a fraction too.
    let f = study_file(
        &dir,
        "x.toml",
        &format!("{MC}[bench]\ncross_axis = {{ magnitude = 2 }}\n"),
    );
    refused_by_both(&dir, &f, &["`bench.cross_axis.magnitude` = 2", "\"200 %\""]);
    // A bare fraction at or below 1 is still a fraction.
    let f = study_file(
        &dir,
        "ok.toml",
        &format!("{MC}[spec]\nmax_error = 0.05\nprobability = 0.9\n"),
    );
    assert_eq!(gyrotol(&["check", &f]).code, 0);
}

#[test]
fn a_bench_amplitude_above_the_gyro_range_is_refused_naming_both() {
    let dir = scratch("amplitude-range");
    let f = study_file(
        &dir,
        "a.toml",
        &format!("{MC}[bench]\namplitude = \"200 deg/s\"\n"),
    );
    refused_by_both(
        &dir,
        &f,
        &[
            "`bench.amplitude` = 200 deg/s",
            "`gyro.range` = 150 deg/s",
            "measuring range",
        ],
    );
    let f = study_file(
        &dir,
        "r.toml",
        &format!("{MC}[gyro]\nrange = \"20 deg/s\"\n"),
    );
    refused_by_both(
        &dir,
        &f,
        &[
            "`bench.amplitude` = 50 deg/s",
            "`gyro.range` = \"20 deg/s\"",
        ],
    );
    // `point --amplitude` obeys the same rule.
    let o = gyrotol(&["point", "--amplitude", "200deg/s", "--freq", "10"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    // The flag the user wrote is what the refusal names.
    assert!(
        o.stderr.contains("`--amplitude` = 200deg/s") && !o.stderr.contains("bench.amplitude"),
        "{}",
        o.stderr
    );
    assert!(o.stderr.contains("gyro.range"), "{}", o.stderr);
}

#[test]
fn a_lightly_damped_pole_warns_with_its_frequency_and_damping() {
    let dir = scratch("light-damping");
    // A tenth of the MG-4's gain leaves the nutation pole barely damped (ζ ≈ 0.006 at 170 Hz).
    let f = study_file(
        &dir,
        "g.toml",
        &format!("{SWEEP}[gyro.loop]\ngain = \"20 1/s\"\n"),
    );
    let stderr = warned(&f, &["lightly damped pole at 169.93 Hz", "ζ = 0.0059"]);
    // `run` says the same and runs.
    let out = dir.join("out");
    let o = gyrotol(&["run", &f, "--quiet", "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stderr.contains("warning:") && o.stderr.contains("lightly damped pole at 169.93 Hz"),
        "{}",
        o.stderr
    );
    // The default grid stops at 100 Hz, below the pole: no spacing warning.
    assert!(!stderr.contains("grid spacing"), "{stderr}");
    // The MG-4 as it is (least damping ζ = 0.097) does not warn.
    let f = study_file(&dir, "mg4.toml", SWEEP);
    let o = gyrotol(&["check", &f]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(!o.stderr.contains("warning"), "{}", o.stderr);
}

#[test]
fn a_grid_too_coarse_for_a_resonance_inside_it_warns_with_the_spacing_needed() {
    let dir = scratch("coarse-grid");
    // ζ = 0.0059 at 169.93 Hz: 2·ζ·f·sqrt(1/0.95² − 1) = 0.66 Hz; a 1 Hz grid misses it.
    let f = study_file(
        &dir,
        "g.toml",
        &format!(
            "{SWEEP}[gyro.loop]\ngain = \"20 1/s\"\n[grid]\nstart = \"1 Hz\"\nstop = \"300 Hz\"\npoints = 300\n"
        ),
    );
    warned(
        &f,
        &["grid spacing near 169.93 Hz is 1.0000 Hz; resolving the peak needs ≤ 0.662"],
    );
    // A grid fine enough there is quiet about spacing.
    let f = study_file(
        &dir,
        "fine.toml",
        &format!(
            "{SWEEP}[gyro.loop]\ngain = \"20 1/s\"\n[grid]\nstart = \"160 Hz\"\nstop = \"180 Hz\"\npoints = 201\n"
        ),
    );
    let stderr = warned(&f, &["lightly damped pole"]);
    assert!(!stderr.contains("grid spacing"), "{stderr}");
    // The MG-4's own resonance (ζ = 0.097) on a Monte Carlo grid of 10 points to 300 Hz.
    let f = study_file(
        &dir,
        "mc.toml",
        &format!("{MC}[grid]\nstart = \"1 Hz\"\nstop = \"300 Hz\"\npoints = 10\n"),
    );
    let stderr = warned(&f, &["grid spacing near", "resolving the peak needs ≤"]);
    assert!(!stderr.contains("lightly damped"), "{stderr}");
}

#[test]
fn an_unstable_loop_names_the_keys_that_set_it_and_the_suspect_value() {
    let dir = scratch("unstable-keys");
    // H a hundred times too small: inside the range of validity, unstable, far from a DTG's.
    let f = study_file(
        &dir,
        "h.toml",
        &format!("{MC}[gyro]\nangular_momentum = \"1.5e-5 N*m*s\"\n"),
    );
    refused_by_both(
        &dir,
        &f,
        &[
            "not closed-loop stable",
            "gyro.angular_momentum = 1.5e-5 N*m*s",
            "gyro.inertia = 1.4e-6 kg*m^2",
            "gyro.loop.gain = 219 1/s",
            "far from any DTG's",
            "g*cm^2/s",
        ],
    );
    // A loop gain too high for the MG-4 rotor: the keys are named, nothing called far.
    let f = study_file(
        &dir,
        "k.toml",
        &format!("{MC}[gyro.loop]\ngain = \"800 1/s\"\n"),
    );
    let o = gyrotol(&["check", &f]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("gyro.loop.gain = 800 1/s")
            && o.stderr.contains("gyro.loop w(s) poles at 56.0000 Hz")
            && !o.stderr.contains("far from"),
        "{}",
        o.stderr
    );
}

#[test]
fn a_mark_between_grid_points_says_which_point_it_used() {
    let dir = scratch("mark-nearest");
    let f = study_file(
        &dir,
        "m.toml",
        &format!(
            "{SWEEP}[grid]\nhz = [10, 20, 40]\n[[plot]]\nfile = \"p.png\"\nquantity = \"err_complex\"\ncases = [\"c\"]\nmark_hz = [33]\n"
        ),
    );
    warned(&f, &["mark_hz[0]", "33 Hz", "nearest, 40 Hz"]);
}

#[test]
fn resonance_warnings_judge_the_grid_the_command_line_gives() {
    let dir = scratch("coarse-grid-override");
    // The file's 1 Hz grid misses the 169.93 Hz peak (ζ = 0.0059, needs ≤ 0.662 Hz) ...
    let f = study_file(
        &dir,
        "g.toml",
        &format!(
            "{SWEEP}[gyro.loop]\ngain = \"20 1/s\"\n[grid]\nstart = \"1 Hz\"\nstop = \"300 Hz\"\npoints = 300\n"
        ),
    );
    // ... but `point --freq` replaces it with a 0.1 Hz grid about the peak: no spacing warning.
    let o = gyrotol(&["point", &f, "--freq", "160:180:201"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stderr.contains("lightly damped pole"), "{}", o.stderr);
    assert!(!o.stderr.contains("grid spacing"), "{}", o.stderr);
    // And a coarse --freq over the MG-4's own resonance (ζ = 0.097 near 164 Hz) warns
    // although the default grid (1 to 100 Hz) holds no pole.
    let o = gyrotol(&["point", "--freq", "1:300:10"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stderr.contains("grid spacing near"), "{}", o.stderr);
}
