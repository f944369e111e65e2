//! Writing files safely: temporary name then rename; refusing to overwrite results.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::Path;

/// Write through `f` to `path.tmp-PID`, then rename over `path`.
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut File) -> std::io::Result<()>,
) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut file = File::create(&tmp)?;
        f(&mut file)?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::output(path, e));
    }
    Ok(())
}

/// Prepare an output directory for `files`: create it, and refuse if any of the
/// files already exists unless `force`.
pub fn prepare_dir(dir: &Path, files: &[&str], force: bool) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::output(dir, "exists and is not a directory"));
    }
    if !force {
        if let Some(existing) = files.iter().find(|f| dir.join(f).exists()) {
            return Err(Error::OutputExists {
                dir: dir.to_path_buf(),
                file: existing.to_string(),
            });
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}
