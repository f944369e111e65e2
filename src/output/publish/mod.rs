//! A run's files appear together or not at all.
//!
//! A run into `PARENT/NAME` takes the lock `PARENT/.NAME.gyrotol-lock` (flock:
//! the kernel releases it when the process dies, even by SIGKILL), writes every
//! file into the fresh sibling `PARENT/.NAME.gyrotol-tmp-PID`, and publishes it
//! with one atomic swap (Linux `renameat2(RENAME_EXCHANGE)`; elsewhere, or where
//! the file system refuses it, two renames, between which `NAME` is absent).
//! The previous directory, now at the staging name, is then removed.
//!
//! The directory is replaced as a whole, so files gyrotol did not write are
//! carried across as hard links (same files, not copies); a directory holding a
//! sub-directory gyrotol did not write, the current directory and a mount point
//! are refused.
//! `.gyrotol-run.json` in each results directory names the run and its files, so
//! that a later run knows which files are its own: only those are replaced or
//! removed, and a file of the run's names that no manifest lists is refused,
//! `--force` or not (it is the user's). A run that finds staging
//! directories of a killed run (their lock is free) removes them with a note.

mod contents;
mod lock;

use super::{interrupt, test_hook};
use crate::error::{Error, Result};
pub use contents::listed_files;
use contents::{clean_stale, foreign_dirs, remove_ours, unlisted, Contents};
use lock::DirLock;
pub use lock::ShardLock;
use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The checkpoint of a run into `NAME` is `.NAME` and this, beside it.
pub const CHECKPOINT_SUFFIX: &str = ".gyrotol-checkpoint";

/// The longest name gyrotol puts beside a results directory `NAME`, less its
/// leading `.NAME` and the process id: the checkpoint's temporary.
const LONGEST_SIBLING_SUFFIX: &str = ".gyrotol-checkpoint.tmp-";

/// The longest results directory name: `.NAME` + the longest suffix + a pid
/// of up to 10 digits stays within a file system's 255 bytes.
pub const MAX_DIR_NAME_BYTES: usize = 255 - 1 - LONGEST_SIBLING_SUFFIX.len() - 10;

/// The manifest in every results directory.
pub const MANIFEST: &str = ".gyrotol-run.json";

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Manifest {
    /// Process id and start time: unique per run.
    run: String,
    command: Vec<String>,
    files: Vec<String>,
}

/// An output directory being staged: write into `path()`, then `publish()`.
/// Dropped unpublished, it removes the staging directory and leaves the
/// previous results untouched.
pub struct Staged {
    /// As the user named it, for messages.
    dir: PathBuf,
    /// Where the results go, with a symbolic link at `dir` itself followed.
    target: PathBuf,
    staging: PathBuf,
    files: Vec<String>,
    /// Names in the previous directory that gyrotol wrote.
    previous_ours: BTreeSet<String>,
    /// What the caller calls its options, for messages.
    names: crate::names::OptionNames,
    _lock: DirLock,
    guard: Option<interrupt::Guard>,
    /// The directories above `dir` this run made, removed with the lock's
    /// file if it ends unpublished (so declared after the lock).
    created: Option<super::files::CreatedDirs>,
}

