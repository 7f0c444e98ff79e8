//! A file output set: a few files published together that may sit in a shared folder (beside other files) or
//! in different folders, so no folder can be renamed (`calibrate --out FILE.toml --report FILE.json`).
//!
//! For the files `F0` (the primary, e.g. the TOML) … `Fn`, each in its own folder, the writer uses:
//!
//! - `.NAME.lock` beside every `Fi` (as for folders, [`super::lock`]): a second writer of any of the files is
//!   refused;
//! - `.NAME.staging-<pid>` beside every `Fi`: the new file, written and synced completely before the commit;
//! - `.NAME0.commit` beside `F0`: the commit journal (JSON, `format` and the list of `[staged, final]` absolute
//!   paths), written to `.NAME0.commit-<pid>.tmp`, synced and renamed into place. Its existence is the commit
//!   point: every staged file it lists is complete.
//!
//! [`FileSet::commit`] writes the journal, renames each staged file onto its final name, and removes the journal.
//! Killed before the journal exists, the old files are all in place (the next writer removes the staging files);
//! killed after, the journal and staged files complete the new set, and the next writer of `F0` or a reader of
//! `F0` ([`settle`]) rolls it forward — a rename whose staged file is gone was done already. So after any kill
//! the files are the complete old set, the complete new set, or a journal that rolls forward to the new set.

use super::lock::{Lock, lock_path};
use super::{OutputSetError, io, split, sync_dir};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const JOURNAL_FORMAT: &str = "ndrisk-commit-1";

/// The commit journal.
#[derive(Debug, Serialize, Deserialize)]
struct Journal {
    format: String,
    /// `[staged, final]`, absolute paths.
    renames: Vec<[PathBuf; 2]>,
}

/// A staged set of files; dropping it without [`FileSet::commit`] removes the staged files and releases the
/// locks (the old files stay).
#[derive(Debug)]
pub struct FileSet {
    /// `(staged, final)`, absolute.
    files: Vec<(PathBuf, PathBuf)>,
    journal: PathBuf,
    committed: bool,
    /// Released after the staged files are removed.
    _locks: Vec<Lock>,
}

/// `path` with its folder made absolute (and links in the folder resolved), creating the folder.
fn absolute(path: &Path) -> Result<(PathBuf, String), OutputSetError> {
    let (parent, name) = split(path)?;
    std::fs::create_dir_all(&parent).map_err(io("cannot create", &parent))?;
    let parent = std::fs::canonicalize(&parent).map_err(io("cannot resolve", &parent))?;
    if parent.join(&name).is_dir() {
        return Err(io("cannot write the file", path)(std::io::Error::other("it is a folder")));
    }
    Ok((parent.join(&name), name))
}

fn journal_path(primary_abs: &Path, name: &str) -> PathBuf {
    crate::atomic::parent_dir(primary_abs).join(format!(".{name}.commit"))
}

impl FileSet {
    /// Take the locks of `finals` (the first is the primary, beside which the journal goes), roll forward a
    /// killed writer's commit, remove staging files killed writers left, and return the set with notes on what
    /// was cleaned up.
    pub fn begin(finals: &[&Path]) -> Result<(Self, Vec<String>), OutputSetError> {
        let pid = std::process::id();
        let mut notes = Vec::new();
        let mut abs = Vec::with_capacity(finals.len());
        for f in finals {
            abs.push(absolute(f)?);
        }
        let Some((primary, primary_name)) = abs.first() else {
            return Err(OutputSetError::NoName(String::new()));
        };
        let journal = journal_path(primary, primary_name);
        let mut locks = Vec::with_capacity(abs.len());
        for ((f, name), shown) in abs.iter().zip(finals) {
            locks.push(Lock::take(lock_path(crate::atomic::parent_dir(f), name), shown, &mut notes)?);
        }
        roll_forward(&journal, &mut notes)?;
        let mut files = Vec::with_capacity(abs.len());
        for (f, name) in &abs {
            let dir = crate::atomic::parent_dir(f);
            remove_stale(dir, &[format!(".{name}.staging-"), format!(".{name}.commit-")], f, &mut notes)?;
            files.push((dir.join(format!(".{name}.staging-{pid}")), f.clone()));
        }
        Ok((Self { files, journal, committed: false, _locks: locks }, notes))
    }

