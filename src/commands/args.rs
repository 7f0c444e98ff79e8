//! Argument groups shared by several commands (`#[command(flatten)]`), and the value parsers that check, where
//! clap parses them, that an input path named on the command line exists (a missing one is a usage error, exit
//! 2, naming the argument and the path).

use std::path::PathBuf;

/// An input path that must exist (a file, a folder, or a link).
pub fn existing(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    if std::fs::metadata(&p).is_ok() || std::fs::symlink_metadata(&p).is_ok() {
        Ok(p)
    } else {
        Err("no such file or folder".into())
    }
}

/// A `--jobs` value: a number of worker threads, at least 1 (0 is refused rather than read as 1; leave the flag
/// out for all cores).
pub fn jobs(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("0 worker threads cannot run anything: give at least 1, or leave --jobs out for all cores".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// A `--mapping` value: a shipped preset `preset:NAME` (checked when it is loaded), or a file that must exist.
pub fn mapping(s: &str) -> Result<PathBuf, String> {
    if s.starts_with("preset:") { Ok(PathBuf::from(s)) } else { existing(s) }
}

/// `--out DIR` of a command that publishes a whole folder, and `--replace`.
#[derive(Debug, Clone, clap::Args)]
pub struct FolderOut {
    /// Output folder.
    /// Replaced as a whole only when it holds an earlier output of this command (its `.ndrisk-set` marker
    /// says so); an existing non-empty folder that does not is refused unless --replace.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out even when it is not an earlier output of this command: everything in it is deleted.
    #[arg(long)]
    pub replace: bool,
}

/// The extraction's optional inputs (`extract`, `run`).
#[derive(Debug, Clone, clap::Args)]
pub struct ExtractInputs {
    /// Manual labels `trip,event_id,label` overriding the computed ones.
    #[arg(long, value_parser = existing)]
    pub labels: Option<PathBuf>,
    /// Mapping TOML for foreign column/topic names and units (data-schema/mapping.schema.json), or a shipped
    /// preset `preset:autoware` / `preset:osi` (docs/mcap.md).
    #[arg(long, value_parser = mapping)]
    pub mapping: Option<PathBuf>,
    /// Drivers file `trip,driver` (CSV; trip = the trip id): sets or overrides each listed trip's driver
    /// (pseudonymous ids; docs/ingest.md "Drivers"). Part of the settings digest: a changed file redoes the set.
    #[arg(long, value_name = "FILE", value_parser = existing)]
    pub drivers: Option<PathBuf>,
}

/// The event sets a stage reads (`calibrate`, `roc`, `replay`).
#[derive(Debug, Clone, clap::Args)]
pub struct EventDirs {
    /// Folder written by `ndrisk extract` (events.parquet, onsets.csv, series.parquet), or the N folders of
    /// `extract --shard I/N` (combined as `ndrisk merge` combines them).
    #[arg(required = true, num_args = 1.., value_parser = existing)]
    pub events_dir: Vec<PathBuf>,
}
