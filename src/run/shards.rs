//! A sharded run: one shard's part file (`run --shard K/N`), and the parts
//! merged into the files one run writes (`merge`).

use super::checkpoint::part_header;
use super::*;

/// `run --shard K/N`: evaluate shard `k` of `n` of a Monte Carlo study and write
/// its part file into the output directory (no tables: `merge` writes them).
pub fn run_shard(study: &Study, options: &RunOptions, (k, n): (u64, u64)) -> Result<PathBuf> {
    preflight(study)?;
    let names = &options.names;
    if study.kind != StudyKind::MonteCarlo {
        return Err(crate::error::Error::invalid(
            names.location,
            names.shard,
            format!("{k}/{n}"),
            format!(
                "shards a monte_carlo study; this one is kind = \"{}\"",
                study.kind.name()
            ),
        ));
    }
    let dir = options
        .out_dir
        .clone()
        .unwrap_or_else(|| study.outputs.dir.clone());
    if dir.exists() && !dir.is_dir() {
        return Err(crate::error::Error::invalid(
            names.location,
            names.out,
            dir.display().to_string(),
            "is a file, not a directory: a shard writes its part file into a directory",
        ));
    }
    let path = dir.join(crate::analysis::shard::file_name(k, n));
    if path.exists() && !options.force {
        return Err(crate::error::Error::FileExists { path });
    }
    // Everything that can be refused is, before a file is touched.
    monte_carlo::shard_samples(study, options.sampling, (k, n), names)?;
    if let Some(reason) = crate::output::publish::inside_results(&dir) {
        return Err(crate::error::Error::OutputPath {
            path: dir.clone(),
            reason: format!("{reason} ({})", names.out),
        });
    }
    let backend = select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
    let cannot = |reason: String| crate::error::Error::OutputPath {
        path: dir.clone(),
        reason: format!("{reason} ({})", names.out),
    };
    // A signal while the shard computes ends it with a note, removing what it made.
    crate::output::interrupt::install();
    // The directory (and those above it it needs) is made and tried before
    // the shard is computed, and removed again, while empty, if the run ends
    // without its part.
    let created =
        CreatedDirs::create(&dir).map_err(|e| cannot(format!("cannot be created: {e}")))?;
    if dir.join(crate::output::publish::MANIFEST).exists() {
        return Err(cannot(
            "is a run's results directory; shards write their parts into a directory of their \
             own, which `gyrotol merge` reads"
                .into(),
        ));
    }
    // Shared with the other shards writing here; a run replacing the directory excludes it.
    let _lock = crate::output::publish::ShardLock::acquire(&dir)?;
    crate::output::files::clean_stale_temporaries(&dir, path.file_name().and_then(|n| n.to_str()));
    crate::analysis::shard::writable(&path)
        .map_err(|e| cannot(format!("a part file cannot be written into it: {e}")))?;
    let least = crate::analysis::shard::least_part_bytes(study);
    if let Some(free) = crate::output::files::free_bytes(&dir).filter(|&f| f < least) {
        return Err(cannot(format!(
            "has {} free, and this shard's part needs at least {}",
            crate::machine::human_bytes(free),
            crate::machine::human_bytes(least)
        )));
    }
    let bar = progress_bar(study, options);
    let (_, range, acc, elapsed_s) = monte_carlo::shard(
        study,
        backend.as_ref(),
        (options.sampling, names),
        (k, n),
        &|s| bar.advance(s),
    )?;
    bar.finish();
    // monte_carlo::shard refused samples = "auto": the header's N is the run's.
    let mut header = part_header(study, options, backend.info());
    header.shard = k;
    header.shards = n;
    header.range = [range.start, range.end];
    header.elapsed_s = elapsed_s;
    let written = crate::analysis::shard::write(&dir, &header, &acc)?;
    // No interrupt lock is held here: the guard may drop.
    drop(created.keep());
    Ok(written)
}

/// `merge DIR... --out FINAL`: the parts of a sharded run, checked and merged,
/// written as the files one run writes.
pub fn merge(
    dirs: &[PathBuf],
    options: &RunOptions,
    mixed_backends: bool,
) -> Result<(Study, RunReport)> {
    merge_staged(dirs, options, mixed_backends).map_err(crate::output::publish::as_published_error)
}

pub(super) fn merge_staged(
    dirs: &[PathBuf],
    options: &RunOptions,
    mixed_backends: bool,
) -> Result<(Study, RunReport)> {
    use crate::analysis::shard;
    let merged = shard::merge(&shard::find(dirs)?, mixed_backends, &options.names)?;
    // merge checked every part's text against its study_hash; the first's
    // study is the run's.
    let study = shard::carried_study(&merged.first_path, &merged.first)?;
    let dir = options
        .out_dir
        .clone()
        .unwrap_or_else(|| study.outputs.dir.clone());
    let files = with_report(&mc_output::files(study.measurement.is_noisy()));
    let staged = begin(&dir, &files, options)?;
    let result = monte_carlo::merged(&study, merged)?;
    let failures = crate::analysis::attribution::attribute(&result.plan, &result.acc);
    let summary = Summary::of(&study, &result, failures);
    let kept = samples::batches(&result.plan, study.outputs.samples.min(result.samples))?;
    mc_output::write(staged.path(), &result, &summary, kept)?;
    // The shards' options were each shard run's; the merge takes none.
    monte_carlo_page(staged.path(), &study, &result, &summary, &[])?;
    staged.publish()?;
    let report = RunReport::MonteCarlo {
        dir,
        files,
        result: Box::new(result),
        summary: Box::new(summary),
    };
    Ok((study, report))
}
