//! Writing one file safely: a temporary name beside it, then a rename, with the
//! temporary removed on error or interrupt.

use super::{interrupt, test_hook};
use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Whether `name` is one of the temporaries `via_temp` writes.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Write through `f` to `path.tmp-PID`, then rename over `path`.
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut File) -> std::io::Result<()>,
) -> Result<()> {
    via_temp(path, "", |tmp| {
        let mut file = File::create(tmp)?;
        f(&mut file)?;
        file.sync_all()
    })
}

/// Let `f` write `.NAME.tmp-PID{suffix}` (the suffix keeps an extension a writer
/// needs), then rename it to `path`. A file that was not written completely never
/// appears under `path`.
pub fn via_temp<E: std::fmt::Display>(
    path: &Path,
    suffix: &str,
    f: impl FnOnce(&Path) -> std::result::Result<(), E>,
) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = temp_path(path, &name, suffix);
    let note = if path.exists() {
        format!(
            "interrupted: {0} was not written; the previous {0} is unchanged",
            path.display()
        )
    } else {
        format!("interrupted: {} was not written", path.display())
    };
    let guard = interrupt::protect(vec![tmp.clone()], Some(note));
    let result = f(&tmp).map_err(|e| Error::output(path, e)).and_then(|()| {
        test_hook::pause_at(&format!("writing:{name}"));
        std::fs::rename(&tmp, path).map_err(|e| Error::output(path, e))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drop(guard);
    if result.is_ok() {
        test_hook::pause_at(&format!("after:{name}"));
    }
    result
}

fn temp_path(path: &Path, name: &str, suffix: &str) -> PathBuf {
    path.with_file_name(format!(".{name}.tmp-{}{suffix}", std::process::id()))
}

/// Check `point --out FILE` before computing: its directory exists, it is not a
/// directory itself, and it is overwritten only with `force`.
pub fn check_out_file(path: &Path, force: bool) -> Result<()> {
    if path.is_dir() {
        return Err(Error::OutputPath {
            path: path.to_path_buf(),
            reason: "is a directory; give a file name ending in .parquet or .csv".into(),
        });
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(Error::OutputPath {
            path: path.to_path_buf(),
            reason: format!("{} is not an existing directory", parent.display()),
        });
    }
    if path.exists() && !force {
        return Err(Error::FileExists {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}
