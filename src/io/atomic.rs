//! Atomic file replacement: write to a temporary file in the target's directory, then
//! rename it over the target. Readers of `path` see either the old file or the complete
//! new one, never a half-written file, and a failed write leaves `path` untouched.
//!
//! [`Batch`] does the same for the several files of one command (a mesh and its report, a
//! scan and its sidecar): every file is written completely before any is renamed into place,
//! so a failure in any of them leaves none of them behind. One file of a batch may be
//! standard output (the path `-`, see [`super::outputs::is_stdout`]): it is held in memory and
//! written only after every rename succeeded, so a failed run puts nothing on the pipe.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether staged files are flushed to disk (`fsync`) before the rename. The rename alone
/// already keeps readers from ever seeing a partial file; syncing also makes the new file
/// survive a power loss, at a price: 0.65 s for a 600 MB STL on this project's machine, four
/// times the write itself. Off by default, as in the mesh tools users compare against
/// (`orgmesh --sync` turns it on).
static SYNC: AtomicBool = AtomicBool::new(false);

/// Turns the flush to disk before each rename on or off (see [`SYNC`]).
pub fn set_sync(on: bool) {
    SYNC.store(on, Ordering::Relaxed);
}

/// A completely written (and, with [`set_sync`], synced) temporary file next to its target, not yet renamed onto
/// it. Dropping it removes the temporary.
#[derive(Debug)]
pub struct Staged {
    tmp: tempfile::NamedTempFile,
    target: PathBuf,
}

impl Staged {
    /// The file this will replace or create.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the temporary onto the target.
    pub fn commit(self) -> std::io::Result<()> {
        self.tmp.persist(&self.target).map(drop).map_err(|e| e.error)
    }
}

/// The folder a file goes in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Streams `f`'s output into a temporary file next to `path` (same directory, so the final
/// rename cannot cross file systems), flushed and synced, with the permissions of the file
/// it will replace. On any error, including `f`'s own, the temporary is removed. Generic
/// over the error type so that mesh and matrix writers share it; OS errors arrive through
/// `E: From<std::io::Error>` and the caller attaches the path.
pub fn stage<E, F>(path: &Path, f: F) -> Result<Staged, E>
where
    E: From<std::io::Error>,
    F: FnOnce(&mut dyn Write) -> Result<(), E>,
{
    stage_send(path, |w| f(w))
}

/// [`stage`] for a writer that other threads may drive (a streamed, parallel writer).
pub fn stage_send<E, F>(path: &Path, f: F) -> Result<Staged, E>
where
    E: From<std::io::Error>,
    F: FnOnce(&mut (dyn Write + Send)) -> Result<(), E>,
{
    let tmp = tempfile::Builder::new().prefix(".orgmesh-tmp").tempfile_in(folder_of(path))?;
    let mut w = BufWriter::with_capacity(1 << 16, tmp);
    f(&mut w)?;
    // into_inner flushes; on failure the NamedTempFile inside is dropped (and removed).
    let tmp = w.into_inner().map_err(|e| e.into_error())?;
    if SYNC.load(Ordering::Relaxed) {
        tmp.as_file().sync_all()?;
    }
    set_permissions(path, &tmp);
    Ok(Staged { tmp, target: path.to_path_buf() })
}

/// Streams `f`'s output into `path` atomically: [`stage`], then rename. On any error `path`
/// is not created or changed and no temporary is left.
pub fn write_atomic<E, F>(path: &Path, f: F) -> Result<(), E>
where
    E: From<std::io::Error>,
    F: FnOnce(&mut dyn Write) -> Result<(), E>,
{
    stage(path, f)?.commit()?;
    Ok(())
}

/// Renaming a finished file into place failed (after every file of the batch was written).
#[derive(Debug, thiserror::Error)]
#[error("cannot move the finished {} into place: {error}", .path.display())]
pub struct CommitError {
    /// The target that could not be replaced.
    pub path: PathBuf,
    /// Cause.
    pub error: std::io::Error,
}

