//! The command line's values, the binary's alone (the library knows no flags): `--samples`, `--seed`, `--design`, `--backend` and
//! `--threads` of `run`, checked against the study they override as its own
//! keys are (so that a refusal names the flag, not the key); `point`'s flags
//! and `--freq`.

use gyrotol::error::{Error, Result};
use gyrotol::model::factors::Factor;
use gyrotol::model::validity;
use gyrotol::sampling::distributions::Distribution;
use gyrotol::study::grid;
use gyrotol::study::reduction::{Reduction, MAX_CALIBRATION};
use gyrotol::study::validate::{self, Blame, Origin, Setting};
use gyrotol::study::Study;
use gyrotol::study::{refusal, Refusal};
use gyrotol::study::{BackendName, DesignName};
use gyrotol::study::{Samples, Sampling};
use gyrotol::units::{self, Kind};

pub const LOCATION: &str = "command line";

/// The run options by their flags, for the library's messages.
pub const FLAGS: gyrotol::run::OptionNames = gyrotol::run::OptionNames {
    location: LOCATION,
    out: "--out",
    force: "--force",
    resume: "--resume",
    checkpoint: "--checkpoint",
    shard: "--shard",
    samples: "--samples",
    mixed_backends: "--mixed-backends",
};

/// `point --out FILE`: a table by its extension (a directory or a missing
/// parent is `files::check_out_file`'s to say, first).
pub fn out_file(path: &std::path::Path) -> Result<()> {
    out_file_of("--out", path)
}

/// As `out_file`, for the file flag `flag`.
pub fn out_file_of(flag: &str, path: &std::path::Path) -> Result<()> {
    let table = matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("parquet" | "csv")
    );
    let parent_is_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.is_dir(),
        _ => true,
    };
    if table || path.is_dir() || !parent_is_dir {
        return Ok(());
    }
    Err(refuse(
        flag,
        &path.display().to_string(),
        "the output file must end in .parquet or .csv",
    ))
}

/// Where a run's output directory comes from, for messages.
pub const RUN_OUT: &str = "the output directory: --out, or the study's outputs.dir";

fn refuse(flag: &str, value: &str, reason: impl Into<String>) -> Error {
    Error::invalid(LOCATION, flag, value, reason)
}

/// `--samples`: a whole number (1e6 allowed) or "auto", which stops where the
/// study's `half_width` and `max_samples` say.
pub fn samples(text: &str, sampling: &Sampling) -> Result<Samples> {
    if text == "auto" {
        return Ok(Samples::Auto {
            half_width: sampling.half_width,
            max: sampling.max_samples,
        });
    }
    // A whole number as written first: through f64, 2^64 − 1 rounds up to 2^64.
    if let Ok(n) = text.trim().parse::<u64>() {
        return match n {
            0 => Err(refuse(
                "--samples",
                text,
                "must be a whole number of at least 1",
            )),
            n => Ok(Samples::Fixed(n)),
        };
    }
    let n: f64 = text.trim().parse().map_err(|_| {
        refuse(
            "--samples",
            text,
            "give a whole number such as 1000000 or 1e6, or \"auto\"",
        )
    })?;
    match gyrotol::study::raw::count_from_f64(n) {
        Ok(0) => Err(refuse(
            "--samples",
            text,
            "must be a whole number of at least 1",
        )),
        Ok(n) => Ok(Samples::Fixed(n)),
        Err(why) => Err(refuse(
            "--samples",
            text,
            format!("{why}; give a whole number of at least 1"),
        )),
    }
}

pub fn design(text: &str) -> Result<DesignName> {
    match text {
        "mc" => Ok(DesignName::Mc),
        "lhs" => Ok(DesignName::Lhs),
        "sobol" => Ok(DesignName::Sobol),
        _ => Err(refuse("--design", text, "must be mc, lhs or sobol")),
    }
}

pub fn backend(text: &str) -> Result<BackendName> {
    match text {
        "auto" => Ok(BackendName::Auto),
        "gpu" => Ok(BackendName::Gpu),
        "cpu" => Ok(BackendName::Cpu),
        _ => Err(refuse("--backend", text, "must be auto, gpu or cpu")),
    }
}

/// The most CPU threads: more than a few per core only slows the evaluation
/// (2000 threads take 35× longer), and 100 000 never start. At least 64, so
/// that a thread count chosen on one machine still runs on a smaller one.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (4 * cores).clamp(64, 1024)
}