    /// Writes file `i` (in the order given to [`FileSet::begin`]) completely into its staging file.
    pub fn write(&self, i: usize, bytes: &[u8]) -> Result<(), OutputSetError> {
        use std::io::Write;
        let Some((staged, _)) = self.files.get(i) else {
            return Err(io("no such file in the set", Path::new(""))(std::io::Error::other(format!("index {i}"))));
        };
        let mut f = std::fs::File::create(staged).map_err(io("cannot create", staged))?;
        f.write_all(bytes).map_err(io("cannot write", staged))?;
        f.sync_all().map_err(io("cannot sync", staged))
    }

    /// Publishes every file: journal, renames, journal removed. Every file must have been written.
    pub fn commit(mut self) -> Result<(), OutputSetError> {
        for (staged, _) in &self.files {
            if !staged.is_file() {
                return Err(io("not written before the commit:", staged)(std::io::ErrorKind::NotFound.into()));
            }
            // The staged files' names must be durable before the journal that points at them.
            sync_dir(crate::atomic::parent_dir(staged));
        }
        let j = Journal {
            format: JOURNAL_FORMAT.into(),
            renames: self.files.iter().map(|(s, f)| [s.clone(), f.clone()]).collect(),
        };
        let text = serde_json::to_string_pretty(&j)
            .map_err(|e| OutputSetError::Journal { path: self.journal.display().to_string(), why: e.to_string() })?;
        let tmp = self.journal.with_file_name(format!(
            "{}-{}.tmp",
            self.journal.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            std::process::id()
        ));
        {
            use std::io::Write;
            let mut f = std::fs::File::create(&tmp).map_err(io("cannot create", &tmp))?;
            f.write_all(text.as_bytes()).map_err(io("cannot write", &tmp))?;
            f.sync_all().map_err(io("cannot sync", &tmp))?;
        }
        std::fs::rename(&tmp, &self.journal).map_err(io("cannot write the commit journal", &self.journal))?;
        sync_dir(crate::atomic::parent_dir(&self.journal));
        // From here on the new set is committed: a failure leaves the journal for the next writer or reader.
        self.committed = true;
        apply(&j, &self.journal)
    }
}

impl Drop for FileSet {
    fn drop(&mut self) {
        if !self.committed {
            for (staged, _) in &self.files {
                let _ = std::fs::remove_file(staged);
            }
        }
    }
}

/// Does the renames of a journal (those whose staged file is gone were done), syncs the folders and removes the
/// journal.
fn apply(j: &Journal, journal: &Path) -> Result<(), OutputSetError> {
    for [staged, fin] in &j.renames {
        match std::fs::rename(staged, fin) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && !staged.exists() => {}
            Err(e) => return Err(io("cannot publish", fin)(e)),
        }
        sync_dir(crate::atomic::parent_dir(fin));
    }
    std::fs::remove_file(journal).map_err(io("cannot remove the commit journal", journal))?;
    sync_dir(crate::atomic::parent_dir(journal));
    Ok(())
}

