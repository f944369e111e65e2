//! Shards of a Monte Carlo run and their part files (`run --shard K/N`,
//! `merge`). Shard K of N takes a contiguous, tile-aligned share of the sample
//! range; its part file holds its exact accumulators with what identifies the
//! run, so that `merge` can check the parts belong together, cover [0, N)
//! exactly, and give the bits one run gives.
//!
//! A part file: the magic `GYROPART`, a little-endian u64 header length, the
//! header as JSON, then the accumulators (`stats::state`). The header carries
//! the payload's SHA-256, the format version and the study's text.

use crate::engine::{BackendInfo, SPAN};
use crate::error::{Error, Result};
use crate::stats::accumulator::Accumulators;
use crate::stats::state;
use crate::study::{sha256_hex, DesignName};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The first bytes of every part file.
pub const MAGIC: &[u8; 8] = b"GYROPART";

/// The layout of part files this gyrotol reads and writes.
pub const FORMAT: u32 = 1;

/// The unit shards are cut in: the GPU's block of row sums (a multiple of the
/// CPU's tile), so that every backend sums the same samples together whether
/// the run is sharded or not, and the bits agree.
pub const GRANULE: u64 = SPAN;

/// The samples of shard `k` of `n` over `samples`: whole granules, contiguous,
/// shared out as evenly as they go.
pub fn range(k: u64, n: u64, samples: u64) -> Range<u64> {
    let granules = samples.div_ceil(GRANULE);
    let start = (k * granules / n) * GRANULE;
    let end = (((k + 1) * granules / n) * GRANULE).min(samples);
    start.min(samples)..end
}

/// Why `--shard K/N` cannot split `samples`: None when it can.
pub fn refusal(k: u64, n: u64, samples: u64) -> Option<String> {
    let tiles = samples.div_ceil(GRANULE);
    if n == 0 {
        Some("N, the number of shards, must be at least 1".into())
    } else if k >= n {
        Some(format!("K counts from 0, so it must be below N = {n}"))
    } else if n > tiles {
        Some(format!(
            "{samples} samples make {tiles} block(s) of {GRANULE}, and each shard needs at least one: \
             use at most {tiles} shards"
        ))
    } else {
        None
    }
}

/// What identifies a shard's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartHeader {
    pub format: u32,
    pub gyrotol_version: String,
    /// The study's name, its file as given on the command line, and its text
    /// (so that `merge` needs nothing else).
    pub study: String,
    pub study_path: String,
    pub study_text: String,
    /// SHA-256 of the resolved study (every input as gyrotol uses it).
    pub study_hash: String,
    pub seed: u64,
    pub design: DesignName,
    /// N, the run's samples.
    pub samples: u64,
    pub shard: u64,
    pub shards: u64,
    /// [start, end) of the samples this part evaluated.
    pub range: [u64; 2],
    pub backend: BackendInfo,
    pub elapsed_s: f64,
    /// A checkpoint of `samples = "auto"`: the round it was in (None otherwise).
    #[serde(default)]
    pub round_target: Option<u64>,
    /// SHA-256 and length of the accumulators that follow the header.
    pub payload_sha256: String,
    pub payload_bytes: u64,
}

/// A part's file name in its directory.
pub fn file_name(k: u64, n: u64) -> String {
    format!("part-{k}-of-{n}.gyropart")
}

/// Write a part: to a temporary name, synced, then renamed, so that a part
/// file is whole or absent.
pub fn write(dir: &Path, header: &PartHeader, acc: &Accumulators) -> Result<PathBuf> {
    let path = dir.join(file_name(header.shard, header.shards));
    write_to(&path, header, acc)?;
    Ok(path)
}

