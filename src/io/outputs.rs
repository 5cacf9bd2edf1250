//! The files one command reads and writes, checked before any work is done.
//!
//! Every output must be creatable where it is going (its folder exists and takes new files;
//! it is not itself a folder, a device or a read-only file), no output may be one of the
//! inputs or another output, and names that a later run would read as something else (the
//! sidecar `NAME.json` of the scan being read) are refused as outputs. Files are compared
//! as files, not as strings: the canonical folder plus the file name (outputs need not exist
//! yet), the canonical target of a symbolic link, and device and inode (hard links). The
//! writing itself is [`super::atomic::Batch`]'s. The path `-` is standard output where a
//! command offers it ([`OutputSet::output_or_stdout`]) and is refused elsewhere.

use std::path::{Path, PathBuf};

/// Why an output path is refused. `what` names the output as the user gave it (a flag such
/// as `--report`, or "the sidecar").
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The folder of the output does not exist.
    #[error("{what} {}: the folder {} does not exist", .path.display(), .folder.display())]
    MissingFolder { what: String, path: PathBuf, folder: PathBuf },
    /// The "folder" of the output is a file.
    #[error("{what} {}: {} is not a folder", .path.display(), .folder.display())]
    NotAFolder { what: String, path: PathBuf, folder: PathBuf },
    /// The output path is a folder.
    #[error("{what} {} is a folder; give a file name", .path.display())]
    IsFolder { what: String, path: PathBuf },
    /// The output path exists and is not a regular file (a device, a pipe, a socket): such a
    /// thing is never replaced by a file.
    #[error("{what} {} exists and is not a regular file; give another name", .path.display())]
    NotAFile { what: String, path: PathBuf },
    /// The output path is a read-only file: read-only is taken as "do not replace".
    #[error("{what} {} is read-only; make it writable or give another name", .path.display())]
    ReadOnly { what: String, path: PathBuf },
    /// The folder does not take new files.
    #[error("{what} {}: cannot create files in {}: {reason}", .path.display(), .folder.display())]
    Unwritable { what: String, path: PathBuf, folder: PathBuf, reason: String },
    /// The output is one of the inputs.
    #[error("{what} {} is the same file as {input_what} {}: an output never replaces an input; give another name", .path.display(), .input.display())]
    IsInput { what: String, path: PathBuf, input_what: String, input: PathBuf },
    /// Two outputs are the same file.
    #[error("{what} {} and {other_what} {} are the same file; give each output its own name", .path.display(), .other.display())]
    SameOutput { what: String, path: PathBuf, other_what: String, other: PathBuf },
    /// The output would be read as something else by a later run.
    #[error("{what} {}: {why}; give another name", .path.display())]
    Reserved { what: String, path: PathBuf, why: String },
    /// `-` (standard output) given for an output that is always a file.
    #[error("{what} -: this output is written to a file, not to standard output; give a file name")]
    NoStdout { what: String },
}

/// The path that names standard output.
pub const STDOUT: &str = "-";

/// True for `-`, which names standard output (never a file called `-`).
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == STDOUT
}

/// A file as named by the user.
#[derive(Clone, Debug)]
struct Named {
    what: String,
    path: PathBuf,
    /// `-` may name standard output here.
    stdout_ok: bool,
}

/// The identities of a path: every way two paths can name the same file.
#[derive(Debug, PartialEq, Eq)]
struct FileKey {
    /// Canonical folder joined with the file name (a path that need not exist yet).
    entry: Option<PathBuf>,
    /// Canonical path of the file itself (symbolic links resolved; existing files only).
    target: Option<PathBuf>,
    /// Device and inode (existing files only; catches hard links).
    inode: Option<(u64, u64)>,
}

impl FileKey {
    fn of(path: &Path) -> FileKey {
        let entry = path.file_name().and_then(|name| std::fs::canonicalize(folder_of(path)).ok().map(|d| d.join(name)));
        FileKey { entry, target: std::fs::canonicalize(path).ok(), inode: inode(path) }
    }

    fn same(&self, other: &FileKey) -> bool {
        let names = |k: &FileKey| [k.entry.clone(), k.target.clone()].into_iter().flatten().collect::<Vec<_>>();
        let (a, b) = (names(self), names(other));
        a.iter().any(|p| b.contains(p)) || (self.inode.is_some() && self.inode == other.inode)
    }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_path: &Path) -> Option<(u64, u64)> {
    None
}

