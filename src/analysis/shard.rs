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
use sha2::{Digest, Sha256};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The first bytes of every part file.
pub const MAGIC: &[u8; 8] = b"GYROPART";

/// The layout of part files this gyrotol reads and writes: MAGIC, the header's
/// length (u64, little-endian), the header (JSON), the accumulators, and the
/// SHA-256 of everything before it (so that no byte of the header or the
/// accumulators can change unnoticed).
pub const FORMAT: u32 = 2;

/// The unit shards are cut in: the GPU's block of row sums (a multiple of the
/// CPU's tile), so that every backend sums the same samples together whether
/// the run is sharded or not, and the bits agree.
pub const GRANULE: u64 = SPAN;

/// The samples of shard `k` of `n` over `samples`: whole granules, contiguous,
/// shared out as evenly as they go.
pub fn range(k: u64, n: u64, samples: u64) -> Range<u64> {
    // In u128: k × granules overflows u64 for counts near 2^64.
    let granules = samples.div_ceil(GRANULE) as u128;
    let at = |k: u64| {
        let granule = k as u128 * granules / n as u128;
        (granule * GRANULE as u128).min(samples as u128) as u64
    };
    at(k)..at(k + 1)
}

/// The most shards a run is cut into: a Slurm array or an indexed Job is far
/// smaller, and `merge` keeps a slot per shard.
pub const MAX_SHARDS: u64 = 1_000_000;

