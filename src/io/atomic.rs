//! Atomic file replacement: write to a temporary file in the target's directory, then
//! rename it over the target. Readers of `path` see either the old file or the complete
//! new one, never a half-written file, and a failed write leaves `path` untouched.

use std::io::{BufWriter, Write};
use std::path::Path;

/// Streams `f`'s output into `path` atomically.
///
/// `f` gets a buffered writer onto a `tempfile::NamedTempFile` created next to `path`
/// (same directory, so the final rename cannot cross file systems). Only when `f`
/// succeeds and the data is flushed and synced is the temporary renamed onto `path`. On
/// any error, including `f`'s own, the temporary is removed and `path` is not created or
/// changed. Generic over the error type so that mesh and matrix writers share it; OS
/// errors arrive through `E: From<std::io::Error>` and the caller attaches the path.
pub fn write_atomic<E, F>(path: &Path, f: F) -> Result<(), E>
where
    E: From<std::io::Error>,
    F: FnOnce(&mut dyn Write) -> Result<(), E>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = tempfile::Builder::new().prefix(".orgmesh-tmp").tempfile_in(dir)?;
    let mut w = BufWriter::with_capacity(1 << 16, tmp);
    f(&mut w)?;
    // into_inner flushes; on failure the NamedTempFile inside is dropped (and removed).
    let tmp = w.into_inner().map_err(|e| e.into_error())?;
    tmp.as_file().sync_all()?;
    set_permissions(path, &tmp);
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// `NamedTempFile` is created 0600; give the result the permissions of the file it
/// replaces, or ordinary 0644 for a new file, so outputs stay readable by others.
#[cfg(unix)]
fn set_permissions(path: &Path, tmp: &tempfile::NamedTempFile) {
    use std::os::unix::fs::PermissionsExt;
    let perms = match std::fs::metadata(path) {
        Ok(m) => m.permissions(),
        Err(_) => std::fs::Permissions::from_mode(0o644),
    };
    let _ = tmp.as_file().set_permissions(perms);
}

#[cfg(not(unix))]
fn set_permissions(_path: &Path, _tmp: &tempfile::NamedTempFile) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn success_replaces_and_failure_keeps_old_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic::<std::io::Error, _>(&p, |w| w.write_all(b"one")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        let r = write_atomic::<std::io::Error, _>(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        // No temporary left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failure_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.txt");
        let r = write_atomic::<std::io::Error, _>(&p, |_| Err(std::io::Error::other("no")));
        assert!(r.is_err());
        assert!(!p.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("nope/c.txt");
        assert!(write_atomic::<std::io::Error, _>(&p, |w| w.write_all(b"x")).is_err());
    }
}
