//! The event set's errors: [`TablesError`] for its files ([`super::tables`], [`super::series_file`]; names the
//! file and what is wrong with it) and [`EventSetError`] for a set that cannot be read or resolved.

use super::shard::ShardError;
use std::path::{Path, PathBuf};

/// A problem writing or reading event tables; names the file.
#[derive(Debug, thiserror::Error)]
pub enum TablesError {
    /// Filesystem.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Content.
    #[error("{path}: {message}")]
    Format {
        /// File.
        path: PathBuf,
        /// What is wrong (column, row, value).
        message: String,
    },
}

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> TablesError + '_ {
    move |source| TablesError::Io { path: path.to_path_buf(), source }
}

pub(crate) fn fmt_err(path: &Path, message: impl std::fmt::Display) -> TablesError {
    TablesError::Format { path: path.to_path_buf(), message: message.to_string() }
}

/// Why an event set could not be read or resolved.
#[derive(Debug, thiserror::Error)]
pub enum EventSetError {
    /// A trip record with neither a trip id nor a reason to skip (a damaged manifest).
    #[error("trip {0}: the record has neither a trip id nor a reason to skip")]
    Record(String),
    /// `--strict`: the first problem in path order.
    #[error("--strict: {0}")]
    Strict(String),
    /// A manifest, or the set of shards, is not what a complete extraction leaves.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A folder whose tables no longer match its manifest.
    #[error(
        "{dir}: the tables do not match its {manifest} (changed, or the extract did not finish); rerun \
         `ndrisk extract --shard {shard}` into it"
    )]
    Changed { dir: String, manifest: &'static str, shard: String },
    /// An `onsets.csv` row that does not parse, where no row may be lost (`merge`).
    #[error("{0}")]
    BadRow(String),
    /// The tables of a folder could not be read.
    #[error("cannot read event tables in {dir}")]
    Read { dir: String, source: TablesError },
    /// Several folders that are not the shards of one extraction.
    #[error("these folders are not one set of extract shards")]
    NotOneSet(#[source] Box<EventSetError>),
    /// No folder was given.
    #[error("no event folder given")]
    NoFolder,
}

/// A request of the event set's stages ([`super::MergeRequest`]) that cannot be carried out as asked: how the
/// command was called, not the data (the CLI exits 2, `crate::cli::exit`).
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// The output folder is one of the folders to merge (publishing replaces it as a whole).
    #[error("--out {out} is one of the shard folders ({shard})")]
    OutIsShard {
        /// `--out`.
        out: String,
        /// The shard folder it is.
        shard: String,
    },
}
