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

/// The directories a run made on its way to its output (`--out a/b/c` where
/// only `a` existed: `a/b` and `a/b/c`), removed again, each only while empty,
/// if the run ends without its results, by an error or a signal.
pub struct CreatedDirs {
    /// Deepest first.
    dirs: Vec<PathBuf>,
    _guard: Option<interrupt::Guard>,
}

impl CreatedDirs {
    /// Make `dir` and every missing directory above it.
    pub fn create(dir: &Path) -> std::io::Result<CreatedDirs> {
        let dirs: Vec<PathBuf> = dir
            .ancestors()
            .filter(|a| !a.as_os_str().is_empty())
            .take_while(|a| std::fs::symlink_metadata(a).is_err())
            .map(Path::to_path_buf)
            .collect();
        let guard = (!dirs.is_empty()).then(|| interrupt::protect_empty_dirs(dirs.clone()));
        let made = CreatedDirs {
            dirs,
            _guard: guard,
        };
        std::fs::create_dir_all(dir)?;
        Ok(made)
    }

    /// The run has its results there: the directories stay. Returns the
    /// interrupt guard for a caller that holds the interrupt lock (dropping
    /// it there would wait on that lock forever: `Held::release` it).
    #[must_use = "release the guard with Held::release, or drop it outside a hold"]
    pub fn keep(mut self) -> Option<interrupt::Guard> {
        self.dirs.clear();
        self._guard.take()
    }
}

impl Drop for CreatedDirs {
    fn drop(&mut self) {
        for d in &self.dirs {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// The bytes free to this process on the file system of `dir` (None where
/// that cannot be told).
pub fn free_bytes(dir: &Path) -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        let mut stat: libc::statvfs = unsafe { std::mem::zeroed() };
        // SAFETY: a valid NUL-terminated path and a statvfs to fill.
        if unsafe { libc::statvfs(path.as_ptr(), &mut stat) } != 0 {
            return None;
        }
        Some(stat.f_bavail as u64 * stat.f_frsize as u64)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = dir;
        None
    }
}

/// A new file at `path`, a temporary of this process's: whatever is there
/// already (a symbolic link planted under the name, to make the write go
/// where it points) is removed first, and the file is created only if the
/// name is then free, so a write never follows a link.
pub fn create_fresh(path: &Path) -> std::io::Result<File> {
    let _ = std::fs::remove_file(path);
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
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
        let mut file = create_fresh(tmp)?;
        f(&mut file)?;
        file.sync_all()
    })
}

/// A writer's failure as the error of writing `path`, keeping an I/O cause as
/// the error's source (so that a full disk or a closed pipe is found in the chain).
pub trait WriteFailure {
    fn writing(self, path: &Path) -> Error;
}

impl WriteFailure for std::io::Error {
    fn writing(self, path: &Path) -> Error {
        Error::output_io(path, self)
    }
}

impl WriteFailure for Box<dyn std::error::Error> {
    fn writing(self, path: &Path) -> Error {
        match self.downcast::<std::io::Error>() {
            Ok(io) => Error::output_io(path, *io),
            Err(other) => Error::output(path, other),
        }
    }
}

/// Let `f` write `.NAME.tmp-PID{suffix}` (the suffix keeps an extension a writer
/// needs), then rename it to `path`. A file that was not written completely never
/// appears under `path`.
pub fn via_temp<E: WriteFailure>(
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
    let result = f(&tmp).map_err(|e| e.writing(path)).and_then(|()| {
        test_hook::pause_at(&format!("writing:{name}"));
        std::fs::rename(&tmp, path).map_err(|e| Error::output_io(path, e))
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

/// The longest name of a file gyrotol writes through `.NAME.tmp-PID`: a
/// leading dot, `.tmp-` and a pid of up to 10 digits stay within 255 bytes.
pub const MAX_FILE_NAME_BYTES: usize = 255 - 1 - ".tmp-".len() - 10;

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
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("parquet" | "csv")
    ) {
        return Err(Error::OutputPath {
            path: path.to_path_buf(),
            reason: "the output file must end in .parquet or .csv".into(),
        });
    }
    if path.exists() && !force {
        return Err(Error::FileExists {
            path: path.to_path_buf(),
        });
    }
    let bytes = path.file_name().map_or(0, |n| n.len());
    if bytes > MAX_FILE_NAME_BYTES {
        return Err(Error::OutputPath {
            path: path.to_path_buf(),
            reason: format!(
                "its name is {bytes} bytes long; gyrotol writes it through a temporary name up \
                 to {} bytes longer (.NAME.tmp-PID) and a file system's names end at 255 bytes, \
                 so at most {MAX_FILE_NAME_BYTES}",
                255 - MAX_FILE_NAME_BYTES
            ),
        });
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    clean_stale_temporaries(parent, name.as_deref());
    // The temporary the write will use, created and removed now: a directory
    // that refuses it (permission, a read-only or pseudo file system, a name too
    // long) is the path's fault, said before anything is computed.
    let tmp = temp_path(path, name.as_deref().unwrap_or("output"), "");
    match create_fresh(&tmp) {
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
                super::notice::note(format!(
                    "removed {}, left by an interrupted gyrotol run",
                    entry.path().display()
                ));
            }
        } else {
            super::notice::note(format!(
                "{} belongs to a gyrotol run that may still be running (pid {pid}); left in place",
                entry.path().display()
            ));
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