impl Staged {
    /// Lock `dir`, clean what a killed run left, check that the run may write
    /// `files` there (existing results only with `force`), and create the
    /// staging directory. Nothing is written to `dir` itself until `publish`.
    /// `named`: where the directory came from, for messages ("--out, or the
    /// study's outputs.dir"); `names`: what the caller calls its options.
    pub fn begin(
        dir: &Path,
        files: &[String],
        force: bool,
        (named, names): (&str, &crate::names::OptionNames),
    ) -> Result<Staged> {
        let bad = |reason: String| Error::OutputPath {
            path: dir.to_path_buf(),
            reason: format!("{reason} ({named})"),
        };
        let target = resolve(dir).map_err(bad)?;
        let (parent, name) = split(&target);
        if let Some(reason) = file_above(&parent) {
            return Err(bad(reason));
        }
        if let Some(reason) = inside_results(&target) {
            return Err(bad(reason));
        }
        let created = super::files::CreatedDirs::create(&parent)
            .map_err(|e| bad(format!("{} cannot be created: {e}", parent.display())))?;
        if is_mount_point(&target, &parent) {
            return Err(Error::OutputPath {
                path: dir.to_path_buf(),
                reason: "is a mount point; gyrotol replaces its output directory as a whole, \
                         so name a directory inside it"
                    .into(),
            });
        }
        let lock_path = parent.join(format!(".{name}.gyrotol-lock"));
        let lock = DirLock::acquire(&lock_path, dir, false).map_err(|e| match e {
            Error::Io { cause, .. } => bad(format!(
                "gyrotol cannot create the files it keeps beside it in {} ({cause})",
                parent.display()
            )),
            e => e,
        })?;
        clean_stale(&parent, &name, &target);
        let previous = Contents::read(&target, files)?;
        if !previous.foreign_dirs.is_empty() {
            return Err(foreign_dirs(dir, &previous.foreign_dirs, names));
        }
        if !previous.replaced.is_empty() {
            return Err(unlisted(dir, &previous.replaced, names));
        }
        if !force {
            if let Some(file) = previous.results.first() {
                return Err(Error::OutputExists {
                    dir: dir.to_path_buf(),
                    file: file.clone(),
                });
            }
        }
        let staging = parent.join(format!(".{name}.gyrotol-tmp-{}", std::process::id()));
        let note = if previous.results.is_empty() {
            format!("interrupted: no results written to {}", dir.display())
        } else {
            format!(
                "interrupted: no results written; previous results in {} are unchanged",
                dir.display()
            )
        };
        let guard = interrupt::protect(vec![staging.clone(), lock.path.clone()], Some(note));
        let made = fs::create_dir(&staging);
        // The results directory keeps its owner, group and mode (a setgid
        // group directory too): given to the staging one before anything is
        // written into it, so that its files take the group as they would.
        if made.is_ok() {
            if let Ok(meta) = fs::metadata(&target) {
                same_owner(&staging, &meta);
                let _ = fs::set_permissions(&staging, meta.permissions());
            }
        }
        made.map_err(|e| {
            bad(format!(
                "gyrotol cannot create the files it keeps beside it in {} ({e})",
                parent.display()
            ))
        })?;
        let staged = Staged {
            dir: dir.to_path_buf(),
            target,
            staging,
            files: files.to_vec(),
            previous_ours: previous.ours,
            names: *names,
            _lock: lock,
            guard: Some(guard),
            created: Some(created),
        };
        staged.write_manifest()?;
        Ok(staged)
    }

