//! Outcomes, the CLI error type and the exit codes (README.md "Exit codes"; one table):
//!
//! | code | meaning |
//! |---|---|
//! | 0 | finished, every input used |
//! | 1 | failed: an error reading or processing an input, a stage of `run` failed, a stage read none of its inputs or skipped more than `[outcome] max_skipped_share` of them |
//! | 2 | usage: a bad flag or value, an input path named on the command line that does not exist, any problem with `--config`, an `--out` that is refused |
//! | 3 | finished, some inputs skipped or with problems (each listed) |
//!
//! A command returns `anyhow::Result<Outcome>`; the dispatcher ([`crate::cli`]) turns an error into a
//! [`CliError`] in one place ([`CliError::from_error`]), and [`CliError::exit_code`] / [`Outcome::exit_code`]
//! give the code.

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

impl Outcome {
    /// 0 or 3.
    pub fn exit_code(&self) -> u8 {
        match self {
            Outcome::Success => EXIT_SUCCESS,
            Outcome::Warnings(_) => EXIT_WARNINGS,
        }
    }
}

/// Why a command did not finish, with its exit code (in the manner of cargo-nextest's `ExpectedError`).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// How the command was called: a bad value, a refused `--out`, a bad `--config` (exit 2).
    #[error("{}", chain(.0))]
    Usage(anyhow::Error),
    /// The command failed (exit 1); `warnings` were collected before it did (printed before the error).
    #[error("{}", chain(error))]
    Failed {
        /// The error.
        error: anyhow::Error,
        /// Warnings of the work done before the failure.
        warnings: Vec<String>,
    },
}

impl CliError {
    /// Classifies an error a command returned: a [`UsageError`] anywhere in its chain is a usage error,
    /// [`Failure`] carries its warnings, anything else is a failure.
    pub fn from_error(error: anyhow::Error) -> Self {
        if error.downcast_ref::<UsageError>().is_some() {
            return CliError::Usage(error);
        }
        let warnings = error.downcast_ref::<Failure>().map(|f| f.warnings.clone()).unwrap_or_default();
        CliError::Failed { error, warnings }
    }

    /// 1 or 2.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => EXIT_USAGE,
            CliError::Failed { .. } => EXIT_ERROR,
        }
    }
}

/// An error with its causes, `outer: cause: root`, each cause left out when the text before it already says it
/// (an error whose message quotes its source would otherwise print it twice: `…(os error 2): …(os error 2)`).
pub fn chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.is_empty() {
            out = text;
        } else if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

/// A failure that comes with the warnings of the work that was done (`run` with a failed stage: the report is
/// written, the run exits 1).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Failure {
    /// What failed.
    pub message: String,
    /// The warnings collected.
    pub warnings: Vec<String>,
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

/// One warning split into the columns of `warnings.csv`: the file it is about, the channel, the 1-based data
/// row (not the file line: headers and comment lines are not counted) and the message. A warning that names
/// no file keeps all its text in `message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WarningRow {
    /// File (or trip folder).
    pub file: String,
    /// `ego`, `targets`, `lanes`, `trip`, or empty.
    pub channel: String,
    /// Data row, when the warning is at one row.
    pub row: Option<usize>,
    /// What is wrong, with the values; a stage prefix (`extract: `, `skipped: `) stays in front.
    pub message: String,
}

const CHANNELS: [&str; 4] = ["ego", "targets", "lanes", "trip"];

/// Splits a warning of the form `[prefix: ]FILE: CHANNEL row N: MESSAGE` or `[prefix: ]FILE: CHANNEL: MESSAGE`
/// (the form of [`crate::ingest::Problem`]); other forms keep their text as the message, with the first part
/// as the file when it looks like a path.
pub fn split_warning(w: &str) -> WarningRow {
    let parts: Vec<&str> = w.split(": ").collect();
    for i in 0..parts.len().saturating_sub(2) {
        let (file, ch) = (parts[i], parts[i + 1]);
        let (channel, row) = match ch.split_once(" row ") {
            Some((c, r)) => (c, r.parse::<usize>().ok()),
            None => (ch, None),
        };
        if CHANNELS.contains(&channel) && (row.is_some() || !ch.contains(' ')) {
            let mut message = parts[..i].iter().map(|p| format!("{p}: ")).collect::<String>();
            message.push_str(&parts[i + 2..].join(": "));
            return WarningRow { file: file.to_string(), channel: channel.to_string(), row, message };
        }
    }
    match parts.as_slice() {
        [first, second, rest @ ..]
            if !rest.is_empty() && second.strip_prefix("row ").is_some_and(|r| r.parse::<usize>().is_ok()) =>
        {
            let row = second.strip_prefix("row ").and_then(|r| r.parse().ok());
            WarningRow { file: first.to_string(), channel: String::new(), row, message: rest.join(": ") }
        }
        [first, rest @ ..] if !rest.is_empty() && (first.contains('/') || first.contains('.')) => {
            WarningRow { file: first.to_string(), channel: String::new(), row: None, message: rest.join(": ") }
        }
        _ => WarningRow { file: String::new(), channel: String::new(), row: None, message: w.to_string() },
    }
}

/// The kind of a warning for grouping: its channel and its message with the numbers masked (`#`) and quoted
/// names kept.
fn kind_of(r: &WarningRow) -> String {
    let mut out = String::with_capacity(r.message.len());
    let mut in_number = false;
    for c in r.message.chars() {
        let numeric = c.is_ascii_digit() || (in_number && (c == '.' || c == 'e'));
        if numeric {
            if !in_number {
                out.push('#');
            }
            in_number = true;
        } else {
            in_number = false;
            out.push(c);
        }
    }
    let out = out.replace("-#", "#").replace("−#", "#");
    if r.channel.is_empty() { out } else { format!("{}: {out}", r.channel) }
}

