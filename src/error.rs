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
        /// Kept as the error's source, so that a closed pipe or a full disk is
        /// found in the chain.
        #[source]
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
         narrow the distributions or the grid{}",
        if *on_gpu { GPU_RANGE } else { "" }
    )]
    NonFinite {
        /// "3 of 1048576 samples", or "some samples" where the backend cannot count.
        samples: String,
        /// "10 Hz", or what else the metric was.
        freq: String,
        /// ", and at N other frequencies", or empty.
        elsewhere: String,
        /// Evaluated on the GPU, in float32: the CPU's float64 may evaluate it.
        on_gpu: bool,
    },
    /// An exact sum that left its ±2¹²⁷ range.
    #[error(
        "the exact sums of the error metric overflow their range (±2^127) at {freq}: \
         narrow the distributions or the grid"
    )]
    SumOverflow { freq: String },
    /// Results a run would replace; the caller says how to allow it.
    #[error("{dir} already holds results ({file})")]
    OutputExists { dir: PathBuf, file: String },
    /// A file a command would replace; the caller says how to allow it.
    #[error("{path} exists")]
    FileExists { path: PathBuf },
    /// Another run holds the directory's lock.
    #[error("{dir} is in use by another gyrotol run{holder}")]
    OutputInUse { dir: PathBuf, holder: String },
    /// An output path that cannot be used as given.
    #[error("{path}: {reason}")]
    OutputPath { path: PathBuf, reason: String },
    #[error("writing {path}: {message}")]
    Output {
        path: PathBuf,
        message: String,
        /// The I/O error, where one is the cause (a full disk, a closed pipe).
        #[source]
        cause: Option<std::io::Error>,
    },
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

/// What a non-finite metric from the GPU adds: the CPU's float64 may evaluate it.
const GPU_RANGE: &str = ", or evaluate it on the CPU backend: the GPU computes in float32, \
                         whose range ends at 3.4e38, the CPU in float64";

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
            } => Error::NonFinite {
                samples,
                freq,
                elsewhere,
                on_gpu: kind == "gpu",
            },
            e => e,
        }
    }

    /// Whether the error is the user's to correct (a study, a value, a path:
    /// exit 2) rather than one met while computing or writing (exit 1).
    /// Exhaustive, so that a new kind of error is placed on purpose.
    pub fn is_users(&self) -> bool {
        match self {
            Error::Invalid { .. }
            | Error::Syntax { .. }
            | Error::Io { .. }
            | Error::UnstableLoop { .. }
            | Error::NonFinite { .. }
            | Error::SumOverflow { .. }
            | Error::OutputExists { .. }
            | Error::FileExists { .. }
            | Error::OutputInUse { .. }
            | Error::OutputPath { .. }
            | Error::TooLarge { .. }
            | Error::Unsupported(_)
            | Error::StudyFile { .. } => true,
            Error::Output { .. } | Error::Gpu(_) | Error::NoGpuAdapter => false,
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
            cause: None,
        }
    }

    /// A write that failed with `cause`, kept as the error's source.
    pub fn output_io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Error::Output {
            path: path.into(),
            message: cause.to_string(),
            cause: Some(cause),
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
            on_gpu: false,
        };
        let gpu = e().on_backend("gpu").to_string();
        assert!(
            gpu.contains("3 of 4096 samples") && gpu.contains("on the CPU backend"),
            "{gpu}"
        );
        assert!(!e().on_backend("cpu").to_string().contains("CPU"));
        let other = Error::SumOverflow {
            freq: "1 Hz".into(),
        };
        assert!(!other.on_backend("gpu").to_string().contains("CPU"));
    }
}
