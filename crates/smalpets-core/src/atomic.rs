//! Atomic output: every file smalpets writes goes to a temporary sibling first and is
//! renamed into place, so a crash or a full disk never leaves a half-written avatar,
//! image or dataset behind (a rename within one folder is atomic on POSIX).
//!
//! A process killed outright (SIGKILL, power loss) cannot remove its temporaries, so
//! their names carry the writer's host and process id (`.smalpets-<pid>-<host>-…`) and
//! the next output into the same folder removes those whose process no longer runs
//! ([`sweep_stale`]).

use std::io::Write;
use std::path::{Path, PathBuf};

/// Why an output could not be written. The I/O error is the source, not part of the
/// message: smalpets prints error chains (`{:#}`), which would otherwise say it twice.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{}: cannot be written", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> WriteError + '_ {
    move |e| WriteError::Io {
        path: path.to_path_buf(),
        source: plain(e),
    }
}

/// The operating system's error without the ` at path "<temporary name>"` tempfile
/// appends (its wrapper is private, so the text is all there is to go by): the user
/// named `path`, and the hidden staging name would only mislead.
fn plain(e: std::io::Error) -> std::io::Error {
    let text = e.to_string();
    match text.rfind(" at path \"") {
        Some(i) if e.raw_os_error().is_none() => std::io::Error::new(e.kind(), &text[..i]),
        _ => e,
    }
}

/// The folder a path will be written into (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The prefix of this process's temporary names: `.smalpets-<pid>-<host>-`.
fn temp_prefix() -> String {
    format!(".smalpets-{}-{}-", std::process::id(), host())
}

/// This machine's name as it may appear in a file name (letters, digits, dots), so
/// folders shared between machines are only swept by their own; empty where unknown.
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap_or_default()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '.')
        .collect()
}

/// The process id in a temporary name of ours made on this host, if `name` is one.
fn owner_pid(name: &str, host: &str) -> Option<u32> {
    let (pid, rest) = name.strip_prefix(".smalpets-")?.split_once('-')?;
    let tail = rest.strip_prefix(host)?.strip_prefix('-')?;
    (!tail.is_empty()).then_some(())?;
    pid.parse().ok()
}

/// Removes the staging folders and temporary files in `dir` that smalpets processes on
/// this host left when they were killed: names of our pattern whose process id no longer
/// runs. Best effort and conservative: nothing is removed where process ids cannot be
/// checked (no `/proc`), and errors are ignored (the leftovers stay, harmlessly hidden).
pub fn sweep_stale(dir: impl AsRef<Path>) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let host = host();
    for e in entries.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| owner_pid(n, &host)) else {
            continue;
        };
        if pid == std::process::id() || proc.join(pid.to_string()).exists() {
            continue;
        }
        // The entry's own type: a symbolic link is removed, never followed.
        let _ = match e.file_type() {
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(e.path()),
            Ok(_) => std::fs::remove_file(e.path()),
            Err(_) => Ok(()),
        };
    }
}

/// [`sweep_stale`] of `dir`, once per folder per process: a fit writes hundreds of
/// files into the same few folders, and a killed run's leftovers need finding once.
fn sweep_once(dir: &Path) {
    static SWEPT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let key = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let mut swept = SWEPT.lock().unwrap_or_else(|e| e.into_inner());
    if !swept.contains(&key) {
        swept.push(key);
        drop(swept);
        sweep_stale(dir);
    }
}

/// Temp files are private (0600) by default; an output is meant to be shared like any
/// file the user writes, so it gets `mode` less the umask, as `open(2)` would give it.
fn shareable(builder: &mut tempfile::Builder<'_, '_>, mode: u32) {
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(mode));
    #[cfg(not(unix))]
    let _ = (builder, mode);
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams into `path` atomically: `fill` writes into a buffered temp file, which is
/// renamed over `path` only when `fill` succeeds.
pub fn write_atomic_with(
    path: impl AsRef<Path>,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let dir = parent_dir(path);
    sweep_once(dir);
    let mut builder = tempfile::Builder::new();
    shareable(&mut builder, 0o666);
    let tmp = builder
        .prefix(&temp_prefix())
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io_err(path))?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file());
        fill(&mut w).map_err(io_err(path))?;
        w.flush().map_err(io_err(path))?;
    }
    tmp.as_file().sync_all().map_err(io_err(path))?;
    tmp.persist(path).map_err(|e| WriteError::Io {
        path: path.to_path_buf(),
        source: e.error,
    })?;
    Ok(())
}

/// Checks up front that `path`'s folder exists and accepts new files, so long work
/// fails in its first second rather than at its end.
pub fn check_writable(path: impl AsRef<Path>) -> Result<(), WriteError> {
    let path = path.as_ref();
    let dir = parent_dir(path);
    tempfile::Builder::new()
        .prefix(&temp_prefix())
        .suffix(".probe")
        .tempfile_in(dir)
        .map(drop)
        .map_err(io_err(path))
}

/// A folder built under a temporary name beside its destination and renamed into
/// place by [`StagedDir::commit`]; dropped without commit, it is removed, so an
/// error half-way leaves nothing behind.
pub struct StagedDir {
    tmp: Option<tempfile::TempDir>,
    dest: PathBuf,
}