/// The files of one command, written as one unit. [`Batch::write`] stages each file
/// completely; [`Batch::commit`] renames them all into place. Dropping a batch without
/// committing (an error in a later file, in the computation, anywhere) removes every
/// temporary, so nothing of the run is left behind and every old file is untouched.
///
/// The renames themselves cannot be one atomic step. Should one fail (the checks before any
/// work make that rare: the temporaries already sit in the right folders), the files renamed
/// before it are rolled back: new ones removed, replaced ones restored from a hard link taken
/// just before the rename (on file systems without hard links a replaced file cannot be
/// restored, and the error says which file failed).
#[derive(Debug, Default)]
pub struct Batch {
    staged: Vec<Staged>,
    /// The bytes for standard output, written last.
    stdout: Option<Vec<u8>>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Batch::default()
    }

    /// Stages one file (see [`stage`]); nothing appears at `path` before [`Batch::commit`].
    pub fn write<E, F>(&mut self, path: &Path, f: F) -> Result<(), E>
    where
        E: From<std::io::Error>,
        F: FnOnce(&mut dyn Write) -> Result<(), E>,
    {
        if super::outputs::is_stdout(path) {
            if self.stdout.is_some() {
                return Err(std::io::Error::other("standard output (-) is already taken by another output of this run").into());
            }
            let mut bytes = Vec::new();
            f(&mut bytes)?;
            self.stdout = Some(bytes);
            return Ok(());
        }
        self.staged.push(stage(path, f)?);
        Ok(())
    }

    /// Stages one file written by a writer other threads may drive. Standard output is not
    /// staged here: a streamed output there goes straight out (see the CLI).
    pub fn write_send<E, F>(&mut self, path: &Path, f: F) -> Result<(), E>
    where
        E: From<std::io::Error>,
        F: FnOnce(&mut (dyn Write + Send)) -> Result<(), E>,
    {
        if super::outputs::is_stdout(path) {
            return Err(std::io::Error::other("a streamed output to standard output is not staged").into());
        }
        self.staged.push(stage_send(path, f)?);
        Ok(())
    }

    /// The targets staged so far, in order.
    pub fn targets(&self) -> impl Iterator<Item = &Path> {
        self.staged.iter().map(Staged::target)
    }

    /// Renames every staged file onto its target, in the order written; on a failure rolls
    /// the earlier ones back (see [`Batch`]) and removes the remaining temporaries.
    pub fn commit(self) -> Result<(), CommitError> {
        // Each committed target with the hard link to the file it replaced (None: it is new,
        // or the link could not be made).
        let mut done: Vec<(PathBuf, Option<tempfile::TempPath>, bool)> = Vec::with_capacity(self.staged.len());
        for s in self.staged {
            let existed = s.target.symlink_metadata().is_ok();
            let backup = if existed { backup_of(&s.target) } else { None };
            let target = s.target.clone();
            if let Err(error) = s.commit() {
                for (t, backup, existed) in done.into_iter().rev() {
                    match backup {
                        Some(b) => drop(b.persist(&t)),
                        None if !existed => drop(std::fs::remove_file(&t)),
                        None => {}
                    }
                }
                return Err(CommitError { path: target, error });
            }
            done.push((target, backup, existed));
        }
        if let Some(bytes) = self.stdout {
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes).and_then(|()| out.flush()).map_err(|error| CommitError { path: PathBuf::from(super::outputs::STDOUT), error })?;
        }
        Ok(())
    }
}

/// A hard link to `target` under a fresh temporary name in its folder, removed when dropped.
fn backup_of(target: &Path) -> Option<tempfile::TempPath> {
    tempfile::Builder::new()
        .prefix(".orgmesh-old")
        .make_in(folder_of(target), |p| std::fs::hard_link(target, p))
        .ok()
        .map(tempfile::NamedTempFile::into_temp_path)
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
    fn batch_takes_standard_output_once_and_stages_no_file_for_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut b = Batch::new();
        b.write::<std::io::Error, _>(Path::new("-"), |w| w.write_all(b"")).unwrap();
        assert!(b.write::<std::io::Error, _>(Path::new("-"), |w| w.write_all(b"x")).is_err());
        b.write::<std::io::Error, _>(&dir.path().join("a.txt"), |w| w.write_all(b"a")).unwrap();
        assert_eq!(b.targets().count(), 1);
        b.commit().unwrap();
        assert_eq!(std::fs::read(dir.path().join("a.txt")).unwrap(), b"a");
        assert!(!Path::new("-").exists());
    }

    #[test]
    fn batch_writes_nothing_until_commit_and_nothing_on_error() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        std::fs::write(&a, b"old").unwrap();
        let mut batch = Batch::new();
        batch.write::<std::io::Error, _>(&a, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        let r = batch.write::<std::io::Error, _>(&b, |_| Err(std::io::Error::other("no")));
        assert!(r.is_err());
        drop(batch);
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "temporaries left");
        let mut batch = Batch::new();
        batch.write::<std::io::Error, _>(&a, |w| w.write_all(b"new")).unwrap();
        batch.write::<std::io::Error, _>(&b, |w| w.write_all(b"bee")).unwrap();
        assert_eq!(batch.targets().count(), 2);
        batch.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new");
        assert_eq!(std::fs::read(&b).unwrap(), b"bee");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "temporaries or backups left");
    }

    #[test]
    fn a_failed_rename_rolls_the_earlier_ones_back() {
        let dir = tempfile::tempdir().unwrap();
        let (a, n, c) = (dir.path().join("a.txt"), dir.path().join("new.txt"), dir.path().join("c"));
        std::fs::write(&a, b"old").unwrap();
        let mut batch = Batch::new();
        batch.write::<std::io::Error, _>(&a, |w| w.write_all(b"new")).unwrap();
        batch.write::<std::io::Error, _>(&n, |w| w.write_all(b"n")).unwrap();
        batch.write::<std::io::Error, _>(&c, |w| w.write_all(b"c")).unwrap();
        // A folder appears at the last target after staging: its rename must fail.
        std::fs::create_dir(&c).unwrap();
        std::fs::write(c.join("keep"), b"k").unwrap();
        let e = batch.commit().unwrap_err();
        assert_eq!(e.path, c);
        assert_eq!(std::fs::read(&a).unwrap(), b"old", "replaced file restored");
        assert!(!n.exists(), "new file removed");
        let mut left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        left.sort();
        assert_eq!(left, ["a.txt", "c"], "temporaries or backups left");
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("nope/c.txt");
        assert!(write_atomic::<std::io::Error, _>(&p, |w| w.write_all(b"x")).is_err());
    }
}