/// A part file (or a checkpoint, which has the same layout) at `path`.
pub fn write_to(path: &Path, header: &PartHeader, acc: &Accumulators) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let payload = state::encode(acc);
    let mut header = header.clone();
    header.payload_sha256 = sha256_hex(&payload);
    header.payload_bytes = payload.len() as u64;
    let json = serde_json::to_vec(&header).expect("a part header serializes");
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp"));
    let fail = |e: std::io::Error| Error::Output {
        path: tmp.clone(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::Output {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut f = std::fs::File::create(&tmp).map_err(fail)?;
    f.write_all(MAGIC).map_err(fail)?;
    f.write_all(&(json.len() as u64).to_le_bytes())
        .map_err(fail)?;
    f.write_all(&json).map_err(fail)?;
    f.write_all(&payload).map_err(fail)?;
    f.sync_all().map_err(fail)?;
    std::fs::rename(&tmp, path).map_err(fail)?;
    Ok(())
}

/// A part file read back and checked on its own: magic, format, version and
/// checksum. The error names the file.
pub fn read(path: &Path) -> Result<(PartHeader, Accumulators)> {
    let refuse = |why: String| Error::invalid(path.display().to_string(), "part", "(file)", why);
    let bytes = std::fs::read(path).map_err(|e| refuse(format!("cannot be read: {e}")))?;
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(refuse(
            "is not a gyrotol part file (no GYROPART header)".into(),
        ));
    }
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let header_end = 16u64
        .checked_add(len)
        .filter(|&e| e <= bytes.len() as u64)
        .ok_or_else(|| refuse("is truncated inside its header".into()))?
        as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[16..header_end])
        .map_err(|e| refuse(format!("has a damaged header: {e}")))?;
    let format = header.get("format").and_then(|f| f.as_u64());
    let version = header
        .get("gyrotol_version")
        .and_then(|v| v.as_str())
        .unwrap_or("?");
    if format != Some(FORMAT as u64) || version != env!("CARGO_PKG_VERSION") {
        return Err(refuse(format!(
            "was written by gyrotol {version} (part format {}); this is gyrotol {} (format {FORMAT}): \
             rerun the shard with this version",
            format.map_or("?".into(), |f| f.to_string()),
            env!("CARGO_PKG_VERSION")
        )));
    }
    let header: PartHeader =
        serde_json::from_value(header).map_err(|e| refuse(format!("has a damaged header: {e}")))?;
    let payload = &bytes[header_end..];
    if payload.len() as u64 != header.payload_bytes {
        return Err(refuse(format!(
            "is truncated or padded: {} bytes of accumulators where its header says {}",
            payload.len(),
            header.payload_bytes
        )));
    }
    if sha256_hex(payload) != header.payload_sha256 {
        return Err(refuse(
            "is corrupted: its accumulators do not match their checksum".into(),
        ));
    }
    let acc =
        state::decode(payload).map_err(|e| refuse(format!("has damaged accumulators: {e}")))?;
    Ok((header, acc))
}

/// The parts of one run, checked to belong together and to cover [0, N)
/// exactly once, merged in shard order.
pub struct Merged {
    pub first: PartHeader,
    pub acc: Accumulators,
    /// The evaluation time of all parts together.
    pub elapsed_s: f64,
    pub backend: BackendInfo,
}