/// `--shard K/N`: shard K (from 0) of N, both whole numbers. Whether N shards
/// fit the run's samples is checked with them (`analysis::shard::refusal`).
pub fn shard(text: &str) -> Result<(u64, u64)> {
    let parsed = text
        .split_once('/')
        .and_then(|(k, n)| Some((k.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?)));
    match parsed {
        Some((k, n)) if n == 0 => Err(refuse(
            "--shard",
            text,
            format!("N, the number of shards, must be at least 1 (K/N = {k}/{n})"),
        )),
        Some((k, n)) if k >= n => Err(refuse(
            "--shard",
            text,
            format!(
                "K counts from 0, so it must be below N = {n}: shards 0/{n} to {}/{n}",
                n - 1
            ),
        )),
        Some(kn) => Ok(kn),
        None => Err(refuse(
            "--shard",
            text,
            "is K/N, shard K (from 0) of N, for example 0/4",
        )),
    }
}

/// `--checkpoint`: an interval of at least 0.1 s and at most a day, or `off`.
pub fn checkpoint(text: &str) -> Result<Option<std::time::Duration>> {
    if text.trim() == "off" {
        return Ok(None);
    }
    let why = "is an interval such as 60s, 5m, 1h or 0.5s (0.1 s to 1 day), or off";
    // `5m` is minutes here: an interval is never metres.
    let minutes = text
        .trim()
        .strip_suffix('m')
        .filter(|n| n.trim().parse::<f64>().is_ok())
        .map(|n| format!("{n} min"));
    let q = gyrotol::units::parse(
        minutes.as_deref().unwrap_or(text),
        gyrotol::units::Kind::Time,
    )
    .map_err(|e| refuse("--checkpoint", text, format!("{why}: {e}")))?;
    if !(q.si >= 0.1 && q.si <= 86400.0) {
        return Err(refuse("--checkpoint", text, why.to_string()));
    }
    Ok(Some(std::time::Duration::from_secs_f64(q.si)))
}

/// `--threads`: 1 to [`max_threads`].
pub fn threads(n: usize) -> Result<usize> {
    let limit = max_threads();
    if n == 0 || n > limit {
        return Err(refuse(
            "--threads",
            &n.to_string(),
            format!(
                "must be between 1 and {limit} (4 per available core, at least 64, at most 1024)"
            ),
        ));
    }
    Ok(n)
}

/// The overrides `run` takes, as typed.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunFlags<'a> {
    pub samples: Option<&'a str>,
    pub seed: Option<u64>,
    pub design: Option<&'a str>,
    pub backend: Option<&'a str>,
    pub threads: Option<usize>,
}

/// A study with the overrides applied, and the CPU threads asked for.
#[derive(Debug, Clone)]
pub struct Applied {
    pub study: Study,
    pub threads: Option<usize>,
    /// Each flag that changed the file's sampling, in words: "--samples 2000
    /// (the file: 3000)"; a flag that repeats the file's value is not one.
    pub overridden: Vec<String>,
}

impl RunFlags<'_> {
    /// The study with these overrides, refused where the study's kind does not
    /// sample or where the overridden sampling fails the study's own checks.
    pub fn apply(&self, study: &Study) -> Result<Applied> {
        let seed = self.seed.map(|s| s.to_string());
        let thread_count = self.threads.map(|t| t.to_string());
        let given = [
            ("--samples", self.samples),
            ("--seed", seed.as_deref()),
            ("--design", self.design),
            ("--backend", self.backend),
            ("--threads", thread_count.as_deref()),
        ];
        if !study.kind.is_sampled() {
            if let Some((flag, Some(value))) = given.iter().find(|(_, v)| v.is_some()) {
                return Err(refuse(
                    flag,
                    value,
                    format!(
                        "the study is of kind {}; {flag} applies to monte_carlo, allocate and \
                         uncertainty studies",
                        study.kind.name()
                    ),
                ));
            }
        }
        let mut out = study.clone();
        if let Some(text) = self.samples {
            out.sampling.samples = samples(text, &study.sampling)?;
        }
        if let Some(seed) = self.seed {
            out.sampling.seed = seed;
        }
        if let Some(text) = self.design {
            out.sampling.design = design(text)?;
        }
        if let Some(text) = self.backend {
            out.backend = backend(text)?;
        }
        let flag = |setting: Setting| -> Option<Origin> {
            let (flag, value) = match setting {
                Setting::Samples => ("--samples", self.samples?),
                Setting::Design => ("--design", self.design?),
                _ => return None,
            };
            Some(Origin {
                location: LOCATION.into(),
                key: flag.into(),
                value: value.into(),
            })
        };
        let file = |setting: Setting| Origin {
            location: study.source.clone(),
            key: setting.key().into(),
            value: setting.value(&out.sampling, &out.allocation, &out.sensitivity),
        };
        validate::sampling(
            out.kind,
            &out.sampling,
            out.defects.random().len(),
            &out.allocation,
            &out.sensitivity,
            &Blame {
                origin: &flag,
                fallback: &file,
            },
        )?;
        if let Some(n) = self.threads {
            threads(n)?;
            if out.backend == BackendName::Gpu {
                return Err(refuse(
                    "--threads",
                    &n.to_string(),
                    "sets the CPU backend's threads, and this run uses the gpu backend",
                ));
            }
        }
        let overridden = overridden(&study.sampling, &out.sampling);
        Ok(Applied {
            study: out,
            threads: self.threads,
            overridden,
        })
    }
}

