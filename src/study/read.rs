//! Reading a study file: bounded, so that `/dev/zero`, a FIFO or a stray large
//! file is refused instead of read until memory runs out, and checked as UTF-8.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// The largest study file read. A real study is a few KB; 1 MiB leaves room for
/// long comments and tables without letting a wrong path exhaust memory.
pub const MAX_STUDY_BYTES: u64 = 1 << 20;

/// The text of the study file at `path`.
pub fn study_text(path: &Path) -> Result<String> {
    let refuse = |reason: String| Error::StudyFile {
        path: path.to_path_buf(),
        reason,
    };
    // Only a regular file is opened: a directory fails to read with a bare OS
    // error, and opening a FIFO blocks until a writer comes (forever, for none).
    if let Ok(meta) = std::fs::metadata(path) {
        if !meta.is_file() {
            return Err(refuse(format!(
                "is {}, not a study file (a regular file)",
                file_type_name(&meta.file_type())
            )));
        }
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut bytes = Vec::new();
    // One byte past the limit tells "exactly at the limit" from "larger".
    file.take(MAX_STUDY_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > MAX_STUDY_BYTES {
        return Err(refuse(format!(
            "is larger than {MAX_STUDY_BYTES} bytes (1 MiB); a study file is a few KB of TOML"
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = valid.len() - valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        refuse(format!(
            "is not UTF-8 text (invalid byte 0x{:02x} at {line}:{column}); a study file is TOML, which is UTF-8",
            e.as_bytes()[valid.len()]
        ))
    })
}

/// What a path that is not a regular file is, for messages.
pub fn file_type_name(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}
