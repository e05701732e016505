//! Atomic file replacement: every file `tether` writes for a user appears whole or not at all.
//! The bytes go to a temporary name unique to this process and call in the same directory, are
//! synced, and are renamed over the destination; the directory is then synced so the rename
//! survives a crash.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A temporary path beside `dest`, unique to this process and call: `.STEM.tmp-PID-N.EXT`
/// (hidden, and with the destination's extension, for writers that pick the format from it).
pub fn temp_beside(dest: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let stem = dest
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let ext = dest
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    dest.with_file_name(format!(".{stem}.tmp-{}-{n}{ext}", std::process::id()))
}

/// Refuses, before any work, a destination the user named with `flag` that cannot be written
/// as asked: an extension other than `extensions`, a directory that does not exist, or a path
/// that is itself a directory. Bad input ([`crate::InputError`], exit 2), instead of a failure
/// after the run.
pub fn check_destination(flag: &str, dest: &Path, extensions: &[&str]) -> Result<()> {
    let bad =
        |why: String| Err(crate::InputError(format!("{flag} {}: {why}", dest.display())).into());
    let ext = dest.extension().and_then(|e| e.to_str());
    if !extensions.iter().any(|x| Some(*x) == ext) {
        let list: Vec<String> = extensions.iter().map(|x| format!(".{x}")).collect();
        return bad(format!("expected a file ending in {}", list.join(" or ")));
    }
    let dir = dest
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return bad(format!(
            "expected a file in an existing directory; {} is not one",
            dir.display()
        ));
    }
    if dest.is_dir() {
        return bad("expected a file name; this is a directory".into());
    }
    Ok(())
}

/// Writes `bytes` to `dest` atomically.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(dest, |tmp| write_bytes(tmp, bytes))
}

/// Lets `fill` write the file at a temporary path (e.g. a plotting backend that only writes to
/// a path), then syncs it and renames it to `dest`. On any error the temporary file is removed.
pub fn write_atomic_with(dest: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    write_via(&temp_beside(dest), dest, fill)
}

/// The one mechanism behind every atomic write: `fill` writes the file at `tmp` (a path on the
/// destination's file system that no reader looks at), which is then synced and renamed to
/// `dest`; on any error the temporary file is removed.
pub fn write_via(tmp: &Path, dest: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let result = fill(tmp).and_then(|()| publish(tmp, dest));
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Writes `bytes` to a new file at `path` (not atomic by itself).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = std::fs::File::create(path)
        .with_context(|| format!("{}: cannot create", path.display()))?;
    f.write_all(bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}

fn publish(tmp: &Path, dest: &Path) -> Result<()> {
    std::fs::File::open(tmp)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("{}: cannot sync", tmp.display()))?;
    std::fs::rename(tmp, dest)
        .with_context(|| format!("{}: cannot rename into place", dest.display()))?;
    if let Some(dir) = dest.parent().filter(|d| !d.as_os_str().is_empty()) {
        // A directory sync is what makes the rename durable; some file systems refuse it, and
        // the file is already complete, so a refusal is not an error.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        std::fs::write(&dest, b"old").unwrap();
        write_atomic(&dest, b"new contents").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new contents");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 1, "a temporary file was left behind");
    }

    #[test]
    fn a_failed_fill_keeps_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("b.png");
        std::fs::write(&dest, b"old").unwrap();
        let err = write_atomic_with(&dest, |tmp| {
            std::fs::write(tmp, b"half")?;
            anyhow::bail!("the plot failed")
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn temporary_names_are_unique_per_call() {
        let p = Path::new("/x/y.png");
        assert_ne!(temp_beside(p), temp_beside(p));
    }
}