/// The folder a file goes in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The inputs, outputs and reserved names of one command. Add them all, then
/// [`OutputSet::check`] before doing any work.
#[derive(Debug, Default)]
pub struct OutputSet {
    inputs: Vec<Named>,
    outputs: Vec<Named>,
    reserved: Vec<(PathBuf, String)>,
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        OutputSet::default()
    }

    /// A file the command reads (`what`: how to name it in a message, e.g. "the input scan").
    pub fn input(&mut self, what: impl Into<String>, path: &Path) -> &mut Self {
        self.inputs.push(Named { what: what.into(), path: path.to_path_buf(), stdout_ok: false });
        self
    }

    /// A file the command writes (`what`: the flag or role, e.g. "--report").
    pub fn output(&mut self, what: impl Into<String>, path: &Path) -> &mut Self {
        self.outputs.push(Named { what: what.into(), path: path.to_path_buf(), stdout_ok: false });
        self
    }

    /// An output that may be standard output (`-`): then none of the file checks apply, only
    /// that no other output is standard output too.
    pub fn output_or_stdout(&mut self, what: impl Into<String>, path: &Path) -> &mut Self {
        self.outputs.push(Named { what: what.into(), path: path.to_path_buf(), stdout_ok: true });
        self
    }

    /// A name no output may take, and why (completes "PATH: WHY; give another name").
    pub fn reserve(&mut self, path: &Path, why: impl Into<String>) -> &mut Self {
        self.reserved.push((path.to_path_buf(), why.into()));
        self
    }

    /// The outputs, in the order added.
    pub fn outputs(&self) -> impl Iterator<Item = &Path> {
        self.outputs.iter().map(|n| n.path.as_path())
    }

    /// Checks every output in the order added: that it can be written, that it is not an
    /// input, not a reserved name and not an earlier output. Touches nothing but a probe
    /// file created and removed in each output's folder.
    pub fn check(&self) -> Result<(), OutputError> {
        let input_keys: Vec<FileKey> = self.inputs.iter().map(|n| FileKey::of(&n.path)).collect();
        let reserved_keys: Vec<FileKey> = self.reserved.iter().map(|(p, _)| FileKey::of(p)).collect();
        let mut earlier: Vec<(&Named, FileKey)> = Vec::with_capacity(self.outputs.len());
        let mut stdout: Option<&Named> = None;
        for out in self.outputs.iter() {
            if is_stdout(&out.path) {
                if !out.stdout_ok {
                    return Err(OutputError::NoStdout { what: out.what.clone() });
                }
                if let Some(other) = stdout {
                    return Err(OutputError::SameOutput { what: other.what.clone(), path: other.path.clone(), other_what: out.what.clone(), other: out.path.clone() });
                }
                stdout = Some(out);
                continue;
            }
            writable(out)?;
            let key = FileKey::of(&out.path);
            if let Some(k) = input_keys.iter().position(|i| i.same(&key)) {
                let input = &self.inputs[k];
                return Err(OutputError::IsInput { what: out.what.clone(), path: out.path.clone(), input_what: input.what.clone(), input: input.path.clone() });
            }
            if let Some(k) = reserved_keys.iter().position(|r| r.same(&key)) {
                return Err(OutputError::Reserved { what: out.what.clone(), path: out.path.clone(), why: self.reserved[k].1.clone() });
            }
            if let Some((other, _)) = earlier.iter().find(|(_, k)| k.same(&key)) {
                return Err(OutputError::SameOutput { what: other.what.clone(), path: other.path.clone(), other_what: out.what.clone(), other: out.path.clone() });
            }
            earlier.push((out, key));
        }
        Ok(())
    }
}

