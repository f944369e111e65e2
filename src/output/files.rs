//! Writing one file safely: a temporary name beside it, then a rename, with the
//! temporary removed on error or interrupt.

use super::{interrupt, test_hook};
use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Whether `name` is one of the temporaries `via_temp` writes, and the process
/// that wrote it: `.NAME.tmp-PID`, or `.NAME.tmp-PID.png`.
pub fn temporary_pid(name: &str) -> Option<u32> {
    let (head, tail) = name.rsplit_once(".tmp-")?;
    let pid = tail.strip_suffix(".png").unwrap_or(tail);
    if head.len() < 2 || !head.starts_with('.') || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

pub fn is_temporary(name: &str) -> bool {
    temporary_pid(name).is_some()
}

/// Write a value as pretty JSON, through a temporary name.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::output(path, e))?;
    write_atomically(path, |f| std::io::Write::write_all(f, text.as_bytes()))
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
    if !matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("parquet" | "csv")
    ) {
        return Err(Error::invalid(
            "command line",
            "--out",
            path.display().to_string(),
            "the output file must end in .parquet or .csv",
        ));
    }
    if path.exists() && !force {
        return Err(Error::FileExists {
            path: path.to_path_buf(),
        });
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    clean_stale_temporaries(parent, name.as_deref());
    // The temporary the write will use, created and removed now: a directory
    // that refuses it (permission, a read-only or pseudo file system, a name too
    // long) is the path's fault, said before anything is computed.
    let tmp = temp_path(path, name.as_deref().unwrap_or("output"), "");
    match File::create(&tmp) {
        Ok(file) => {
            drop(file);
            let _ = std::fs::remove_file(&tmp);
            Ok(())
        }
        Err(e) => Err(Error::OutputPath {
            path: path.to_path_buf(),
            reason: format!("cannot be written: {e}"),
        }),
    }
}

/// Remove the temporaries (of the file `of`, or all) that a killed process left
/// in `dir`; name those whose process may still be running.
pub fn clean_stale_temporaries(dir: &Path, of: Option<&str>) {
    let prefix = of.map_or(String::new(), |name| format!(".{name}.tmp-"));
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let entry_name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_pid(&entry_name).filter(|_| entry_name.starts_with(&prefix))
        else {
            continue;
        };
        if pid != std::process::id() && !process_exists(pid) {
            if std::fs::remove_file(entry.path()).is_ok() {
                eprintln!(
                    "note: removed {}, left by an interrupted gyrotol run",
                    entry.path().display()
                );
            }
        } else {
            eprintln!(
                "note: {} belongs to a gyrotol run that may still be running (pid {pid}); left in place",
                entry.path().display()
            );
        }
    }
}

/// Whether a process with this id exists; where that cannot be told, assume so.
fn process_exists(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::temporary_pid;

    #[test]
    fn temporaries_are_recognized_by_their_exact_form() {
        assert_eq!(temporary_pid(".samples.parquet.tmp-123"), Some(123));
        assert_eq!(temporary_pid(".fig1.png.tmp-7.png"), Some(7));
        assert_eq!(temporary_pid(".gyrotol-run.json.tmp-42"), Some(42));
        for name in [
            ".notes.tmp-old",
            "a.parquet.tmp-1",
            ".tmp-1",
            ".x.tmp-",
            ".x.tmp-1.csv",
        ] {
            assert_eq!(temporary_pid(name), None, "{name}");
        }
    }
}