/// Completes the commit of a killed writer when `journal` exists (the caller holds the lock of its primary).
fn roll_forward(journal: &Path, notes: &mut Vec<String>) -> Result<(), OutputSetError> {
    let text = match std::fs::read_to_string(journal) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io("cannot read the commit journal", journal)(e)),
    };
    let damaged = |why: String| OutputSetError::Journal { path: journal.display().to_string(), why };
    let j: Journal = serde_json::from_str(&text).map_err(|e| damaged(e.to_string()))?;
    if j.format != JOURNAL_FORMAT {
        return Err(damaged(format!("format `{}`, expected `{JOURNAL_FORMAT}`", j.format)));
    }
    if j.renames.iter().any(|[s, f]| !s.is_absolute() || !f.is_absolute()) {
        return Err(damaged("a path is not absolute".into()));
    }
    apply(&j, journal)?;
    let names: Vec<String> = j.renames.iter().map(|[_, f]| f.display().to_string()).collect();
    notes.push(format!(
        "completed the publication of {} (a run was killed while publishing; journal {})",
        names.join(" and "),
        journal.display()
    ));
    Ok(())
}

/// Removes the files in `dir` whose names start with one of `prefixes` (left by killed writers of `file`); the
/// note names `file`, not the staging name (no message names a staging path).
fn remove_stale(dir: &Path, prefixes: &[String], file: &Path, notes: &mut Vec<String>) -> Result<(), OutputSetError> {
    for e in std::fs::read_dir(dir).map_err(io("cannot list", dir))?.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if prefixes.iter().any(|p| name.starts_with(p.as_str())) {
            let p = e.path();
            std::fs::remove_file(&p).map_err(io("cannot remove the stale staging file", &p))?;
            notes.push(format!("removed an unfinished copy of {} left by a killed run", file.display()));
        }
    }
    Ok(())
}

