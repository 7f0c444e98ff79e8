//! One file per subcommand; each exposes `Args` (clap) and `run(ctx, args) -> Result<Outcome>`.
//! Commands wire library stages to files; the science lives in the library modules.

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
use crate::error::UsageError;
use crate::ingest::{EGO_CSV, IngestLimits, Mapping, TripSource, discover::discover};
use crate::output_set::{OutputSetError, Prior};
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

/// Starts the output set of `--out DIR` written by `command` ([`crate::output_set::OutputSet`]): refuses a DIR
/// that is or holds one of `inputs` (usage error: publishing replaces DIR as a whole), takes the lock, cleans up
/// what killed writers left (each a `note:` line) and gives the staging folder to write into. A DIR holding an
/// earlier set of `command` is replaced (saying so); anything else non-empty is refused unless `replace`
/// ([`refuse_unless_replace`]).
pub(crate) fn begin_out(
    out: &Path,
    inputs: &[&Path],
    command: &str,
    replace: bool,
) -> anyhow::Result<crate::output_set::OutputSet> {
    let set = begin_out_as(out, inputs, command)?;
    match set.prior().clone() {
        Prior::Empty => {}
        Prior::Own(m) => tell!("replacing {}: {}", out.display(), m.what),
        Prior::Other(found) => refuse_unless_replace(out, &found, replace)?,
    }
    Ok(set)
}

/// [`begin_out`] without deciding about what DIR holds ([`crate::output_set::OutputSet::prior`]; `import`
/// decides itself, for `--append`).
pub(crate) fn begin_out_as(
    out: &Path,
    inputs: &[&Path],
    command: &str,
) -> anyhow::Result<crate::output_set::OutputSet> {
    crate::output_set::check_out_holds_no_input(out, inputs).map_err(|e| UsageError(e.to_string()))?;
    let (set, notes) = crate::output_set::OutputSet::begin(out, command)
        .with_context(|| format!("cannot write into {}", out.display()))?;
    for n in notes {
        tell!("note: {n}");
    }
    Ok(set)
}

/// A usage error naming `out` and what it holds (`found`), unless `replace`: then one line says it is replaced.
pub(crate) fn refuse_unless_replace(out: &Path, found: &str, replace: bool) -> anyhow::Result<()> {
    if replace {
        tell!("replacing {} (--replace): it {found}", out.display());
        return Ok(());
    }
    let e = OutputSetError::NotOurs { out: out.display().to_string(), found: found.to_string() };
    Err(UsageError(e.to_string()).into())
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
                tell!("replacing {} (--replace): it is not {what}", path.display());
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

/// The `--mapping` file (when given), the trips under `logs` it lets us find (its `[ego] file` marks CSV trip
/// folders) and one line per thing the search passed over (links to what was already found, folders too deep);
/// no trip at all is an error saying what a trip is. Shared by `validate` and `extract`.
pub(crate) fn mapping_and_trips(
    logs: &Path,
    mapping: Option<&Path>,
    limits: &IngestLimits,
) -> anyhow::Result<(Option<Mapping>, Vec<TripSource>, Vec<String>)> {
    let mapping = match mapping {
        Some(p) => Some(Mapping::load(p).with_context(|| format!("cannot use mapping {}", p.display()))?),
        None => None,
    };
    let ego_file = mapping.as_ref().and_then(|m| m.ego.file.as_deref()).unwrap_or(EGO_CSV);
    let found =
        discover(logs, ego_file, limits).with_context(|| format!("cannot search {} for trips", logs.display()))?;
    let (sources, skipped) = (found.trips, found.skipped);
    if sources.is_empty() {
        // What the search passed over (folders deeper than max_folder_depth, links) may be where the trips are.
        let mut msg =
            format!("no trips under {} (a trip is a folder with {ego_file} or an .mcap file)", logs.display());
        for line in skipped.iter().take(5) {
            msg.push_str(&format!("\n  {line}"));
        }
        if skipped.len() > 5 {
            msg.push_str(&format!("\n  … and {} more", skipped.len() - 5));
        }
        anyhow::bail!(msg);
    }
    Ok((mapping, sources, skipped))
}