pub fn merge(
    parts: Vec<(PathBuf, PartHeader, Accumulators)>,
    mixed_backends: bool,
) -> Result<Merged> {
    let Some((first_path, first, _)) = parts.first().cloned() else {
        return Err(Error::invalid(
            "merge",
            "DIR",
            "(no part files)",
            "found no part-K-of-N.gyropart file in the directories given",
        ));
    };
    let name = |p: &Path| p.display().to_string();
    for (path, h, _) in &parts {
        let differs = |what: &str, a: String, b: String| {
            Error::invalid(
                name(path),
                what,
                a,
                format!(
                    "differs from {}'s {b}: the parts are of different runs",
                    name(&first_path)
                ),
            )
        };
        if h.seed != first.seed {
            return Err(differs("seed", h.seed.to_string(), first.seed.to_string()));
        }
        if h.design != first.design {
            return Err(differs(
                "design",
                format!("{:?}", h.design),
                format!("{:?}", first.design),
            ));
        }
        if h.samples != first.samples {
            return Err(differs(
                "samples",
                h.samples.to_string(),
                first.samples.to_string(),
            ));
        }
        if h.shards != first.shards {
            return Err(differs(
                "shards",
                h.shards.to_string(),
                first.shards.to_string(),
            ));
        }
        // After the sampling, which the resolved study holds too, so that a
        // refusal names the most telling difference.
        if h.study_hash != first.study_hash {
            return Err(differs(
                "study",
                h.study.clone(),
                format!("study ({})", first.study),
            ));
        }
        if h.backend.kind != first.backend.kind && !mixed_backends {
            return Err(Error::invalid(
                name(path),
                "backend",
                &h.backend.kind,
                format!(
                    "differs from {}'s {}: parts from different backends agree statistically, \
                     not bit for bit; pass --mixed-backends to merge them anyway",
                    name(&first_path),
                    first.backend.kind
                ),
            ));
        }
        if range(h.shard, h.shards, h.samples) != (h.range[0]..h.range[1]) {
            return Err(Error::invalid(
                name(path),
                "range",
                format!("{}..{}", h.range[0], h.range[1]),
                format!("is not shard {} of {}'s range", h.shard, h.shards),
            ));
        }
    }
    let n = first.shards;
    let mut by_shard: Vec<Option<usize>> = vec![None; n as usize];
    for (i, (path, h, _)) in parts.iter().enumerate() {
        if let Some(j) = by_shard[h.shard as usize] {
            return Err(Error::invalid(
                name(path),
                "shard",
                format!("{}/{n}", h.shard),
                format!("is given twice (also {})", name(&parts[j].0)),
            ));
        }
        by_shard[h.shard as usize] = Some(i);
    }
    let missing: Vec<String> = by_shard
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_none())
        .map(|(k, _)| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::invalid(
            "merge",
            "shards",
            missing.join(", "),
            format!(
                "missing: the run's {} samples need all {n} shards ({} found)",
                first.samples,
                parts.len()
            ),
        ));
    }
    let mut acc = Accumulators::new(
        parts[0].2.specs.len(),
        parts[0].2.specs[0].frequencies.len(),
    );
    let mut elapsed_s = 0.0;
    let kinds: std::collections::BTreeSet<&str> =
        parts.iter().map(|p| p.1.backend.kind.as_str()).collect();
    for i in by_shard.into_iter().flatten() {
        let (path, h, part) = &parts[i];
        if part.specs.len() != acc.specs.len()
            || part.specs[0].frequencies.len() != acc.specs[0].frequencies.len()
            || part.joint.n != h.range[1] - h.range[0]
        {
            return Err(Error::invalid(
                name(path),
                "part",
                "(accumulators)",
                "does not hold the accumulators its header describes",
            ));
        }
        acc.merge(part);
        elapsed_s += h.elapsed_s;
    }
    let backend = if kinds.len() == 1 {
        first.backend.clone()
    } else {
        BackendInfo {
            kind: kinds.into_iter().collect::<Vec<_>>().join("+"),
            name: "mixed".into(),
            device_type: String::new(),
            driver: String::new(),
        }
    };
    Ok(Merged {
        first,
        acc,
        elapsed_s,
        backend,
    })
}

/// Every part file in `dirs` (files named part-K-of-N.gyropart), in name order.
pub fn find(dirs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| {
            Error::invalid(
                dir.display().to_string(),
                "DIR",
                "(directory)",
                format!("cannot be read: {e}"),
            )
        })?;
        for e in entries.flatten() {
            let p = e.path();
            let is_part = p
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".gyropart"));
            if is_part {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::TILE;

    #[test]
    fn shards_cover_the_samples_in_whole_tiles() {
        for samples in [TILE, 3 * TILE + 5, 1000 * TILE, 7 * TILE] {
            for n in 1..=samples.div_ceil(GRANULE).min(9) {
                let mut next = 0;
                for k in 0..n {
                    let r = range(k, n, samples);
                    assert_eq!(r.start, next);
                    assert!(r.start.is_multiple_of(GRANULE) && r.end > r.start);
                    next = r.end;
                }
                assert_eq!(next, samples);
            }
        }
        assert!(refusal(3, 3, 1000).is_some());
        assert!(refusal(0, 0, 1000).is_some());
        assert!(refusal(0, 5, GRANULE * 4).is_some());
        assert!(refusal(3, 4, GRANULE * 4).is_none());
    }
}
