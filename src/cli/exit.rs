//! The exit codes: one table ([`EXIT_CODES`]; README.md "Exit codes" and docs/reliability.md "Exit codes" are
//! checked against it by a test below) and the one place that decides the code of a command's result
//! ([`outcome_kind`], [`error_kind`]).
//!
//! An error is classified by walking its chain (`anyhow` contexts and `source()`s) for the typed errors that mean
//! "how the command was called" ([`is_usage`]): clap's, [`ConfigError`], [`OutputSetError::HoldsInput`],
//! [`OutputSetError::InsideInput`] and [`OutputSetError::NotOurs`], the request errors of the library stages (`event_set::RequestError`,
//! `replay::RequestError`, `report::run::RequestError`) and the commands' own [`UsageError`]. Anything else is a
//! failure: unreadable input, an input that holds nothing usable, a stage that read too little, a result the data
//! cannot support (`calibrate`'s `CalibrateError`, `roc`'s `RocError`), a failed stage of `run`.

use crate::commands::UsageError;
use crate::config::ConfigError;
use crate::output_set::OutputSetError;
use crate::warnings::{Failure, Outcome, Warning};

/// How a command ended, as the exit-code table names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Finished, every input used.
    Finished,
    /// Failed.
    Failed,
    /// How the command was called.
    Usage,
    /// Finished, with warnings.
    FinishedWithWarnings,
}

/// One row of the table: the kind, its code and what it means (as README.md and docs/reliability.md say it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExitRow {
    /// The kind.
    pub kind: ExitKind,
    /// The process exit code.
    pub code: u8,
    /// The meaning, as the documentation's tables write it (Markdown).
    pub meaning: &'static str,
}

/// The exit codes of every command (README.md "Exit codes", docs/reliability.md "Exit codes": the same rows).
///
/// Decisions, the same for every command: an input path that exists but holds nothing usable (no trip under
/// LOGS, no file of the dataset under `import`'s INPUT) is 1, not 2 — the path was typed right, the data is not
/// there; a result the data cannot support ("not estimable") is 1, not 3, because a script that takes 3 as a
/// finished stage (`scripts/slurm/pipeline.sbatch`'s `afterok` chain and its `nd` wrapper) would otherwise run
/// `roc` and `replay` on a calibration that was not written (or on an older one left in its place).
pub const EXIT_CODES: [ExitRow; 4] = [
    ExitRow { kind: ExitKind::Finished, code: 0, meaning: "finished, every input used" },
    ExitRow {
        kind: ExitKind::Failed,
        code: 1,
        meaning: "failed: an input that cannot be read or parsed (inside a path that exists); an input that holds \
                  nothing usable (no trip under LOGS, no file of the dataset under `import`'s INPUT); a stage that \
                  read none of its N > 0 inputs or skipped more than `[outcome] max_skipped_share` of them \
                  (default 0.5) — nothing is published, the previous outputs stay; a result the data cannot \
                  support (not estimable: `calibrate` with too few dangerous onsets, `roc` without dangerous or \
                  normal cases or with more folds than clusters) — 1 and not 3, so that a script taking 3 as \
                  done (`scripts/slurm/pipeline.sbatch`) never runs a later stage on a calibration that was not \
                  made; a stage of `run` that failed — the run folder is published with `report.html` marking it \
                  failed, and the failed stages are the last lines on stderr",
    },
    ExitRow {
        kind: ExitKind::Usage,
        code: 2,
        meaning: "usage: a bad flag or value, an input path named on the command line that does not exist, any \
                  problem with `--config` (the message names the file and `[table] key`), an `--out` that is \
                  refused (it is or holds an input, or holds files this command did not write)",
    },
    ExitRow {
        kind: ExitKind::FinishedWithWarnings,
        code: 3,
        meaning: "finished, some inputs skipped or with problems: grouped by kind on stderr, every one in \
                  `warnings.csv`",
    },
];

impl ExitKind {
    /// The code of this kind in [`EXIT_CODES`].
    pub fn code(self) -> u8 {
        EXIT_CODES.iter().find(|r| r.kind == self).map_or(1, |r| r.code)
    }
}

/// 0 or 3.
pub fn outcome_kind(o: &Outcome) -> ExitKind {
    match o {
        Outcome::Success => ExitKind::Finished,
        Outcome::Warnings(_) => ExitKind::FinishedWithWarnings,
    }
}

