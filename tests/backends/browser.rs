//! `report.html` in a real browser: headless Chromium renders the page of a
//! Monte Carlo run and of an allocation, and the rendered DOM holds the
//! verdict, the tables and the embedded figures; a screenshot is not blank.
//! Ignored where no Chromium is installed; required under
//! GYROTOL_REQUIRE_BROWSER=1 (CI).

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn require() -> bool {
    std::env::var("GYROTOL_REQUIRE_BROWSER").is_ok_and(|v| v == "1")
}

/// The Chromium on PATH (Debian's `chromium`, or another build's name).
pub fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ]
    .iter()
    .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
    .find(|p| p.is_file())
}

fn headless(browser: &Path, args: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--hide-scrollbars",
        ])
        .args(args)
        .output()
        .expect("chromium starts")
}

/// Render `page`: its DOM after loading, and a screenshot at `shot`.
fn render(browser: &Path, page: &Path, shot: &Path) -> String {
    let url = format!("file://{}", page.display());
    let dom = headless(browser, &["--dump-dom", &url]);
    assert!(
        dom.status.success(),
        "chromium --dump-dom: {}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let shot_arg = format!("--screenshot={}", shot.display());
    let o = headless(browser, &[&shot_arg, "--window-size=1200,1800", &url]);
    assert!(
        o.status.success() && shot.exists(),
        "chromium --screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&dom.stdout).into_owned()
}

/// The share of pixels that differ from the page's background (its most
/// common colour): text, tables and figures make it well above zero.
pub fn ink(png: &Path) -> f64 {
    let img = image::open(png).expect("a PNG").to_rgb8();
    let mut counts = std::collections::HashMap::new();
    for p in img.pixels() {
        *counts.entry(p.0).or_insert(0u64) += 1;
    }
    let background = counts.values().copied().max().unwrap_or(0);
    1.0 - background as f64 / (img.width() as u64 * img.height() as u64).max(1) as f64
}

pub fn reports_render_with_verdict_tables_and_figures() {
    let browser = chromium().expect(
        "no Chromium on PATH (install Debian's `chromium`; CI does, under GYROTOL_REQUIRE_BROWSER=1)",
    );
    let dir = scratch("browser");
    let mc = study_file(
        &dir,
        "mc.toml",
        "[study]\nname = \"report check\"\nkind = \"monte_carlo\"\nsamples = 20000\nseed = 4\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 60\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\nd = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n\
         [[spec]]\nmetric = \"complex\"\nmax_error = \"5 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
         [[spec]]\nmetric = \"drift\"\nmax_error = \"2 deg/h\"\nband = [\"10 Hz\", \"100 Hz\"]\n",
    );
    let out = dir.join("mc-out");
    let o = gyrotol(&[
        "run",
        &mc,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let page = out.join("report.html");
    let dom = render(&browser, &page, &dir.join("mc.png"));
    assert!(dom.contains("id=\"verdict\""), "no verdict in the DOM");
    assert!(
        dom.contains("PASS") || dom.contains("FAIL"),
        "the verdict says neither PASS nor FAIL"
    );
    assert!(
        dom.matches("<table").count() >= 2,
        "the specs and the per-spec table"
    );
    assert_eq!(
        dom.matches("src=\"data:image/png;base64,").count(),
        3,
        "three embedded figures"
    );
    assert!(dom.contains("Inputs and provenance") && dom.contains("report check"));
    assert!(
        !dom.contains("src=\"http"),
        "the page loads nothing from the network"
    );
    let shot = ink(&dir.join("mc.png"));
    assert!(
        shot > 0.02,
        "the screenshot is blank ({shot} of its pixels inked)"
    );
    eprintln!(
        "report.html (monte_carlo): {} of the screenshot's pixels inked",
        shot
    );
}