impl StagedDir {
    /// Starts staging `dest`. Fails if `dest` exists and is not an empty folder.
    pub fn new(dest: impl AsRef<Path>) -> Result<Self, WriteError> {
        let dest = dest.as_ref().to_path_buf();
        if dest.exists() {
            let empty = std::fs::read_dir(&dest)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false);
            if !empty {
                return Err(WriteError::Io {
                    source: std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        "it exists and is not an empty folder (choose another output or remove it)",
                    ),
                    path: dest,
                });
            }
        }
        let parent = parent_dir(&dest);
        sweep_stale(parent);
        let mut builder = tempfile::Builder::new();
        shareable(&mut builder, 0o777);
        let tmp = builder
            .prefix(&temp_prefix())
            .tempdir_in(parent)
            .map_err(io_err(&dest))?;
        Ok(Self {
            tmp: Some(tmp),
            dest,
        })
    }

    /// Where to write the folder's contents while staging.
    pub fn path(&self) -> &Path {
        self.tmp
            .as_ref()
            .expect("staged dir used after commit")
            .path()
    }

    /// The final destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Moves the staged folder into place.
    pub fn commit(mut self) -> Result<PathBuf, WriteError> {
        let tmp = self.tmp.take().expect("staged dir committed twice");
        let staged = tmp.keep();
        if self.dest.exists() {
            // An empty folder was checked in `new`; replace it.
            std::fs::remove_dir(&self.dest).map_err(io_err(&self.dest))?;
        }
        std::fs::rename(&staged, &self.dest).map_err(|e| {
            let _ = std::fs::remove_dir_all(&staged);
            WriteError::Io {
                path: self.dest.clone(),
                source: e,
            }
        })?;
        Ok(self.dest.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failed_fill_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        let r = write_atomic_with(&p, |_| Err(std::io::Error::other("boom")));
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn staged_dir_commit_and_drop() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out");
        {
            let s = StagedDir::new(&dest).unwrap();
            std::fs::write(s.path().join("x"), b"1").unwrap();
            // dropped without commit
        }
        assert!(!dest.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let s = StagedDir::new(&dest).unwrap();
        std::fs::write(s.path().join("x"), b"1").unwrap();
        s.commit().unwrap();
        assert!(dest.join("x").exists());
        assert!(StagedDir::new(&dest).is_err());
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_swept() {
        let dir = tempfile::tempdir().unwrap();
        let host = host();
        // A process id that cannot run: above the kernel's pid_max limit (2^22).
        let dead = 4_194_305;
        let stale_dir = dir.path().join(format!(".smalpets-{dead}-{host}-AbC123"));
        std::fs::create_dir(&stale_dir).unwrap();
        std::fs::write(stale_dir.join("avatar.safetensors"), b"half").unwrap();
        let stale_file = dir
            .path()
            .join(format!(".smalpets-{dead}-{host}-XyZ789.tmp"));
        std::fs::write(&stale_file, b"half").unwrap();
        let kept = [
            // A live process (this one, and the init process).
            format!(".smalpets-{}-{host}-live01", std::process::id()),
            format!(".smalpets-1-{host}-init01"),
            // Another machine's, and names that are not ours.
            format!(".smalpets-{dead}-elsewhere-AbC123"),
            ".smalpets-notapid-x".to_string(),
            "smalpets-4194305-x".to_string(),
        ];
        for k in &kept {
            std::fs::create_dir(dir.path().join(k)).unwrap();
        }
        write_atomic(dir.path().join("a.txt"), b"new").unwrap();
        if Path::new("/proc/self").exists() {
            assert!(!stale_dir.exists() && !stale_file.exists());
        }
        for k in &kept {
            assert!(dir.path().join(k).exists(), "{k} was removed");
        }
    }

    #[test]
    fn errors_name_the_destination_not_the_temporary() {
        let e = write_atomic("/nonexistent-dir-smalpets/x.png", b"x").unwrap_err();
        let cause = std::error::Error::source(&e).unwrap().to_string();
        assert!(
            !cause.contains(".smalpets-") && !cause.contains("at path"),
            "{cause}"
        );
        let e = StagedDir::new("/nonexistent-dir-smalpets/out")
            .err()
            .unwrap();
        let all = format!("{e}: {}", std::error::Error::source(&e).unwrap());
        assert!(all.starts_with("/nonexistent-dir-smalpets/out: "), "{all}");
        assert!(!all.contains(".smalpets-"), "{all}");
    }

    #[test]
    fn a_folder_is_swept_once_per_process_not_on_every_write() {
        let dir = tempfile::tempdir().unwrap();
        write_atomic(dir.path().join("a.txt"), b"1").unwrap();
        let stale = dir
            .path()
            .join(format!(".smalpets-4194305-{}-AbC123.tmp", host()));
        std::fs::write(&stale, b"half").unwrap();
        write_atomic(dir.path().join("b.txt"), b"2").unwrap();
        assert!(stale.exists(), "the second write swept the folder again");
    }

    #[test]
    fn temporary_names_name_their_owner() {
        let host = host();
        let name = format!("{}AbC123", temp_prefix());
        assert_eq!(owner_pid(&name, &host), Some(std::process::id()));
        assert_eq!(owner_pid(&temp_prefix(), &host), None);
    }

    #[test]
    fn unwritable_folder_is_reported() {
        let e = check_writable("/nonexistent-dir-smalpets/x.png").unwrap_err();
        assert!(e.to_string().contains("/nonexistent-dir-smalpets/x.png"));
    }

    #[cfg(unix)]
    #[test]
    fn outputs_are_not_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("out.bin");
        write_atomic(&f, b"x").unwrap();
        let staged = StagedDir::new(dir.path().join("folder")).unwrap();
        let d = staged.commit().unwrap();
        for p in [f, d] {
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_ne!(mode & 0o044, 0, "{} is private: {mode:o}", p.display());
        }
    }
}
