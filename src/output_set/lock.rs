//! The lock file of one output: created exclusively beside it, holding the writer's pid; removed when the
//! [`Lock`] is dropped. A lock whose pid no longer runs is stale and taken over (with a note).

use super::{OutputSetError, io};
use std::path::{Path, PathBuf};

/// A held lock; dropping it removes the file.
#[derive(Debug)]
pub(super) struct Lock {
    path: PathBuf,
}

/// The lock file of the output named `name` in `parent`.
pub(super) fn lock_path(parent: &Path, name: &str) -> PathBuf {
    parent.join(format!(".{name}.lock"))
}

/// Whether a process with this pid runs (Linux `/proc`; elsewhere every pid counts as running, so a stale lock
/// must be removed by hand).
pub(super) fn pid_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") { Path::new(&format!("/proc/{pid}")).exists() } else { true }
}

impl Lock {
    /// Create the lock `path` of the output `out` exclusively; a lock of a dead pid is stale and taken over.
    pub(super) fn take(path: PathBuf, out: &Path, notes: &mut Vec<String>) -> Result<Self, OutputSetError> {
        use std::io::Write;
        let pid = std::process::id();
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    // Held from here on: a failed write still removes the file on drop.
                    let lock = Self { path };
                    writeln!(f, "{pid}").map_err(io("cannot write the lock file", &lock.path))?;
                    return Ok(lock);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = read_pid(&path);
                    match text.trim().parse::<u32>() {
                        Ok(other) if other != pid && pid_alive(other) => {
                            return Err(OutputSetError::Locked {
                                out: out.display().to_string(),
                                lock: path.display().to_string(),
                                pid: other,
                            });
                        }
                        _ => {
                            match std::fs::remove_file(&path) {
                                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                                    return Err(io("cannot remove the stale lock file", &path)(e));
                                }
                                _ => {}
                            }
                            notes.push(format!(
                                "removed the stale lock {} (pid `{}` no longer runs)",
                                path.display(),
                                text.trim()
                            ));
                        }
                    }
                }
                Err(e) => return Err(io("cannot create the lock file", &path)(e)),
            }
        }
        Err(io("cannot create the lock file", &path)(std::io::Error::other("it reappeared after removing a stale one")))
    }
}

/// The lock's text; a writer that just created it may not have written its pid yet, so an empty or partial
/// text is read again for up to 0.2 s before it counts as a stale lock of a writer killed in between.
fn read_pid(path: &Path) -> String {
    let mut text = String::new();
    for _ in 0..10 {
        text = std::fs::read_to_string(path).unwrap_or_default();
        if text.ends_with('\n') {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    text
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
