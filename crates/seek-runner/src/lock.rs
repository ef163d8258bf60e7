//! One writer per run folder: an advisory lock held while a run or a merge writes there.
//!
//! Two `seek run` processes on the same `--out` (or a run and a merge into the same folder)
//! would both append to `episodes.jsonl` and then race to rewrite it. The writer takes an
//! exclusive advisory lock (`flock` on Unix, `LockFileEx` on Windows, through `fs4`) on
//! `DIR/.lock` and writes who it is into the file; a second writer finds the lock taken and
//! is refused with the holder's words. The operating system drops the lock when its holder
//! exits, however it exits, so a killed run leaves a `.lock` file that is no longer locked:
//! the next writer sees that the lock is stale, says so, and takes it.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use fs4::{FileExt, TryLockError};

use crate::{Error, Result};

/// The lock file of a run folder.
pub const LOCK: &str = ".lock";

/// An exclusive lock on a run folder, released when dropped (or when the process dies).
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
    stale: Option<String>,
}

impl RunLock {
    /// Takes the lock of the folder `dir` (which must exist) for `what` (`"seek run"`,
    /// `"seek merge"`), recording this process as its holder.
    ///
    /// # Errors
    /// [`Error::Busy`] naming the holder when another process has the lock; I/O errors.
    pub fn acquire(dir: &Path, what: &str) -> Result<Self> {
        let path = dir.join(LOCK);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        let mut previous = String::new();
        // What the last holder wrote (empty for a new file); unreadable bytes say nothing.
        let _ = file.read_to_string(&mut previous);
        let previous = previous.trim().to_owned();
        // Called through the trait: std's inherent `File::try_lock` (Rust 1.89) is newer
        // than the workspace's minimum Rust version.
        match FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(Error::Busy {
                    dir: dir.to_owned(),
                    holder: if previous.is_empty() {
                        "another process (it has not written its name yet)".into()
                    } else {
                        previous
                    },
                });
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        let since = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let holder = format!(
            "{what}, process {} on {}, since {since} (seconds since 1970)",
            std::process::id(),
            host_name()
        );
        let write = |file: &mut File| -> std::io::Result<()> {
            file.set_len(0)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(holder.as_bytes())?;
            file.write_all(b"\n")?;
            file.flush()
        };
        write(&mut file).map_err(|e| Error::io(&path, e))?;
        Ok(Self {
            file,
            path,
            stale: (!previous.is_empty()).then_some(previous),
        })
    }

    /// The holder's record left by a process that died holding the lock, if the lock was
    /// taken over from one (a killed run); `None` for a lock that was free and clean.
    #[must_use]
    pub fn stale(&self) -> Option<&str> {
        self.stale.as_deref()
    }

    /// The lock file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // A clean exit leaves an empty, unlocked file: no stale record for the next writer.
        let _ = self.file.set_len(0);
        let _ = FileExt::unlock(&self.file);
    }
}

/// This machine's name, for the holder's record (folders on shared file systems are seen
/// from several machines).
fn host_name() -> String {
    std::env::var("HOSTNAME")
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| {
            std::fs::read_to_string("/etc/hostname")
                .ok()
                .map(|h| h.trim().to_owned())
        })
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "an unknown host".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_with_the_holders_name() {
        let dir = tempfile::tempdir().unwrap();
        let first = RunLock::acquire(dir.path(), "seek run").unwrap();
        assert_eq!(first.stale(), None);
        // A second open file description of the same file: refused as another process is.
        let e = RunLock::acquire(dir.path(), "seek merge").unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains("in use by seek run, process")
                && message.contains(&std::process::id().to_string()),
            "{message}"
        );
        drop(first);
        let again = RunLock::acquire(dir.path(), "seek merge").unwrap();
        assert_eq!(again.stale(), None, "a released lock leaves no record");
    }

    #[test]
    fn a_lock_left_by_a_dead_process_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join(LOCK),
            "seek run, process 4242 on elsewhere, since 1\n",
        )
        .unwrap();
        let lock = RunLock::acquire(dir.path(), "seek run").unwrap();
        assert_eq!(
            lock.stale(),
            Some("seek run, process 4242 on elsewhere, since 1")
        );
        let now = std::fs::read_to_string(lock.path()).unwrap();
        assert!(now.contains(&format!("process {}", std::process::id())), "{now}");
    }
}