/// The sampling keys `run` changed from `file`'s, as the flags that did it.
fn overridden(file: &Sampling, run: &Sampling) -> Vec<String> {
    let samples = |s: &Samples| match s {
        Samples::Fixed(n) => n.to_string(),
        Samples::Auto { .. } => "auto".to_string(),
    };
    let design = |d| validate::design_name(d).to_string();
    [
        ("--samples", samples(&run.samples), samples(&file.samples)),
        ("--seed", run.seed.to_string(), file.seed.to_string()),
        ("--design", design(run.design), design(file.design)),
    ]
    .into_iter()
    .filter(|(_, given, in_file)| given != in_file)
    .map(|(flag, given, in_file)| format!("{flag} {given} (the file: {in_file})"))
    .collect()
}

/// `--freq`: START:STOP:POINTS with an optional fourth field lin or log (Hz, or
/// with units), or a comma-separated list; and a note when a list was not in
/// increasing order (it is sorted).
pub fn freq_noted(text: &str) -> Result<(Vec<f64>, Option<String>)> {
    let bad = |reason: &str| refuse("--freq", text, reason);
    let hz = |s: &str| -> Result<f64> {
        let s = s.trim();
        let v = match s.parse::<f64>() {
            Ok(v) => v,
            Err(_) => {
                units::parse(s, Kind::Frequency)
                    .map_err(|e| refuse("--freq", text, e.to_string()))?
                    .si
            }
        };
        if !v.is_finite() {
            return Err(bad("every frequency must be a finite number of Hz"));
        }
        if v <= 0.0 {
            return Err(bad(
                "every frequency must be above 0 Hz (W_y0 vanishes at 0 Hz)",
            ));
        }
        gyrotol::model::validity::FREQUENCY
            .check(v)
            .map_err(|reason| bad(&reason))
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.len() {
        1 => {}
        3 | 4 => {
            let (start, stop) = (hz(parts[0])?, hz(parts[1])?);
            let points: u64 = parts[2]
                .trim()
                .parse()
                .map_err(|_| bad("POINTS must be a whole number"))?;
            if points == 0 || points > grid::MAX_POINTS || stop < start {
                return Err(bad(&format!(
                    "use START:STOP:POINTS with 0 < START ≤ STOP and 1 ≤ POINTS ≤ {}",
                    grid::MAX_POINTS
                )));
            }
            if (points == 1) != (stop == start) {
                return Err(bad(
                    "one point needs START = STOP, and START = STOP gives one point",
                ));
            }
            let log = match parts.get(3).map(|s| s.trim()) {
                None | Some("lin") | Some("linear") => false,
                Some("log") => true,
                Some(_) => return Err(bad("the fourth field is the spacing: lin or log")),
            };
            let points = points as usize;
            let list = if log {
                grid::logarithmic(start, stop, points)
            } else {
                grid::linear(start, stop, points)
            };
            grid::distinct(&list, log).map_err(|reason| bad(&reason))?;
            return Ok((list, None));
        }
        _ => {
            return Err(bad(
                "use START:STOP:POINTS[:lin|log] or a comma-separated list",
            ))
        }
    }
    let written = text.split(',').map(hz).collect::<Result<Vec<f64>>>()?;
    let mut list = written.clone();
    grid::list_in_order(&mut list).map_err(|reason| bad(&reason))?;
    let note = grid::sorted_note(&written, &list);
    Ok((list, note))
}

/// `point`'s flags: factor values, the bench amplitude and the grid, each
/// held to the rules the same value obeys in a study file.
#[derive(Debug, Clone, Default)]
pub struct PointFlags<'a> {
    /// (factor, its flag, the value as written), for the flags given.
    pub factors: Vec<(Factor, &'static str, &'a str)>,
    pub amplitude: Option<&'a str>,
    pub freq: Option<&'a str>,
    pub reduction: Option<&'a str>,
    pub calibration: Option<&'a str>,
}

