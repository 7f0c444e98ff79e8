//! Outcomes and exit codes (README.md "Commands"): 0 success, 1 error, 2 usage error, 3 finished with warnings.

use std::process::ExitCode;

/// How a command finished when it did not fail.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Everything was processed.
    Success,
    /// Finished, but some inputs were skipped or had problems; each line names file, channel and row.
    Warnings(Vec<String>),
}

impl Outcome {
    /// Merge two outcomes, keeping every warning.
    pub fn merge(self, other: Outcome) -> Outcome {
        match (self, other) {
            (Outcome::Success, o) | (o, Outcome::Success) => o,
            (Outcome::Warnings(mut a), Outcome::Warnings(b)) => {
                a.extend(b);
                Outcome::Warnings(a)
            }
        }
    }
    /// `Warnings` when the list is not empty.
    pub fn from_warnings(w: Vec<String>) -> Outcome {
        if w.is_empty() { Outcome::Success } else { Outcome::Warnings(w) }
    }
}

/// Exit code for success.
pub const EXIT_SUCCESS: u8 = 0;
/// Exit code for an error.
pub const EXIT_ERROR: u8 = 1;
/// Exit code for a usage error (clap uses 2 as well).
pub const EXIT_USAGE: u8 = 2;
/// Exit code for "finished with warnings".
pub const EXIT_WARNINGS: u8 = 3;

/// An error the user caused by how the command was called (exit 2), as opposed to a failure (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// A number for messages: plain when of ordinary size, scientific (`{:e}`) when very large or very small, so
/// that −1e308 prints as `-1e308` and not as 309 digits. `Num(x).to_string()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-6..1e15).contains(&a) { write!(f, "{v:e}") } else { write!(f, "{v}") }
    }
}

/// Exit code for a finished command.
pub fn exit_code(result: &anyhow::Result<Outcome>) -> ExitCode {
    match result {
        Ok(Outcome::Success) => ExitCode::from(EXIT_SUCCESS),
        Ok(Outcome::Warnings(_)) => ExitCode::from(EXIT_WARNINGS),
        Err(e) if e.downcast_ref::<UsageError>().is_some() => ExitCode::from(EXIT_USAGE),
        Err(_) => ExitCode::from(EXIT_ERROR),
    }
}
