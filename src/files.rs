//! Atomic file writes: every single-shot output (meshes, pictures, tables, reports)
//! is written to a temporary file beside its destination, synced, and renamed over
//! it, so a crash or a full disk never leaves a half-written file that looks
//! complete. Domain-free; used by every layer that writes files.

use std::io::Write;
use std::path::Path;

/// Writes `contents` to a temporary file beside `path`, syncs it, and renames it over
/// `path` (atomic on POSIX file systems). On failure the temporary file is removed.
pub fn write_atomically(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let temp = temporary_beside(path)?;
    let result = std::fs::File::create(&temp)
        .and_then(|mut file| {
            file.write_all(contents)?;
            file.sync_all()
        })
        .and_then(|()| std::fs::rename(&temp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// The hidden temporary file beside `path` (same directory, so a rename is atomic)
/// that [`write_atomically`] and in-place edits of a file write before renaming.
pub fn temporary_beside(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path names no file")
    })?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(".tmp{}", std::process::id()));
    Ok(path.with_file_name(temp_name))
}
