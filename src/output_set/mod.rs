//! Whole output sets (docs/reliability.md, "Output sets"): what a stage writes is published whole, so a reader
//! sees the complete old set or the complete new set, never files of two runs side by side, and a second writer
//! of the same output is refused.
//!
//! - [`OutputSet`] (`folder.rs`): a `--out DIR` folder, staged beside it and published by renaming folders
//!   (`extract`, `merge`, `roc`, `replay`, `simulate`, `run`).
//! - [`FileSet`] (`files.rs`): a few files that may sit in a shared folder or in different folders
//!   (`calibrate --out FILE.toml --report FILE.json`), each staged beside its final name and published by a commit
//!   journal that the next writer, or a reader ([`settle`]), rolls forward.
//! - [`begin_out`] (`begin.rs`): how every stage starts its `--out` (inputs refused, earlier sets replaced,
//!   anything else refused unless `--replace`), saying what it did as notes for the command to print.
//! - `lock.rs`: the lock file beside each output that refuses a second writer (a dead writer's lock is taken
//!   over).

mod begin;
mod files;
mod folder;
mod lock;

pub use begin::{begin_out, begin_out_as, link_previous_set, link_tree, refuse_unless_replace};
pub use files::{FileSet, settle};
pub use folder::{OutputSet, Prior};

use std::path::{Path, PathBuf};

/// Why an output set could not be started, published or settled.
#[derive(Debug, thiserror::Error)]
pub enum OutputSetError {
    /// Another process holds the lock.
    #[error("another ndrisk (pid {pid}) is writing {out}: lock file {lock}; wait for it or remove the lock if it died")]
    Locked {
        /// The output folder or file.
        out: String,
        /// The lock file.
        lock: String,
        /// The writer's pid.
        pid: u32,
    },
    /// The output path has no file or folder name.
    #[error("--out {0} must name a folder or file (not `.`, `..` or a root)")]
    NoName(String),
    /// The output folder is or holds one of the command's inputs.
    #[error("--out {out} holds the input {input} (the output folder is replaced as a whole); choose another --out")]
    HoldsInput {
        /// The output folder.
        out: String,
        /// The input inside it.
        input: String,
    },
    /// The output folder is inside one of the command's inputs (it would be read as input by the next run).
    #[error(
        "--out {out} is inside the input {input} (it would be read as part of it next time); choose an --out outside it"
    )]
    InsideInput {
        /// The output folder.
        out: String,
        /// The input holding it.
        input: String,
    },
    /// The output folder holds files that no ndrisk command of this kind wrote.
    #[error(
        "--out {out} {found}; it is not replaced (that would delete them): choose another --out, or pass \
         --replace to replace it as a whole"
    )]
    NotOurs {
        /// The output folder.
        out: String,
        /// What is there, e.g. `is not empty and not an ndrisk output set (3 entries: a, b, c)`.
        found: String,
    },
    /// A commit journal cannot be read.
    #[error("commit journal {path} is damaged ({why}); the files it lists are left as they are, remove it by hand")]
    Journal {
        /// The journal.
        path: String,
        /// What is wrong with it.
        why: String,
    },
    /// A file operation failed.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was attempted.
        what: &'static str,
        /// The path.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> OutputSetError + 'a {
    move |source| OutputSetError::Io { what, path: path.display().to_string(), source }
}

/// The parent folder (`.` for a bare name) and the file name of `out`, which must have one.
fn split(out: &Path) -> Result<(PathBuf, String), OutputSetError> {
    let name = out
        .file_name()
        .filter(|n| !n.is_empty() && *n != "." && *n != "..")
        .ok_or_else(|| OutputSetError::NoName(out.display().to_string()))?
        .to_string_lossy()
        .into_owned();
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name))
}

/// The marker file inside every published output folder: it names the command that wrote the set, so a later
/// run replaces only a set of its own kind ([`Marker`]).
pub const MARKER: &str = ".ndrisk-set";

/// File name of the full warning list beside a folder output (written by the CLI after the set is published; a
/// set's own entry).
pub const WARNINGS_CSV: &str = "warnings.csv";

/// What [`MARKER`] holds: the command that wrote the set and a one-line description of it (printed when it is
/// replaced: `replaced DIR (previous contents: 87 trips from …)`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// The command, e.g. `extract`.
    pub command: String,
    /// What the set holds.
    pub what: String,
    /// The set's own entries (top-level names, the marker aside) as published; any other entry found in the folder
    /// later (a calibration or ROC a user put there) is not the command's to delete, so the folder is then
    /// refused unless `--replace`. Missing in markers of older versions (then nothing is checked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<String>,
}

impl Marker {
    /// The marker of `dir`, when it has a readable one.
    pub fn read(dir: &Path) -> Option<Marker> {
        let text = std::fs::read_to_string(dir.join(MARKER)).ok()?;
        toml::from_str(&text).ok()
    }

    /// The file's text: a comment saying what it is, then the two keys.
    pub fn to_text(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!(
            "# ndrisk output set: replaced only by `ndrisk {}` (or with --replace); docs/reliability.md \
             \"Output sets\"\n{body}",
            self.command
        )
    }
}

/// Syncs a folder so the renames in it survive a crash of the machine (best effort: not every platform can open
/// a folder for syncing).
fn sync_dir(dir: &Path) {
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

/// `p` with its longest existing ancestor canonicalized and the rest appended (for a path that does not exist
/// yet); `None` when no ancestor can be canonicalized.
pub fn canonical_lenient(p: &Path) -> Option<PathBuf> {
    let abs = if p.is_absolute() { p.to_path_buf() } else { std::env::current_dir().ok()?.join(p) };
    let mut rest = Vec::new();
    let mut cur = abs.as_path();
    loop {
        if let Ok(c) = std::fs::canonicalize(cur) {
            return Some(rest.iter().rev().fold(c, |acc: PathBuf, n| acc.join(n)));
        }
        rest.push(cur.file_name()?.to_os_string());
        cur = cur.parent()?;
    }
}

/// Refuses an `--out` folder that is, or holds, one of the command's inputs: publishing replaces the folder as a
/// whole, so the input would be lost; and one inside a folder input ([`OutputSetError::InsideInput`]). The message
/// names both.
pub fn check_out_holds_no_input(out: &Path, inputs: &[&Path]) -> Result<(), OutputSetError> {
    // Nothing is written inside an input either: a folder input holding `out` would read it next time.
    if let Some(o) = canonical_lenient(out) {
        for i in inputs {
            if let Ok(c) = std::fs::canonicalize(i)
                && c.is_dir()
                && o.starts_with(&c)
                && o != c
            {
                return Err(OutputSetError::InsideInput {
                    out: out.display().to_string(),
                    input: i.display().to_string(),
                });
            }
        }
    }
    let Ok(o) = std::fs::canonicalize(out) else { return Ok(()) };
    for i in inputs {
        if let Ok(c) = std::fs::canonicalize(i)
            && c.starts_with(&o)
        {
            return Err(OutputSetError::HoldsInput { out: out.display().to_string(), input: i.display().to_string() });
        }
    }
    Ok(())
}