    /// Where the run writes its files.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    fn write_manifest(&self) -> Result<()> {
        let started = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        let manifest = Manifest {
            run: format!("{}-{}", std::process::id(), started.as_nanos()),
            command: crate::analysis::provenance::command_line().0,
            files: self.files.clone(),
        };
        let text = serde_json::to_string_pretty(&manifest).expect("a manifest serializes");
        super::files::write_atomically(&self.staging.join(MANIFEST), |f| {
            f.write_all(text.as_bytes())
        })
    }

    /// Put the staged files in place of the previous results in one step.
    pub fn publish(mut self) -> Result<()> {
        if let Some(missing) = self
            .files
            .iter()
            .find(|f| !self.staging.join(f.as_str()).exists())
        {
            return Err(Error::output(
                self.dir.join(missing),
                "the run did not write it; nothing was published",
            ));
        }
        let mut held = interrupt::hold();
        let previous = Contents::read(&self.target, &self.files)?;
        if !previous.foreign_dirs.is_empty() {
            return Err(foreign_dirs(&self.dir, &previous.foreign_dirs, &self.names));
        }
        if !previous.replaced.is_empty() {
            return Err(unlisted(&self.dir, &previous.replaced, &self.names));
        }
        for name in &previous.foreign {
            let from = self.target.join(name);
            fs::hard_link(&from, self.staging.join(name)).map_err(|e| {
                Error::output(&from, format!("cannot carry it into the new results: {e}"))
            })?;
        }
        if let Ok(meta) = fs::metadata(&self.target) {
            let _ = fs::set_permissions(&self.staging, meta.permissions());
        }
        sync_dir(&self.staging)?;
        test_hook::pause_at("publish");
        let (parent, name) = split(&self.target);
        let old = if previous.exists {
            let swapped = if test_hook::two_renames() {
                Err(std::io::ErrorKind::Unsupported.into())
            } else {
                exchange(&self.staging, &self.target)
            };
            match swapped {
                Ok(()) => self.staging.clone(),
                Err(e) if exchange_unsupported(&e) => {
                    let old = parent.join(format!(".{name}.gyrotol-old-{}", std::process::id()));
                    fs::rename(&self.target, &old).map_err(|e| Error::output_io(&self.dir, e))?;
                    test_hook::pause_at("between-renames");
                    if let Err(e) = fs::rename(&self.staging, &self.target) {
                        let _ = fs::rename(&old, &self.target);
                        return Err(Error::output_io(&self.dir, e));
                    }
                    old
                }
                Err(e) => return Err(Error::output_io(&self.dir, e)),
            }
        } else {
            fs::rename(&self.staging, &self.target).map_err(|e| Error::output_io(&self.dir, e))?;
            PathBuf::new()
        };
        // Published: from here on the staging path, if it exists, holds the old run.
        held.release(self.guard.take().expect("an unpublished run is protected"));
        if let Some(guard) = self
            .created
            .take()
            .and_then(super::files::CreatedDirs::keep)
        {
            held.release(guard);
        }
        let _ = sync_dir(&parent);
        test_hook::pause_at("exchanged");
        if previous.exists {
            let mut ours = self.previous_ours.clone();
            ours.extend(previous.ours);
            if let Err(left) = remove_ours(&old, &self.target, &ours) {
                super::notice::note(format!(
                    "left {} in place: it holds {}, which gyrotol did not write",
                    old.display(),
                    left.join(", ")
                ));
            }
        }
        drop(held);
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.guard.is_some() {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

/// `path` with this process's staging directory named as the results
/// directory it becomes: a file that failed to be written in
/// `.NAME.gyrotol-tmp-PID/` is reported as in `NAME/`, the directory the
/// user knows (the staging one is gone by the time they read the message).
fn as_published(path: &Path) -> PathBuf {
    let suffix = format!(".gyrotol-tmp-{}", std::process::id());
    path.components()
        .map(|c| {
            let name = c.as_os_str().to_string_lossy();
            match name
                .strip_suffix(suffix.as_str())
                .and_then(|n| n.strip_prefix('.'))
            {
                Some(published) if !published.is_empty() => PathBuf::from(published),
                _ => PathBuf::from(c.as_os_str()),
            }
        })
        .collect()
}

/// An error of writing into a staged directory, with its paths as published.
pub fn as_published_error(e: Error) -> Error {
    match e {
        Error::Output {
            path,
            message,
            cause,
        } => Error::Output {
            path: as_published(&path),
            message,
            cause,
        },
        Error::Io { path, cause } => Error::Io {
            path: as_published(&path),
            cause,
        },
        e => e,
    }
}

/// The results directory itself, with a symbolic link at `dir` followed, and
/// refused when it is not a directory or when the current directory is inside it.
/// Why `dir` cannot be a results directory, where that shows before anything
/// is written (`check` asks it of the study's outputs.dir); None if it can.
pub fn refusal(dir: &Path) -> Option<String> {
    match resolve(dir) {
        Err(reason) => Some(reason),
        Ok(target) => file_above(&split(&target).0).or_else(|| inside_results(&target)),
    }
}

/// Why `dir` cannot be written, where it lies inside another run's results
/// directory (one above it holds a manifest): that run's next publish would
/// find a directory it did not write there. None if it does not.
pub fn inside_results(dir: &Path) -> Option<String> {
    // The existing part of the path, with its links followed, and the rest.
    let absolute = std::path::absolute(dir).ok()?;
    let existing = absolute.ancestors().find(|a| a.exists())?;
    let real = fs::canonicalize(existing).ok()?;
    let full = real.join(absolute.strip_prefix(existing).ok()?);
    let above = full
        .ancestors()
        .skip(1)
        .find(|a| a.join(MANIFEST).is_file())?;
    Some(format!(
        "is inside {}, the results directory of a gyrotol run, which its next run replaces \
         as a whole: choose a directory outside it",
        above.display()
    ))
}

/// A file where a directory of the path should be: say which, not EEXIST.
fn file_above(parent: &Path) -> Option<String> {
    let (above, meta) = parent
        .ancestors()
        .find_map(|a| fs::metadata(a).ok().map(|m| (a, m)))?;
    (!meta.is_dir()).then(|| {
        format!(
            "{} is {}, not a directory",
            above.display(),
            crate::study::read::file_type_name(&meta.file_type())
        )
    })
}

/// The directory a run into `dir` replaces (a symbolic link at `dir` followed),
/// or why there is none.
fn resolve(dir: &Path) -> std::result::Result<PathBuf, String> {
    let bad = |reason: &str| reason.to_string();
    if dir.as_os_str().is_empty() || dir.file_name().is_none() {
        // `.`, `..` and `/` name no entry that could be replaced.
        if !dir.is_dir() {
            return Err(bad("is not a directory"));
        }
        return Err(bad(
            "gyrotol replaces its output directory as a whole; name a sub-directory such as results",
        ));
    }
    let name = dir.file_name().map_or(0, |n| n.len());
    if name > MAX_DIR_NAME_BYTES {
        return Err(format!(
            "its name is {name} bytes long; gyrotol keeps names up to {} bytes longer beside \
             it (.NAME{LONGEST_SIBLING_SUFFIX}PID) and a file system's names end at 255 bytes, \
             so at most {MAX_DIR_NAME_BYTES}",
            LONGEST_SIBLING_SUFFIX.len() + 11
        ));
    }
    match fs::symlink_metadata(dir) {
        Err(_) => Ok(dir.to_path_buf()),
        Ok(m) if m.is_symlink() || m.is_dir() => {
            let target = fs::canonicalize(dir).map_err(|e| e.to_string())?;
            if !target.is_dir() {
                return Err(bad("is a file, not a directory"));
            }
            let inside = std::env::current_dir()
                .and_then(fs::canonicalize)
                .is_ok_and(|cwd| cwd.starts_with(&target));
            if inside {
                return Err(bad(
                    "is or contains the current directory; gyrotol replaces its output directory as a whole, so run it from elsewhere",
                ));
            }
            Ok(target)
        }
        Ok(_) => Err(bad("is a file, not a directory")),
    }
}

/// Give `dir` the owner and group of `like`, as far as this process may: the
/// group where it is a member, the owner too as root.
#[cfg(unix)]
fn same_owner(dir: &Path, like: &fs::Metadata) {
    use std::os::unix::fs::MetadataExt;
    if std::os::unix::fs::chown(dir, Some(like.uid()), Some(like.gid())).is_err() {
        let _ = std::os::unix::fs::chown(dir, None, Some(like.gid()));
    }
}

#[cfg(not(unix))]
fn same_owner(_: &Path, _: &fs::Metadata) {}

/// A directory on another file system than its parent cannot be swapped.
#[cfg(unix)]
fn is_mount_point(target: &Path, parent: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(target), fs::metadata(parent)) {
        (Ok(t), Ok(p)) => t.dev() != p.dev(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn is_mount_point(_: &Path, _: &Path) -> bool {
    false
}

fn split(target: &Path) -> (PathBuf, String) {
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = target
        .file_name()
        .expect("resolve refuses paths without a final name")
        .to_string_lossy()
        .into_owned();
    (parent, name)
}

fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(|e| Error::io(dir, e))
}

/// Swap two directory entries atomically.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let a = CString::new(a.as_os_str().as_bytes())?;
    let b = CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: both are valid NUL-terminated paths that live across the call.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::ErrorKind::Unsupported.into())
}

fn exchange_unsupported(e: &std::io::Error) -> bool {
    #[cfg(target_os = "linux")]
    if let Some(code) = e.raw_os_error() {
        return [libc::EINVAL, libc::ENOSYS, libc::EOPNOTSUPP].contains(&code);
    }
    e.kind() == std::io::ErrorKind::Unsupported
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_staged_path_is_reported_as_published() {
        let pid = std::process::id();
        let staged = PathBuf::from(format!("/r/.mg4.gyrotol-tmp-{pid}/yield.png"));
        assert_eq!(as_published(&staged), PathBuf::from("/r/mg4/yield.png"));
        // Another process's staging name, and names that only look alike, stay.
        for kept in [
            format!("/r/.mg4.gyrotol-tmp-{}/yield.png", pid + 1),
            format!("/r/.gyrotol-tmp-{pid}/a"),
            "/r/mg4/yield.png".to_string(),
        ] {
            assert_eq!(as_published(Path::new(&kept)), PathBuf::from(&kept));
        }
    }
}