/// Why `--shard K/N` cannot split `samples`: None when it can.
pub fn refusal(k: u64, n: u64, samples: u64) -> Option<String> {
    let tiles = samples.div_ceil(GRANULE);
    if n == 0 {
        Some("N, the number of shards, must be at least 1".into())
    } else if n > MAX_SHARDS {
        Some(format!("N is at most {MAX_SHARDS} shards"))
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

/// The fewest bytes a part of `study` takes: its header (the study text with
/// its escapes, the rest under 2 KB) and its accumulators with every
/// histogram empty (those of the samples only add to it).
pub fn least_part_bytes(study: &crate::study::Study) -> u64 {
    let empty =
        |freqs: usize| state::encode(&Accumulators::new(study.specs.len(), freqs)).len() as u64;
    let (one, two) = (empty(1), empty(2));
    let per_frequency = two - one;
    let freqs = study.grid.len() as u64;
    let header = study.text.len() as u64 + 2048;
    16 + header + one + per_frequency * freqs.saturating_sub(1) + 32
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

/// The temporary a part or checkpoint at `path` is written under, beside it:
/// `.NAME.tmp-PID`, which `output::files` recognizes as a temporary.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

/// Whether a part or checkpoint can be written at `path`: its temporary is
/// created and removed (a read-only directory, a pseudo file system, a name
/// too long), so that a run finds out before it computes, not after.
pub fn writable(path: &Path) -> std::result::Result<(), std::io::Error> {
    let tmp = temporary_path(path);
    crate::output::files::create_fresh(&tmp)?;
    std::fs::remove_file(&tmp)
}

/// A part file (or a checkpoint, which has the same layout) at `path`: to a
/// temporary name of this process, synced, renamed, and the directory synced,
/// so that a part is whole or absent, after a crash too.
pub fn write_to(path: &Path, header: &PartHeader, acc: &Accumulators) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let payload = state::encode(acc);
    let mut header = header.clone();
    header.payload_sha256 = sha256_hex(&payload);
    header.payload_bytes = payload.len() as u64;
    let json = serde_json::to_vec(&header).expect("a part header serializes");
    let tmp = temporary_path(path);
    let fail = |e: std::io::Error| Error::output_io(&tmp, e);
    std::fs::create_dir_all(dir).map_err(|e| Error::output_io(dir, e))?;
    let mut bytes = Vec::with_capacity(16 + json.len() + payload.len() + 32);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&payload);
    let digest = Sha256::digest(&bytes);
    bytes.extend_from_slice(&digest);
    // SIGTERM or Ctrl-C while it is written removes the temporary (a kill -9
    // leaves it to the next run's cleaning: `publish`, `run --shard`).
    let _guard = crate::output::interrupt::protect(vec![tmp.clone()], None);
    let written = (|| {
        let mut f = crate::output::files::create_fresh(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the directory.
        std::fs::File::open(dir)?.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    Ok(())
}

/// A part file's header, checked on its own: magic, format, version, the
/// file's checksum, and a shard and range that fit its N. The error names
/// the file; `what` is "part" or "checkpoint".
pub fn read_header(path: &Path, what: &str) -> Result<(PartHeader, Vec<u8>)> {
    use std::io::Read;
    let refuse = |why: String| Error::invalid(path.display().to_string(), what, "(file)", why);
    let (mut file, size) = crate::study::read::open_regular(path).map_err(|e| {
        refuse(format!(
            "{e}; a {what} file is a regular file gyrotol wrote"
        ))
    })?;
    let unreadable = |e: std::io::Error| refuse(format!("cannot be read: {e}"));
    // The fixed prefix first, then the header: a file that is not a part is
    // refused from its first bytes, whatever its size.
    let mut prefix = [0u8; 16];
    let got = (&mut file).take(16).read(&mut prefix).map_err(unreadable)?;
    if got < MAGIC.len() || &prefix[..8] != MAGIC {
        return Err(refuse(
            "is not a gyrotol part file (no GYROPART header)".into(),
        ));
    }
    if got < 16 {
        return Err(refuse("is truncated inside its header".into()));
    }
    let len = u64::from_le_bytes(prefix[8..16].try_into().expect("8 bytes"));
    if len > MAX_HEADER_BYTES || 16 + len + 32 > size {
        return Err(refuse("is truncated inside its header".into()));
    }
    let mut header_bytes = vec![0u8; len as usize];
    file.read_exact(&mut header_bytes).map_err(unreadable)?;
    let header: serde_json::Value = serde_json::from_slice(&header_bytes)
        .map_err(|e| refuse(format!("has a damaged header: {e}")))?;
    let format = header.get("format").and_then(|f| f.as_u64());
    let version = header
        .get("gyrotol_version")
        .and_then(|v| v.as_str())
        .unwrap_or("?");
    if format != Some(FORMAT as u64) || version != env!("CARGO_PKG_VERSION") {
        return Err(refuse(format!(
            "was written by gyrotol {version} (part format {}); this is gyrotol {} (format {FORMAT}), \
             which reads only its own: run it again with this version",
            format.map_or("?".into(), |f| f.to_string()),
            env!("CARGO_PKG_VERSION")
        )));
    }
    let header: PartHeader =
        serde_json::from_value(header).map_err(|e| refuse(format!("has a damaged header: {e}")))?;
    // The file's length is what its header says, before its accumulators are read.
    let payload_len = size - 16 - len - 32;
    if payload_len != header.payload_bytes {
        return Err(refuse(format!(
            "is truncated or corrupted: its header gives {} bytes of accumulators, the file \
             holds {payload_len}",
            header.payload_bytes
        )));
    }
    let most = max_part_bytes();
    if payload_len > most {
        return Err(refuse(format!(
            "holds {} of accumulators, more than the {} this run may hold in memory",
            crate::machine::human_bytes(payload_len),
            crate::machine::human_bytes(most)
        )));
    }
    let mut payload = vec![0u8; payload_len as usize];
    file.read_exact(&mut payload).map_err(unreadable)?;
    let mut digest = [0u8; 32];
    file.read_exact(&mut digest).map_err(unreadable)?;
    let mut whole = Sha256::new();
    whole.update(prefix);
    whole.update(&header_bytes);
    whole.update(&payload);
    if whole.finalize()[..] != digest {
        return Err(refuse(
            "is truncated or corrupted: its bytes do not match their checksum".into(),
        ));
    }
    if let Some(why) = refusal(header.shard, header.shards, header.samples) {
        return Err(refuse(format!(
            "says it is shard {} of {} of {} samples: {why}",
            header.shard, header.shards, header.samples
        )));
    }
    if range(header.shard, header.shards, header.samples) != (header.range[0]..header.range[1])
        && what == "part"
    {
        return Err(refuse(format!(
            "says it holds samples {}..{}, which is not shard {} of {}'s range",
            header.range[0], header.range[1], header.shard, header.shards
        )));
    }
    if sha256_hex(&payload) != header.payload_sha256 {
        return Err(refuse(
            "is corrupted: its accumulators do not match their checksum".into(),
        ));
    }
    Ok((header, payload))
}

/// The longest header read: the study text (at most 1 MiB) with JSON's
/// escapes (at most six bytes a character) and the rest, well under it.
const MAX_HEADER_BYTES: u64 = 8 << 20;

/// The most bytes a part or checkpoint file is read to: it is held in memory
/// whole, so what this process may use (64 GiB where that is not known).
fn max_part_bytes() -> u64 {
    crate::machine::usable().map_or(64 << 30, |u| u.bytes)
}

/// A part file read back and checked on its own (`read_header`), with its
/// accumulators, which must hold the samples of its range.
pub fn read(path: &Path, what: &str) -> Result<(PartHeader, Accumulators)> {
    let (header, payload) = read_header(path, what)?;
    let refuse = |why: String| Error::invalid(path.display().to_string(), what, "(file)", why);
    let acc =
        state::decode(&payload).map_err(|e| refuse(format!("has damaged accumulators: {e}")))?;
    let samples = header.range[1].saturating_sub(header.range[0]);
    if acc.joint.n != samples {
        return Err(refuse(format!(
            "holds {} samples where its header says {samples} ({}..{})",
            acc.joint.n, header.range[0], header.range[1]
        )));
    }
    Ok((header, acc))
}

/// The parts of one run, checked to belong together and to cover [0, N)
/// exactly once, merged in shard order.
pub struct Merged {
    pub first: PartHeader,
    /// The file `first` was read from, for messages.
    pub first_path: PathBuf,
    pub acc: Accumulators,
    /// The evaluation time of all parts together.
    pub elapsed_s: f64,
    pub backend: BackendInfo,
}

/// The study a part carries, with the sampling its header gives (the command
/// line's overrides of the shard's run), checked against its `study_hash`.
/// The checksums vouch only that the bytes are as some writer left them: a
/// study text edited (its limits, its factors) and re-checksummed would be
/// reported beside counts made under the original.
pub fn carried_study(path: &Path, h: &PartHeader) -> Result<crate::study::Study> {
    let refuse = |why: String| {
        Error::invalid(
            path.display().to_string(),
            "study_text",
            "(the study it carries)",
            why,
        )
    };
    let stem = Path::new(&h.study_path)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("study")
        .to_string();
    let mut study = crate::study::Study::parse(&h.study_text, &h.study_path, &stem)
        .map_err(|e| refuse(format!("does not parse: {e}")))?;
    study.sampling.samples = crate::study::Samples::Fixed(h.samples);
    study.sampling.seed = h.seed;
    study.sampling.design = h.design;
    if sha256_hex(study.resolved().to_string().as_bytes()) != h.study_hash {
        return Err(refuse(
            "does not resolve to the study_hash its header gives: the text was edited after \
             the shard was run; run the shards again"
                .into(),
        ));
    }
    Ok(study)
}

/// `names`: what the caller calls the option that allows mixed backends.
pub fn merge(
    paths: &[PathBuf],
    mixed_backends: bool,
    names: &crate::names::OptionNames,
) -> Result<Merged> {
    // The headers first, each file read and dropped: only the running sum and
    // one part's accumulators are held at once.
    let mut parts = Vec::new();
    for path in paths {
        parts.push((path.clone(), read_header(path, "part")?.0));
    }
    let Some((first_path, first)) = parts.first().cloned() else {
        return Err(Error::invalid(
            "merge",
            "DIR",
            "(no part files)",
            "found no part-K-of-N.gyropart file in the directories given",
        ));
    };
    let name = |p: &Path| p.display().to_string();
    for (path, h) in &parts {
        // A renamed part: its name and its header disagree on which shard it is.
        let file = path.file_name().map(|n| n.to_string_lossy().into_owned());
        if file.as_deref().is_some_and(|f| f.starts_with("part-"))
            && file.as_deref() != Some(file_name(h.shard, h.shards).as_str())
        {
            return Err(Error::invalid(
                name(path),
                "shard",
                format!("{}/{}", h.shard, h.shards),
                format!(
                    "is what the part holds, but its name says otherwise (a renamed part?); \
                     name it {}",
                    file_name(h.shard, h.shards)
                ),
            ));
        }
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
            let short = |hash: &str| hash.chars().take(12).collect::<String>();
            return Err(differs(
                "study",
                format!("{} (resolved study {})", h.study, short(&h.study_hash)),
                format!(
                    "study, {} (resolved study {})",
                    first.study,
                    short(&first.study_hash)
                ),
            ));
        }
        // Every part's own text is its study_hash's, not only the first's.
        carried_study(path, h)?;
        if h.backend.kind != first.backend.kind && !mixed_backends {
            return Err(Error::invalid(
                name(path),
                "backend",
                &h.backend.kind,
                format!(
                    "differs from {}'s {}: parts from different backends agree statistically, \
                     not bit for bit; pass {} to merge them anyway",
                    name(&first_path),
                    first.backend.kind,
                    names.mixed_backends
                ),
            ));
        }
        // The CPU gives the same bits on any machine; a GPU's f32 arithmetic
        // may round differently on another adapter or driver.
        let adapter = |b: &crate::engine::BackendInfo| format!("{} ({})", b.name, b.driver);
        if h.backend.kind == "gpu"
            && first.backend.kind == "gpu"
            && adapter(&h.backend) != adapter(&first.backend)
            && !mixed_backends
        {
            return Err(Error::invalid(
                name(path),
                "backend",
                adapter(&h.backend),
                format!(
                    "differs from {}'s GPU, {}: two adapters or drivers agree statistically, \
                     not bit for bit; pass {} to merge them anyway",
                    name(&first_path),
                    adapter(&first.backend),
                    names.mixed_backends
                ),
            ));
        }
    }
    let n = first.shards;
    // By shard, from the parts found (never a slot per shard of N: read_header
    // bounds N, but the parts are what there is).
    let mut by_shard: std::collections::BTreeMap<u64, usize> = Default::default();
    for (i, (path, h)) in parts.iter().enumerate() {
        if let Some(&j) = by_shard.get(&h.shard) {
            return Err(Error::invalid(
                name(path),
                "shard",
                format!("{}/{n}", h.shard),
                format!("is given twice (also {})", name(&parts[j].0)),
            ));
        }
        by_shard.insert(h.shard, i);
    }
    if (by_shard.len() as u64) < n {
        const LISTED: usize = 10;
        let missing: Vec<String> = (0..n)
            .filter(|k| !by_shard.contains_key(k))
            .take(LISTED + 1)
            .map(|k| format!("{k}/{n}"))
            .collect();
        let count = n - by_shard.len() as u64;
        let listed = if missing.len() > LISTED {
            format!(
                "{} and {} more",
                missing[..LISTED].join(", "),
                count - LISTED as u64
            )
        } else {
            missing.join(", ")
        };
        return Err(Error::invalid(
            "merge",
            "shards",
            listed,
            format!(
                "missing: the run's {} samples need all {n} shards ({} found)",
                first.samples,
                parts.len()
            ),
        ));
    }
    let mut acc: Option<Accumulators> = None;
    let mut elapsed_s = 0.0;
    let kinds: std::collections::BTreeSet<&str> =
        parts.iter().map(|p| p.1.backend.kind.as_str()).collect();
    for i in by_shard.into_values() {
        let (path, h) = &parts[i];
        let (again, part) = read(path, "part")?;
        if &again != h {
            return Err(Error::invalid(
                name(path),
                "part",
                "(file)",
                "changed while it was being merged",
            ));
        }
        let total = acc.get_or_insert_with(|| {
            Accumulators::new(
                part.specs.len(),
                part.specs.first().map_or(0, |s| s.frequencies.len()),
            )
        });
        if !total.same_shape(&part) {
            return Err(Error::invalid(
                name(path),
                "part",
                "(accumulators)",
                format!(
                    "holds accumulators of another shape than {}'s (specs or frequencies differ)",
                    name(&first_path)
                ),
            ));
        }
        total.merge(&part);
        elapsed_s += h.elapsed_s;
    }
    let acc = acc.expect("a run has at least one shard");
    let backend = if kinds.len() == 1 {
        first.backend.clone()
    } else {
        BackendInfo {
            kind: kinds.into_iter().collect::<Vec<_>>().join("+"),
            name: "mixed".into(),
            device_type: String::new(),
            driver: String::new(),
            choice: String::new(),
        }
    };
    Ok(Merged {
        first,
        first_path,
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
            if !is_part {
                continue;
            }
            // A FIFO would block the merge, a link to a device read without end:
            // said here by name, before any part is read.
            match std::fs::metadata(&p) {
                Ok(m) if m.is_file() => out.push(p),
                Ok(m) => {
                    return Err(Error::invalid(
                        p.display().to_string(),
                        "part",
                        "(file)",
                        format!(
                            "is {}, not a part file (a regular file gyrotol wrote); remove it \
                             from the directory",
                            crate::study::read::file_type_name(&m.file_type())
                        ),
                    ))
                }
                Err(e) => {
                    return Err(Error::invalid(
                        p.display().to_string(),
                        "part",
                        "(file)",
                        format!("cannot be read: {e}"),
                    ))
                }
            }
        }
    }
    out.sort();
    // The same file found twice (a directory given twice) is one part.
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(std::fs::canonicalize(p).unwrap_or_else(|_| p.clone())));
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