/// `1793` → `1,793`.
pub fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The terminal form of `warnings`: one group per kind (count, how many files, the first three examples), in
/// the order each kind first appears; `full_list` names the file holding every warning.
pub fn grouped_warnings(warnings: &[String], full_list: Option<&str>) -> Vec<String> {
    let rows: Vec<WarningRow> = warnings.iter().map(|w| split_warning(w)).collect();
    let mut order: Vec<String> = Vec::new();
    let mut groups: std::collections::HashMap<String, Vec<usize>> = std::collections::HashMap::new();
    for (i, r) in rows.iter().enumerate() {
        let k = kind_of(r);
        let g = groups.entry(k.clone()).or_default();
        if g.is_empty() {
            order.push(k);
        }
        g.push(i);
    }
    let mut lines = vec![match full_list {
        Some(f) => format!("finished with {} warning(s) (every one in {f}):", thousands(warnings.len())),
        None => format!("finished with {} warning(s):", thousands(warnings.len())),
    }];
    for k in &order {
        let members = &groups[k];
        let files: std::collections::HashSet<&str> = members.iter().map(|&i| rows[i].file.as_str()).collect();
        let unit = if members.iter().any(|&i| rows[i].row.is_some()) { "rows" } else { "warnings" };
        let head = if members.len() == 1 {
            String::new()
        } else if files.len() > 1 {
            format!("{} {unit} in {} files: ", thousands(members.len()), thousands(files.len()))
        } else {
            format!("{} {unit}: ", thousands(members.len()))
        };
        if members.len() == 1 {
            lines.push(format!("  warning: {}", warnings[members[0]]));
            continue;
        }
        lines.push(format!("  {head}{k}"));
        for &i in members.iter().take(3) {
            lines.push(format!("    {}", warnings[i]));
        }
        if members.len() > 3 {
            lines.push(format!("    … and {} more", thousands(members.len() - 3)));
        }
    }
    if rows.iter().any(|r| r.row.is_some()) {
        lines.push(
            "  (rows are data rows counted from 1, not file lines: header and comment lines are not counted)".into(),
        );
    }
    lines
}

/// `warnings.csv`: `file,channel,row,message`, one line per warning, RFC 4180 quoting.
pub fn warnings_csv(warnings: &[String]) -> String {
    fn q(s: &str) -> String {
        if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
    }
    let mut out = String::from("file,channel,row,message\n");
    for w in warnings {
        let r = split_warning(w);
        let row = r.row.map(|n| n.to_string()).unwrap_or_default();
        out.push_str(&format!("{},{},{row},{}\n", q(&r.file), q(&r.channel), q(&r.message)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_the_message_already_quotes_is_said_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("{file}: {source}")]
        struct Io {
            file: String,
            source: std::io::Error,
        }
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        let e = anyhow::Error::from(Io { file: "a/ego.csv".into(), source: io }).context("cannot read trip a");
        assert_eq!(chain(&e), "cannot read trip a: a/ego.csv: No such file or directory (os error 2)");
        assert_eq!(format!("{e:#}").matches("os error 2").count(), 2, "what anyhow alone prints");
    }

    #[test]
    fn warnings_split_into_file_channel_row_message() {
        let r = split_warning("extract: a/t1/targets.csv: targets row 12: gap dx = -1.88 m is <= 0 m");
        assert_eq!(
            r,
            WarningRow {
                file: "a/t1/targets.csv".into(),
                channel: "targets".into(),
                row: Some(12),
                message: "extract: gap dx = -1.88 m is <= 0 m".into()
            }
        );
        let r = split_warning("a/t1: trip: no lanes.csv: default lane used");
        assert_eq!((r.file.as_str(), r.channel.as_str(), r.row), ("a/t1", "trip", None));
        assert_eq!(r.message, "no lanes.csv: default lane used");
        assert_eq!(split_warning("calibration unavailable").message, "calibration unavailable");
        let r = split_warning("ev/onsets.csv: row 45: 2 fields; row skipped");
        assert_eq!((r.file.as_str(), r.row, r.message.as_str()), ("ev/onsets.csv", Some(45), "2 fields; row skipped"));
        assert_eq!(thousands(1793), "1,793");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1_000_000), "1,000,000");
    }

    #[test]
    fn warnings_group_by_kind_with_three_examples() {
        let mut w: Vec<String> =
            (1..=5).map(|i| format!("t{}/ego.csv: ego row {i}: speed {i}.5 m/s is negative", i % 2)).collect();
        w.push("lonely warning".into());
        let lines = grouped_warnings(&w, Some("out/warnings.csv"));
        assert_eq!(
            lines,
            [
                "finished with 6 warning(s) (every one in out/warnings.csv):",
                "  5 rows in 2 files: ego: speed # m/s is negative",
                "    t1/ego.csv: ego row 1: speed 1.5 m/s is negative",
                "    t0/ego.csv: ego row 2: speed 2.5 m/s is negative",
                "    t1/ego.csv: ego row 3: speed 3.5 m/s is negative",
                "    … and 2 more",
                "  warning: lonely warning",
                "  (rows are data rows counted from 1, not file lines: header and comment lines are not counted)",
            ]
        );
        let csv = warnings_csv(&w[..1]);
        assert_eq!(csv, "file,channel,row,message\nt1/ego.csv,ego,1,speed 1.5 m/s is negative\n");
    }
}
