//! A folder output set (docs/reliability.md, "Output sets"): a stage that writes several files into one `--out`
//! folder writes them into a staging folder beside it and publishes the set by renaming folders, so a reader sees
//! the complete old set, the complete new set, or (for the instant between two renames) no folder — never files
//! of two runs side by side. A lock file beside the folder refuses a second writer.
//!
//! For `--out DIR` (parent `P`, name `N`) the writer uses, all in `P`:
//!
//! - `.N.lock` — created exclusively, holds the writer's pid; a lock whose pid no longer runs is stale and taken
//!   over (reported);
//! - `.N.staging-<pid>` — the new set while it is written (removed on error);
//! - `.N.old-<pid>` — the old set between the two renames of [`OutputSet::publish`] (removed after).
//!
//! A writer killed at any point leaves at most a stale lock, a staging folder and an old folder; the next writer
//! removes them, and restores the old folder when `DIR` itself is missing (killed between the renames), so the
//! complete old set comes back. What it cleaned up is returned as notes.

use super::lock::{Lock, lock_path};
use super::{MARKER, Marker, OutputSetError, io, split, sync_dir};
use std::path::{Path, PathBuf};

/// What `--out` held when the writer took its lock (after a killed writer's old set was restored).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Prior {
    /// Nothing, or an empty folder.
    Empty,
    /// A set written by the same command.
    Own(Marker),
    /// Anything else: a file, a set of another command, or a non-empty folder without a marker; the text says
    /// which (`is not empty and not an ndrisk output set (2 entries: notes.txt, thesis.tex)`).
    Other(String),
}

/// What is at `out` ([`Prior`]) for a writer of sets of `command`.
fn prior(out: &Path, command: &str) -> Result<Prior, OutputSetError> {
    let meta = match std::fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Prior::Empty),
        Err(e) => return Err(io("cannot read", out)(e)),
    };
    if !meta.is_dir() {
        return Ok(Prior::Other("is not a folder".into()));
    }
    let mut names: Vec<String> = std::fs::read_dir(out)
        .map_err(io("cannot list", out))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    if let Some(m) = Marker::read(out) {
        if m.command != command {
            return Ok(Prior::Other(format!("holds the output of `ndrisk {}` ({})", m.command, m.what)));
        }
        // Entries beyond the set's own list (the warnings list is written beside the set after it is published).
        let foreign: Vec<String> =
            names.into_iter().filter(|n| n != MARKER && n != super::WARNINGS_CSV && !m.files.contains(n)).collect();
        if m.files.is_empty() || foreign.is_empty() {
            return Ok(Prior::Own(m));
        }
        return Ok(Prior::Other(format!(
            "holds an earlier output of `ndrisk {command}` ({}) and {} that it did not write",
            m.what,
            entries(&foreign)
        )));
    }
    if names.is_empty() {
        return Ok(Prior::Empty);
    }
    Ok(Prior::Other(format!("is not empty and not an ndrisk output set ({})", entries(&names))))
}

/// `2 entries: a, b` (the first three names, then `…`).
fn entries(names: &[String]) -> String {
    let n = names.len();
    let shown: Vec<&str> = names.iter().take(3).map(String::as_str).collect();
    let more = if n > 3 { ", …" } else { "" };
    format!("{n} entr{}: {}{more}", if n == 1 { "y" } else { "ies" }, shown.join(", "))
}

/// A staged output set of one `--out` folder; dropping it without [`OutputSet::publish`] removes the staging
/// folder and releases the lock (the old set stays).
#[derive(Debug)]
pub struct OutputSet {
    out: PathBuf,
    /// The command writing the set (its marker's `command`).
    command: String,
    /// What `out` held when the lock was taken.
    prior: Prior,
    staging: PathBuf,
    old: PathBuf,
    published: bool,
    /// What [`OutputSet::publish`] says it replaced ([`OutputSet::replaces`]).
    replaced: Option<String>,
    /// Released (removed) after the staging folder, when the set is dropped.
    _lock: Lock,
}

impl OutputSet {
    /// Take the lock for `out` as the writer of a set of `command`, clean up what killed writers left, and
    /// create an empty staging folder. Returns the set and notes on what was cleaned up; [`OutputSet::prior`]
    /// says what `out` holds, for the caller to decide whether it may be replaced.
    pub fn begin(out: &Path, command: &str) -> Result<(Self, Vec<String>), OutputSetError> {
        let (parent, name) = split(out)?;
        std::fs::create_dir_all(&parent).map_err(io("cannot create", &parent))?;
        let pid = std::process::id();
        let mut notes = Vec::new();
        let lock = Lock::take(lock_path(&parent, &name), out, &mut notes)?;
        let mut set = Self {
            out: out.to_path_buf(),
            command: command.to_string(),
            prior: Prior::Empty,
            staging: parent.join(format!(".{name}.staging-{pid}")),
            old: parent.join(format!(".{name}.old-{pid}")),
            published: false,
            replaced: None,
            _lock: lock,
        };
        set.recover(&parent, &name, &mut notes)?;
        set.prior = prior(out, command)?;
        std::fs::create_dir(&set.staging).map_err(io("cannot create", &set.staging))?;
        Ok((set, notes))
    }