/// Whether one error of a chain says how the command was called (exit 2) rather than what the data holds.
pub fn is_usage(e: &(dyn std::error::Error + 'static)) -> bool {
    e.is::<clap::Error>()
        || e.is::<UsageError>()
        || e.is::<ConfigError>()
        || e.is::<crate::event_set::RequestError>()
        || e.is::<crate::replay::RequestError>()
        || e.is::<crate::report::run::RequestError>()
        || matches!(
            e.downcast_ref(),
            Some(
                OutputSetError::HoldsInput { .. } | OutputSetError::InsideInput { .. } | OutputSetError::NotOurs { .. }
            )
        )
}

/// 2 when any error of the chain [`is_usage`], else 1.
pub fn error_kind(e: &anyhow::Error) -> ExitKind {
    if e.chain().any(is_usage) { ExitKind::Usage } else { ExitKind::Failed }
}

/// Why a command did not finish, with its exit code (in the manner of cargo-nextest's `ExpectedError`).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// How the command was called (exit 2).
    #[error("{}", crate::error::chain(.0))]
    Usage(anyhow::Error),
    /// The command failed (exit 1); `warnings` were collected before it did (printed before the error).
    #[error("{}", crate::error::chain(error))]
    Failed {
        /// The error.
        error: anyhow::Error,
        /// Warnings of the work done before the failure.
        warnings: Vec<Warning>,
    },
}

impl CliError {
    /// Classifies an error a command returned ([`error_kind`]); a [`Failure`] carries its warnings.
    pub fn from_error(error: anyhow::Error) -> Self {
        if error_kind(&error) == ExitKind::Usage {
            return CliError::Usage(error);
        }
        let warnings = error.downcast_ref::<Failure>().map(|f| f.warnings.clone()).unwrap_or_default();
        CliError::Failed { error, warnings }
    }

    /// 1 or 2.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => ExitKind::Usage.code(),
            CliError::Failed { .. } => ExitKind::Failed.code(),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The rows `| code | meaning |` of the first table after the heading `heading` in `doc`.
    fn table(doc: &str, heading: &str) -> Vec<(u8, String)> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(doc);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let after = text.lines().skip_while(|l| l.trim() != heading).skip(1);
        let rows: Vec<(u8, String)> = after
            .skip_while(|l| !l.starts_with('|'))
            .take_while(|l| l.starts_with('|'))
            .filter_map(|l| {
                let cells: Vec<&str> = l.trim().trim_matches('|').splitn(2, '|').map(str::trim).collect();
                Some((cells.first()?.parse().ok()?, cells.get(1)?.to_string()))
            })
            .collect();
        assert!(!rows.is_empty(), "{doc}: no table after {heading:?}");
        rows
    }

    #[test]
    fn readme_and_reliability_tables_are_the_code_table() {
        let code: Vec<(u8, String)> = EXIT_CODES.iter().map(|r| (r.code, r.meaning.to_string())).collect();
        assert_eq!(table("README.md", "### Exit codes"), code, "README.md \"Exit codes\"");
        assert_eq!(table("docs/reliability.md", "## Exit codes"), code, "docs/reliability.md \"Exit codes\"");
    }

    #[test]
    fn usage_is_found_anywhere_in_the_chain() {
        let e = anyhow::Error::from(OutputSetError::NotOurs { out: "o".into(), found: "is not empty".into() })
            .context("cannot start o");
        assert_eq!(error_kind(&e), ExitKind::Usage);
        assert_eq!(CliError::from_error(e).exit_code(), 2);
        let e = anyhow::Error::from(OutputSetError::Locked { out: "o".into(), lock: "o.lock".into(), pid: 1 });
        assert_eq!(error_kind(&e), ExitKind::Failed);
        let e = crate::config::PipelineConfig::from_toml_str("[events]\nno_such_key = 1\n", "c.toml").unwrap_err();
        assert_eq!(error_kind(&anyhow::Error::from(e).context("x")), ExitKind::Usage);
        let e = anyhow::Error::from(crate::replay::RequestError::UnknownScenario("x".into()));
        assert_eq!(error_kind(&e), ExitKind::Usage);
        let failure = Failure { message: "roc failed".into(), warnings: vec![Warning::from("a/ego.csv: ego: w")] };
        match CliError::from_error(failure.into()) {
            CliError::Failed { warnings, .. } => assert_eq!(warnings.len(), 1),
            CliError::Usage(e) => panic!("{e}"),
        }
        let codes: Vec<u8> = [ExitKind::Finished, ExitKind::Failed, ExitKind::Usage, ExitKind::FinishedWithWarnings]
            .iter()
            .map(|k| k.code())
            .collect();
        assert_eq!(codes, [0, 1, 2, 3]);
        assert_eq!(outcome_kind(&Outcome::from_warnings(["w"])).code(), 3);
    }
}
