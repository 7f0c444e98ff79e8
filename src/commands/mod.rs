//! One file per subcommand; each exposes `Args` (clap) and `run(ctx, args) -> Result<Outcome>`.
//! Commands wire library stages to files; the science lives in the library modules.

pub mod alarms;
pub mod args;
pub mod calibrate;
pub mod event_set;
pub mod extract;
pub mod import;
pub mod merge;
pub mod replay;
pub mod roc;
pub mod run;
pub mod simulate;
pub mod synth;
pub mod validate;

use crate::config::PipelineConfig;
use crate::progress::tell;
use anyhow::Context;
use std::path::Path;

/// What every command receives besides its own arguments.
#[derive(Debug, Clone)]
pub struct Ctx {
    /// Worker threads.
    pub jobs: usize,
    /// Verbosity.
    pub verbose: u8,
    /// Stop at the first problem.
    pub strict: bool,
    /// Pipeline settings.
    pub config: PipelineConfig,
}

/// An error in how a command was called that only the command itself can see (exit 2): two flags that
/// contradict each other, a value clap cannot check, an `--out` file that is not the command's own. The library
/// stages never raise it: each returns its own typed error, and `crate::cli::exit` classifies them.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

impl Ctx {
    /// A context with defaults, for tests and library callers.
    pub fn default_with_jobs(jobs: usize) -> Self {
        Self { jobs, verbose: 0, strict: false, config: PipelineConfig::default() }
    }
}

/// Writes `bytes` to `path` atomically ([`crate::atomic::write_file`]); the error names the file. The one
/// file writer of the commands.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::atomic::write_file(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// [`crate::output_set::begin_out`], its notes printed.
pub(crate) fn begin_out(
    out: &Path,
    inputs: &[&Path],
    command: &str,
    replace: bool,
) -> anyhow::Result<crate::output_set::OutputSet> {
    let mut notes = Vec::new();
    let r = crate::output_set::begin_out(out, inputs, command, replace, &mut notes);
    print_notes(&notes);
    r
}

/// [`crate::output_set::begin_out_as`], its notes printed.
pub(crate) fn begin_out_as(
    out: &Path,
    inputs: &[&Path],
    command: &str,
) -> anyhow::Result<crate::output_set::OutputSet> {
    let mut notes = Vec::new();
    let r = crate::output_set::begin_out_as(out, inputs, command, &mut notes);
    print_notes(&notes);
    r
}

/// [`crate::output_set::refuse_unless_replace`], its note printed.
pub(crate) fn refuse_unless_replace(out: &Path, found: &str, replace: bool) -> anyhow::Result<()> {
    let mut notes = Vec::new();
    let r = crate::output_set::refuse_unless_replace(out, found, replace, &mut notes);
    print_notes(&notes);
    r
}

/// One line each on stderr (unless `-q`).
pub(crate) fn print_notes(notes: &[String]) {
    for n in notes {
        tell!("{n}");
    }
}

/// A file of a file output: its path, whether given bytes are what the command writes, and what that is called.
pub(crate) type OwnFile<'a> = (&'a Path, fn(&[u8]) -> bool, &'a str);

/// Refuses to overwrite a file of a file output (`calibrate --out FILE`, `roc`'s pair) that exists and is not
/// what the command writes (`ours` looks at its bytes), unless `replace`. Other files beside it are never
/// touched.
pub(crate) fn check_own_files(files: &[OwnFile<'_>], replace: bool) -> anyhow::Result<()> {
    for (path, ours, what) in files {
        let meta = match std::fs::symlink_metadata(path) {
            Ok(m) => m,
            Err(_) => continue,
        };
        if meta.is_dir() {
            return Err(UsageError(format!("{} is a folder, not a file", path.display())).into());
        }
        let bytes = std::fs::read(path).unwrap_or_default();
        if !ours(&bytes) {
            if replace {
                tell!("--replace: {} will be overwritten (it is not {what})", path.display());
            } else {
                return Err(UsageError(format!(
                    "{} exists and is not {what}; it is not overwritten: choose another path, or pass --replace",
                    path.display()
                ))
                .into());
            }
        }
    }
    Ok(())
}

/// Completes a killed `calibrate`'s publication of the calibration file `path` before it is read
/// ([`crate::output_set::settle`]), so a reader gets the whole new pair; prints a `note:` line when it did.
pub(crate) fn settle_calibration(path: &Path) -> anyhow::Result<()> {
    let notes =
        crate::output_set::settle(path).with_context(|| format!("cannot read calibration {}", path.display()))?;
    for n in notes {
        tell!("note: {n}");
    }
    Ok(())
}