/// Whether `out` can be created or replaced by renaming a new file onto it.
fn writable(out: &Named) -> Result<(), OutputError> {
    let (what, path) = (|| out.what.clone(), || out.path.clone());
    let trailing_slash = out.path.as_os_str().as_encoded_bytes().last() == Some(&b'/');
    if out.path.file_name().is_none() || trailing_slash {
        return Err(OutputError::IsFolder { what: what(), path: path() });
    }
    let folder = folder_of(&out.path);
    match std::fs::metadata(folder) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(OutputError::MissingFolder { what: what(), path: path(), folder: folder.into() })
        }
        Err(e) => return Err(OutputError::Unwritable { what: what(), path: path(), folder: folder.into(), reason: e.to_string() }),
        Ok(m) if !m.is_dir() => return Err(OutputError::NotAFolder { what: what(), path: path(), folder: folder.into() }),
        Ok(_) => {}
    }
    if let Ok(m) = std::fs::metadata(&out.path) {
        if m.is_dir() {
            return Err(OutputError::IsFolder { what: what(), path: path() });
        }
        if !m.is_file() {
            return Err(OutputError::NotAFile { what: what(), path: path() });
        }
        if m.permissions().readonly() {
            return Err(OutputError::ReadOnly { what: what(), path: path() });
        }
    }
    tempfile::Builder::new()
        .prefix(".orgmesh-probe")
        .tempfile_in(folder)
        .map(drop)
        // The OS reason without tempfile's "at path <probe name>".
        .map_err(|e| OutputError::Unwritable { what: what(), path: path(), folder: folder.into(), reason: e.to_string().split(" at path ").next().unwrap_or_default().to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(dir: &Path) -> OutputSet {
        let mut s = OutputSet::new();
        s.input("the input scan", &dir.join("scan.npy"));
        s
    }

    #[test]
    fn outputs_are_compared_as_files() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path();
        std::fs::write(dir.join("scan.npy"), b"x").unwrap();
        // The input under another spelling.
        let e = set(dir).output("-o", &dir.join("sub/../scan.npy")).check();
        assert!(matches!(e, Err(OutputError::MissingFolder { .. })), "{e:?}");
        std::fs::create_dir(dir.join("sub")).unwrap();
        let e = set(dir).output("--report", &dir.join("sub/../scan.npy")).check().unwrap_err();
        assert!(matches!(e, OutputError::IsInput { .. }), "{e}");
        assert!(e.to_string().contains("the input scan"), "{e}");
        // Two outputs differing by "./".
        let e = set(dir).output("-o", &dir.join("a.ply")).output("--report", &dir.join("./a.ply")).check().unwrap_err();
        assert!(matches!(e, OutputError::SameOutput { .. }), "{e}");
        // A hard link and a symbolic link to the input.
        std::fs::hard_link(dir.join("scan.npy"), dir.join("hard.json")).unwrap();
        assert!(matches!(set(dir).output("--report", &dir.join("hard.json")).check(), Err(OutputError::IsInput { .. })));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(dir.join("scan.npy"), dir.join("soft.json")).unwrap();
            assert!(matches!(set(dir).output("--report", &dir.join("soft.json")).check(), Err(OutputError::IsInput { .. })));
        }
        // Distinct new files pass and leave nothing behind.
        set(dir).output("-o", &dir.join("a.ply")).output("--report", &dir.join("a.json")).check().unwrap();
        assert!(!dir.join("a.ply").exists() && !dir.join("a.json").exists());
        let left = std::fs::read_dir(dir).unwrap().filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with(".orgmesh")).count();
        assert_eq!(left, 0, "probe left behind");
    }

    #[test]
    fn unusable_places_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path();
        std::fs::create_dir(dir.join("folder")).unwrap();
        std::fs::write(dir.join("file"), b"x").unwrap();
        let one = |p: &Path| OutputSet::new().output("-o", p).check();
        assert!(matches!(one(&dir.join("folder")), Err(OutputError::IsFolder { .. })));
        assert!(matches!(one(Path::new("new-folder/")), Err(OutputError::IsFolder { .. })));
        assert!(matches!(one(&dir.join("file/x.ply")), Err(OutputError::NotAFolder { .. })));
        assert!(matches!(one(&dir.join("missing/x.ply")), Err(OutputError::MissingFolder { .. })));
        let ro = dir.join("ro.ply");
        std::fs::write(&ro, b"x").unwrap();
        let mut p = std::fs::metadata(&ro).unwrap().permissions();
        p.set_readonly(true);
        std::fs::set_permissions(&ro, p).unwrap();
        assert!(matches!(one(&ro), Err(OutputError::ReadOnly { .. })));
        #[cfg(unix)]
        assert!(matches!(one(Path::new("/dev/null")), Err(OutputError::NotAFile { .. })));
        let e = OutputSet::new().reserve(&dir.join("scan.json"), "it would be read as the sidecar").output("--report", &dir.join("scan.json")).check().unwrap_err();
        assert!(e.to_string().contains("read as the sidecar"), "{e}");
    }

    #[test]
    fn standard_output_only_where_offered_and_once() {
        let stdout = Path::new(STDOUT);
        assert!(matches!(OutputSet::new().output("--elements", stdout).check(), Err(OutputError::NoStdout { .. })));
        // No file checks for `-`: a file called `-` need not be creatable in the working folder.
        assert!(OutputSet::new().output_or_stdout("-o", stdout).check().is_ok());
        let e = OutputSet::new().output_or_stdout("-o", stdout).output_or_stdout("--report", stdout).check().unwrap_err();
        assert!(matches!(e, OutputError::SameOutput { .. }), "{e}");
    }
}