    /// The folder to write the new set into.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// What `out` held when the lock was taken.
    pub fn prior(&self) -> &Prior {
        &self.prior
    }

    /// The published folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Records what publishing replaces (`previous contents: …`, or `--replace: it …`), for the note
    /// [`OutputSet::publish`] returns: "replaced DIR (…)" is said after it happened, never before work that may
    /// fail.
    pub fn replaces(&mut self, what: String) {
        self.replaced = Some(what);
    }

    /// Publish the staged set as `out` with its marker saying `what` it holds (old set renamed aside, staging
    /// renamed in, old set removed). Returns the note `replaced DIR (…)` when it replaced an earlier set
    /// ([`OutputSet::replaces`]), for the command to print.
    pub fn publish(mut self, what: &str) -> Result<Option<String>, OutputSetError> {
        let mut files: Vec<String> = std::fs::read_dir(&self.staging)
            .map_err(io("cannot list", &self.staging))?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != MARKER)
            .collect();
        files.sort();
        let marker = Marker { command: self.command.clone(), what: what.to_string(), files };
        let mp = self.staging.join(MARKER);
        crate::atomic::write_staged(&mp, marker.to_text().as_bytes()).map_err(io("cannot write", &mp))?;
        if self.out.exists() {
            std::fs::rename(&self.out, &self.old).map_err(io("cannot move the old set aside", &self.out))?;
        }
        std::fs::rename(&self.staging, &self.out).map_err(io("cannot publish", &self.out))?;
        self.published = true;
        sync_dir(crate::atomic::parent_dir(&self.out));
        if self.old.exists() {
            std::fs::remove_dir_all(&self.old).map_err(io("cannot remove the old set", &self.old))?;
        }
        Ok(self.replaced.take().map(|r| format!("replaced {} ({r})", self.out.display())))
    }

    /// Remove staging and old folders of dead writers of the same `out`; restore an old set when `out` is gone.
    fn recover(&self, parent: &Path, name: &str, notes: &mut Vec<String>) -> Result<(), OutputSetError> {
        let (staging_prefix, old_prefix) = (format!(".{name}.staging-"), format!(".{name}.old-"));
        let mut olds = Vec::new();
        for e in std::fs::read_dir(parent).map_err(io("cannot list", parent))?.flatten() {
            let file = e.file_name().to_string_lossy().into_owned();
            let p = e.path();
            if file.starts_with(&staging_prefix) {
                std::fs::remove_dir_all(&p).map_err(io("cannot remove the stale staging folder", &p))?;
                notes.push(format!("removed the unfinished new set of {} left by a killed run", self.out.display()));
            } else if file.starts_with(&old_prefix) {
                olds.push(p);
            }
        }
        olds.sort();
        for p in olds {
            if self.out.exists() {
                std::fs::remove_dir_all(&p).map_err(io("cannot remove the stale old set", &p))?;
                notes.push(format!("removed a previous set of {} left aside by a killed run", self.out.display()));
            } else {
                std::fs::rename(&p, &self.out).map_err(io("cannot restore the old set", &p))?;
                notes.push(format!(
                    "restored {}: its previous set, left aside by a run killed while publishing",
                    self.out.display()
                ));
            }
        }
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.published {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn publish_replaces_the_whole_folder_and_failure_keeps_the_old_one() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("events");
        let (set, notes) = OutputSet::begin(&out, "extract").unwrap();
        assert!(notes.is_empty());
        std::fs::write(set.staging().join("a.csv"), "old").unwrap();
        set.publish("x").unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old");
        // A failed second run (dropped before publishing) leaves the old set and no staging folder.
        let (set, _) = OutputSet::begin(&out, "extract").unwrap();
        std::fs::write(set.staging().join("b.csv"), "new").unwrap();
        drop(set);
        assert!(out.join("a.csv").exists() && !out.join("b.csv").exists());
        let left: Vec<_> = std::fs::read_dir(d.path()).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(left.len(), 1, "{left:?}");
        // A third run publishes a set without the old file.
        let (set, _) = OutputSet::begin(&out, "extract").unwrap();
        std::fs::write(set.staging().join("b.csv"), "new").unwrap();
        set.publish("x").unwrap();
        assert!(!out.join("a.csv").exists() && out.join("b.csv").exists());
    }

    #[test]
    fn a_live_lock_refuses_and_a_dead_writers_leftovers_are_cleaned_or_restored() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("events");
        // pid 1 runs (init): a live writer.
        std::fs::write(d.path().join(".events.lock"), "1\n").unwrap();
        let e = OutputSet::begin(&out, "extract").unwrap_err();
        assert!(e.to_string().contains("pid 1") && e.to_string().contains(".events.lock"), "{e}");
        // A dead writer (pid beyond pid_max) killed between the renames: lock, staging and old set left, no out.
        std::fs::write(d.path().join(".events.lock"), "4194305\n").unwrap();
        std::fs::create_dir(d.path().join(".events.staging-4194305")).unwrap();
        let old = d.path().join(".events.old-4194305");
        std::fs::create_dir(&old).unwrap();
        std::fs::write(old.join("a.csv"), "old").unwrap();
        let (set, notes) = OutputSet::begin(&out, "extract").unwrap();
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old", "the old set is restored");
        drop(set);
        assert!(!d.path().join(".events.lock").exists());
    }
}
