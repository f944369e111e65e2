//! The library's error type: every message names the file, key and value at fault.

use std::path::PathBuf;

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value in a study file or on the command line.
    #[error("{location}: `{key}` = {value}: {reason}")]
    Invalid {
        location: String,
        key: String,
        value: String,
        reason: String,
    },
    /// TOML syntax, an unknown key, or a value of the wrong type.
    #[error("{location}: {message}")]
    Syntax { location: String, message: String },
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error(
        "{location}: the {channel} rebalance loop is not closed-loop stable: \
         poles with non-negative real part at {roots}; the loop is set by {keys}"
    )]
    UnstableLoop {
        location: String,
        channel: String,
        roots: String,
        /// The keys that set the closed loop, with their values, and which lie
        /// far from any DTG's.
        keys: String,
    },
    /// A metric that came out NaN or infinite: never binned or written silently.
    #[error(
        "{samples} gave a non-finite error metric at {freq}{elsewhere}: \
         the factors or the grid reach values the model cannot evaluate; \
         narrow the distributions or the grid{backend_hint}"
    )]
    NonFinite {
        /// "3 of 1048576 samples", or "some samples" where the backend cannot count.
        samples: String,
        /// "10 Hz", or what else the metric was.
        freq: String,
        /// ", and at N other frequencies", or empty.
        elsewhere: String,
        /// What else to try on the backend that ran it (empty on the CPU).
        backend_hint: String,
    },
    /// An exact sum that left its ±2¹²⁷ range.
    #[error(
        "the exact sums of the error metric overflow their range (±2^127) at {freq}: \
         narrow the distributions or the grid"
    )]
    SumOverflow { freq: String },
    #[error("{dir} already holds results ({file}); pass --force to overwrite them")]
    OutputExists { dir: PathBuf, file: String },
    #[error("{path} exists; pass --force to overwrite it")]
    FileExists { path: PathBuf },
    /// Another run holds the directory's lock.
    #[error("{dir} is in use by another gyrotol run{holder}; wait for it to finish or choose another --out")]
    OutputInUse { dir: PathBuf, holder: String },
    /// An output path that cannot be used as given.
    #[error("{path}: {reason}")]
    OutputPath { path: PathBuf, reason: String },
    #[error("writing {path}: {message}")]
    Output { path: PathBuf, message: String },
    /// More memory than the machine has: refused before it is allocated.
    #[error("{what} needs about {needed} of memory; this run may use {usable}")]
    TooLarge {
        what: String,
        needed: String,
        usable: String,
    },
    #[error("GPU: {0}")]
    Gpu(String),
    /// The GPU backend was asked for and no adapter admits it.
    #[error(
        "GPU: no GPU adapter found (on Debian, mesa-vulkan-drivers provides the lavapipe software adapter)"
    )]
    NoGpuAdapter,
    #[error("{0}")]
    Unsupported(String),
    /// A study path that is not a readable study: a directory, too large, not UTF-8.
    #[error("{path}: {reason}")]
    StudyFile { path: PathBuf, reason: String },
}

/// A frequency for a message, "10 Hz" or "1e-300 Hz".
pub fn format_hz(hz: f64) -> String {
    format!("{} Hz", crate::units::Compact(hz))
}

impl Error {
    /// A non-finite metric from the GPU also says that the CPU's f64 may
    /// evaluate it (`kind`: the backend that ran); any other error is as it is.
    pub fn on_backend(self, kind: &str) -> Error {
        match self {
            Error::NonFinite {
                samples,
                freq,
                elsewhere,
                ..
            } if kind == "gpu" => Error::NonFinite {
                samples,
                freq,
                elsewhere,
                backend_hint: ", or evaluate it on the CPU (--backend cpu): the GPU computes \
                               in float32, whose range ends at 3.4e38, the CPU in float64"
                    .into(),
            },
            e => e,
        }
    }

    pub fn invalid(
        location: impl Into<String>,
        key: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            location: location.into(),
            key: key.into(),
            value: crate::units::compact_text(&value.into()),
            reason: reason.into(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause,
        }
    }

    pub fn output(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Error::Output {
            path: path.into(),
            message: message.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_gpus_non_finite_metric_points_to_the_cpu() {
        let e = || Error::NonFinite {
            samples: "3 of 4096 samples".into(),
            freq: "10 Hz".into(),
            elsewhere: String::new(),
            backend_hint: String::new(),
        };
        let gpu = e().on_backend("gpu").to_string();
        assert!(
            gpu.contains("3 of 4096 samples") && gpu.contains("--backend cpu"),
            "{gpu}"
        );
        assert!(!e().on_backend("cpu").to_string().contains("--backend"));
        let other = Error::SumOverflow {
            freq: "1 Hz".into(),
        };
        assert!(!other.on_backend("gpu").to_string().contains("--backend"));
    }
}