/// For a reader of the primary file `path` of a file set: when a commit journal lies beside it, completes the
/// commit before the file is read, so the reader gets the whole new set. A live writer committing right now is
/// waited for (up to 10 s); a dead writer's lock is taken over. Returns notes on what was done.
pub fn settle(path: &Path) -> Result<Vec<String>, OutputSetError> {
    let Ok((primary, name)) = split(path) else { return Ok(Vec::new()) };
    let journal = journal_path(&primary.join(&name), &name);
    let mut notes = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while journal.exists() {
        match Lock::take(lock_path(&primary, &name), path, &mut notes) {
            Ok(_lock) => {
                roll_forward(&journal, &mut notes)?;
                break;
            }
            Err(e @ OutputSetError::Locked { .. }) if std::time::Instant::now() >= deadline => return Err(e),
            Err(OutputSetError::Locked { .. }) => std::thread::sleep(std::time::Duration::from_millis(20)),
            Err(e) => return Err(e),
        }
    }
    Ok(notes)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn commit_replaces_both_files_in_two_folders_and_a_dropped_set_leaves_the_old_ones() {
        let d = tempfile::tempdir().unwrap();
        let (toml, report) = (d.path().join("a/cal.toml"), d.path().join("b/cal.json"));
        std::fs::create_dir_all(d.path().join("a")).unwrap();
        std::fs::write(d.path().join("a/other.txt"), "keep").unwrap();
        let (set, notes) = FileSet::begin(&[&toml, &report]).unwrap();
        assert!(notes.is_empty(), "{notes:?}");
        assert!(d.path().join("a/.cal.toml.lock").exists() && d.path().join("b/.cal.json.lock").exists());
        set.write(0, b"t1").unwrap();
        set.write(1, b"r1").unwrap();
        set.commit().unwrap();
        assert_eq!(std::fs::read(&toml).unwrap(), b"t1");
        assert_eq!(std::fs::read(&report).unwrap(), b"r1");
        assert_eq!(names(&d.path().join("a")), ["cal.toml", "other.txt"]);
        assert_eq!(names(&d.path().join("b")), ["cal.json"]);
        // A run that fails before its commit leaves the old pair and nothing else.
        let (set, _) = FileSet::begin(&[&toml, &report]).unwrap();
        set.write(0, b"t2").unwrap();
        drop(set);
        assert_eq!(std::fs::read(&toml).unwrap(), b"t1");
        assert_eq!(names(&d.path().join("a")), ["cal.toml", "other.txt"]);
        // Committing with a file not written is refused and leaves the old pair.
        let (set, _) = FileSet::begin(&[&toml, &report]).unwrap();
        set.write(0, b"t3").unwrap();
        assert!(set.commit().unwrap_err().to_string().contains("not written"));
        assert_eq!(std::fs::read(&report).unwrap(), b"r1");
    }

    /// A writer killed after its journal and one of the two renames: the files are a mixture until someone
    /// rolls the journal forward.
    fn killed_between_renames(d: &Path) -> (PathBuf, PathBuf) {
        let (toml, report) = (d.join("cal.toml"), d.join("cal.report.json"));
        std::fs::write(&toml, "old toml").unwrap();
        std::fs::write(&report, "old report").unwrap();
        let dead = 4_194_305; // beyond pid_max: not running
        let staged_report = d.join(format!(".cal.report.json.staging-{dead}"));
        std::fs::write(&staged_report, "new report").unwrap();
        std::fs::write(&toml, "new toml").unwrap(); // the first rename was done
        let j = Journal {
            format: JOURNAL_FORMAT.into(),
            renames: vec![[d.join(format!(".cal.toml.staging-{dead}")), toml.clone()], [staged_report, report.clone()]],
        };
        std::fs::write(d.join(".cal.toml.commit"), serde_json::to_string(&j).unwrap()).unwrap();
        std::fs::write(d.join(".cal.toml.lock"), format!("{dead}\n")).unwrap();
        std::fs::write(d.join(".cal.toml.staging-77"), "a staged file without journal").unwrap();
        (toml, report)
    }

    #[test]
    fn a_reader_rolls_a_dead_writers_commit_forward() {
        let d = tempfile::tempdir().unwrap();
        let d = std::fs::canonicalize(d.path()).unwrap();
        let (toml, report) = killed_between_renames(&d);
        let notes = settle(&toml).unwrap();
        assert!(notes.iter().any(|n| n.contains("completed the publication")), "{notes:?}");
        assert_eq!(std::fs::read_to_string(&toml).unwrap(), "new toml");
        assert_eq!(std::fs::read_to_string(&report).unwrap(), "new report");
        // The reader leaves the staging file without journal to the next writer; the lock is gone.
        assert_eq!(names(&d), [".cal.toml.staging-77", "cal.report.json", "cal.toml"]);
        assert!(settle(&toml).unwrap().is_empty(), "nothing to do twice");
    }

    #[test]
    fn the_next_writer_rolls_forward_cleans_up_and_a_live_writer_refuses() {
        let d = tempfile::tempdir().unwrap();
        let d = std::fs::canonicalize(d.path()).unwrap();
        let (toml, report) = killed_between_renames(&d);
        let (set, notes) = FileSet::begin(&[&toml, &report]).unwrap();
        assert_eq!(notes.len(), 3, "stale lock, roll forward, staging file: {notes:?}");
        assert_eq!(std::fs::read_to_string(&report).unwrap(), "new report");
        drop(set);
        assert_eq!(names(&d), ["cal.report.json", "cal.toml"]);
        // A live writer (pid 1) of either file refuses a second one, and nothing is touched.
        std::fs::write(d.join(".cal.report.json.lock"), "1\n").unwrap();
        let e = FileSet::begin(&[&toml, &report]).unwrap_err();
        assert!(e.to_string().contains("another ndrisk") && e.to_string().contains(".cal.report.json.lock"), "{e}");
        assert_eq!(names(&d), [".cal.report.json.lock", "cal.report.json", "cal.toml"]);
        std::fs::remove_file(d.join(".cal.report.json.lock")).unwrap();
        // A damaged journal is an error naming it, and nothing is renamed.
        std::fs::write(d.join(".cal.toml.commit"), "{").unwrap();
        let e = settle(&toml).unwrap_err();
        assert!(e.to_string().contains(".cal.toml.commit") && e.to_string().contains("damaged"), "{e}");
    }
}