impl PointFlags<'_> {
    /// The study with the flags' values in place of its own.
    pub fn apply(&self, study: &Study) -> Result<Study> {
        let mut out = study.clone();
        for &(factor, flag, text) in &self.factors {
            if let Some(other) = factor.alternative() {
                if self.factors.iter().any(|(f, _, _)| *f == other) {
                    return Err(refuse(
                        flag,
                        text,
                        format!(
                            "give --{} or {flag}, not both",
                            other.key().replace('_', "-")
                        ),
                    ));
                }
            }
            let q =
                units::parse(text, factor.kind()).map_err(|e| refuse(flag, text, e.to_string()))?;
            let value = Distribution::constant(q.si);
            if let Some(Refusal::Distribution(reason) | Refusal::Value(reason)) =
                refusal(factor, &value)
            {
                return Err(refuse(flag, text, reason));
            }
            out.defects.set(factor, value, text.to_string());
        }
        if let Some(text) = self.amplitude {
            let q = units::parse(text, Kind::AngularRate)
                .map_err(|e| refuse("--amplitude", text, e.to_string()))?;
            out.bench.amplitude = validity::AMPLITUDE
                .check(q.si)
                .map_err(|reason| refuse("--amplitude", text, reason))?;
            if out.bench.amplitude > out.gyro.range {
                return Err(gyrotol::study::bench::amplitude_refusal(
                    "command line".into(),
                    "--amplitude",
                    text,
                    out.gyro.range,
                    None,
                ));
            }
        }
        if let Some(text) = self.freq {
            let (list, note) = freq_noted(text)?;
            out.grid = list;
            if let Some(note) = note {
                out.warnings
                    .push(format!("command line: `--freq` = {text}: {note}"));
            }
        }
        out.reduction = self.reduction(&out.reduction, &out.gyro)?;
        Ok(out)
    }

    /// `--reduction` and `--calibration` over the study's `[reduction]`.
    fn reduction(
        &self,
        study: &Reduction,
        study_gyro: &gyrotol::model::gyro::Gyro,
    ) -> Result<Reduction> {
        let calibration = match self.calibration {
            None => None,
            Some(text) => Some(
                text.split(',')
                    .map(|f| {
                        let q = units::parse(f.trim(), Kind::Frequency)
                            .map_err(|e| refuse("--calibration", text, e.to_string()))?;
                        validity::FREQUENCY
                            .check(q.si)
                            .map_err(|reason| refuse("--calibration", text, reason))
                    })
                    .collect::<Result<Vec<f64>>>()?,
            ),
        };
        if let Some(Err(reason)) = calibration
            .as_ref()
            .map(|c| gyrotol::study::grid::list_in_order(&mut c.clone()))
        {
            return Err(refuse(
                "--calibration",
                self.calibration.unwrap_or_default(),
                reason,
            ));
        }
        if let Some(reason) = calibration
            .as_ref()
            .and_then(|c| gyrotol::study::reduction::calibration_refusal(study_gyro, c))
        {
            return Err(refuse(
                "--calibration",
                self.calibration.unwrap_or_default(),
                reason,
            ));
        }
        if calibration
            .as_ref()
            .is_some_and(|c| c.len() > MAX_CALIBRATION)
        {
            return Err(refuse(
                "--calibration",
                self.calibration.unwrap_or_default(),
                format!("give 1 to {MAX_CALIBRATION} frequencies"),
            ));
        }
        match (self.reduction, calibration) {
            (Some("direct"), Some(_)) => Err(refuse(
                "--calibration",
                self.calibration.unwrap_or_default(),
                "calibration frequencies belong to --reduction axis_corrected",
            )),
            (Some("direct"), None) => Ok(Reduction::Direct),
            (Some("axis_corrected"), Some(c)) => Ok(Reduction::AxisCorrected { calibration_hz: c }),
            (Some("axis_corrected"), None) => match study {
                Reduction::AxisCorrected { .. } => Ok(study.clone()),
                Reduction::Direct => Err(refuse(
                    "--reduction",
                    "axis_corrected",
                    "needs --calibration, e.g. --calibration 1Hz",
                )),
            },
            (Some(other), _) => Err(refuse("--reduction", other, "is direct or axis_corrected")),
            (None, Some(c)) => match study {
                Reduction::AxisCorrected { .. } => {
                    Ok(Reduction::AxisCorrected { calibration_hz: c })
                }
                Reduction::Direct => Err(refuse(
                    "--calibration",
                    self.calibration.unwrap_or_default(),
                    "belongs to --reduction axis_corrected",
                )),
            },
            (None, None) => Ok(study.clone()),
        }
    }
}
