//! Errors of log I/O ([`IngestError`]) and validation findings ([`Problem`]).
//!
//! Every message names the file, the channel (`ego`, `targets`, `lanes`, or `trip` for metadata) and, where
//! there is one, the 1-based data row (the first row after the CSV header is row 1; in MCAP the n-th message
//! of the channel is row n) and the offending value, so that a user can open the file and find it.

use std::fmt;

/// One finding of `validate` (or a read error turned into one).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Problem {
    /// File (or trip folder) the problem is in.
    pub file: String,
    /// Channel: `ego`, `targets`, `lanes` or `trip`.
    pub channel: String,
    /// 1-based data row, when the problem is at one row.
    pub row: Option<usize>,
    /// What is wrong, with the values.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.row {
            Some(r) => write!(f, "{}: {} row {}: {}", self.file, self.channel, r, self.message),
            None => write!(f, "{}: {}: {}", self.file, self.channel, self.message),
        }
    }
}

/// An error reading or writing a trip.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// File.
        file: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A required column (CSV) or field (MCAP) is absent.
    #[error("{file}: {channel}: missing column `{column}`")]
    MissingColumn {
        /// File.
        file: String,
        /// Channel.
        channel: String,
        /// Canonical column name (and the source name when a mapping renamed it).
        column: String,
    },
    /// A value does not parse as its column's type.
    #[error("{file}: {channel} row {row}: column `{column}`: cannot read {value:?} as {expected}")]
    BadValue {
        /// File.
        file: String,
        /// Channel.
        channel: String,
        /// 1-based data row.
        row: usize,
        /// Column.
        column: String,
        /// The text found (truncated to 80 characters).
        value: String,
        /// The expected type, e.g. `a number`.
        expected: &'static str,
    },
    /// A row is malformed (wrong number of fields, invalid UTF-8, invalid JSON).
    #[error("{file}: {channel} row {row}: {message}")]
    BadRow {
        /// File.
        file: String,
        /// Channel.
        channel: String,
        /// 1-based data row.
        row: usize,
        /// What is wrong.
        message: String,
    },
    /// A file or channel has no data at all (empty file, no header, no messages on `/ego`).
    #[error("{file}: {channel}: {message}")]
    Empty {
        /// File.
        file: String,
        /// Channel.
        channel: String,
        /// What is missing.
        message: String,
    },
    /// The MCAP container is damaged: truncated, bad magic, bad chunk CRC, undecodable chunk.
    #[error("{file}: MCAP file is damaged{}: {message}", at_record(*.record))]
    Mcap {
        /// File.
        file: String,
        /// Records read successfully before the damage (0-based index of the failing record).
        record: Option<usize>,
        /// The MCAP library's description.
        message: String,
    },
    /// An MCAP channel the mapping reads cannot be decoded: an unsupported message or schema encoding, a
    /// missing or unparsable schema, or a message that does not match its schema.
    #[error("{file}: {channel}{}: topic {topic}: {message}", at_row(*.row))]
    Decode {
        /// File.
        file: String,
        /// Canonical channel the topic feeds (`ego`, `targets`, `lanes`).
        channel: String,
        /// MCAP topic and its encodings (message encoding / schema encoding), e.g. `/status (cdr/ros2msg)`.
        topic: String,
        /// 1-based message of the topic, when one message is at fault.
        row: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// `trip.toml` or the MCAP trip metadata is invalid.
    #[error("{file}: trip: {message}")]
    Meta {
        /// File.
        file: String,
        /// Parser message.
        message: String,
    },
    /// The mapping file is invalid.
    #[error("{file}: mapping: {message}")]
    Mapping {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The file is not usable as it is: not a regular file (directory, FIFO, device, dangling link), a
    /// text encoding other than UTF-8 (UTF-16), or a header naming one column twice.
    #[error("{file}: {channel}: {message}")]
    Format {
        /// File.
        file: String,
        /// Channel (`file` when the problem is the file itself).
        channel: String,
        /// What is wrong and what to do.
        message: String,
    },
    /// A resource limit of `[ingest.limits]` was exceeded; the trip is not read.
    #[error("{file}: {channel}{}: exceeds the limit [ingest.limits] {key} = {value}", at_row(*.row))]
    Limit {
        /// File.
        file: String,
        /// Channel (`mcap` for the container, `folder` for discovery).
        channel: String,
        /// 1-based data row (CSV) or message (MCAP), when known.
        row: Option<usize>,
        /// The setting (field of `IngestLimits`).
        key: &'static str,
        /// Its value.
        value: usize,
    },
    /// The trip cannot be written (e.g. a CSV column is shorter than `t`).
    #[error("{file}: {channel}: cannot write: {message}")]
    Write {
        /// File.
        file: String,
        /// Channel.
        channel: String,
        /// What is wrong.
        message: String,
    },
}

fn at_row(row: Option<usize>) -> String {
    row.map(|r| format!(" row {r}")).unwrap_or_default()
}

fn at_record(record: Option<usize>) -> String {
    record.map(|r| format!(" after record {r}")).unwrap_or_default()
}

impl IngestError {
    /// An I/O error on `file`.
    pub fn io(file: impl fmt::Display, source: std::io::Error) -> Self {
        Self::Io { file: file.to_string(), source }
    }

    /// A damaged MCAP container of `file` (`record`: the records read before the damaged one, when known).
    pub(crate) fn mcap(file: &str, record: Option<usize>, e: impl fmt::Display) -> Self {
        Self::Mcap { file: file.into(), record, message: e.to_string() }
    }

    /// The file the error is about.
    pub fn file(&self) -> &str {
        match self {
            Self::Io { file, .. }
            | Self::MissingColumn { file, .. }
            | Self::BadValue { file, .. }
            | Self::BadRow { file, .. }
            | Self::Empty { file, .. }
            | Self::Mcap { file, .. }
            | Self::Decode { file, .. }
            | Self::Meta { file, .. }
            | Self::Mapping { file, .. }
            | Self::Format { file, .. }
            | Self::Limit { file, .. }
            | Self::Write { file, .. } => file,
        }
    }

    /// The same error as a [`Problem`] (file, channel, row, message without the prefix).
    pub fn to_problem(&self) -> Problem {
        let p = |channel: &str, row: Option<usize>, message: String| Problem {
            file: self.file().to_string(),
            channel: channel.to_string(),
            row,
            message,
        };
        match self {
            Self::Io { source, .. } => p("file", None, source.to_string()),
            Self::MissingColumn { channel, column, .. } => p(channel, None, format!("missing column `{column}`")),
            Self::BadValue { channel, row, column, value, expected, .. } => {
                p(channel, Some(*row), format!("column `{column}`: cannot read {value:?} as {expected}"))
            }
            Self::BadRow { channel, row, message, .. } => p(channel, Some(*row), message.clone()),
            Self::Empty { channel, message, .. } => p(channel, None, message.clone()),
            Self::Mcap { record, message, .. } => {
                p("mcap", None, format!("MCAP file is damaged{}: {message}", at_record(*record)))
            }
            Self::Decode { channel, row, topic, message, .. } => p(channel, *row, format!("topic {topic}: {message}")),
            Self::Meta { message, .. } => p("trip", None, message.clone()),
            Self::Mapping { message, .. } => p("mapping", None, message.clone()),
            Self::Write { channel, message, .. } => p(channel, None, format!("cannot write: {message}")),
            Self::Format { channel, message, .. } => p(channel, None, message.clone()),
            Self::Limit { channel, row, key, value, .. } => {
                p(channel, *row, format!("exceeds the limit [ingest.limits] {key} = {value}"))
            }
        }
    }
}

/// Shortens a value for a message (at most 80 characters).
pub(crate) fn snippet(s: &str) -> String {
    if s.chars().count() <= 80 { s.to_string() } else { format!("{}…", s.chars().take(80).collect::<String>()) }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn problem_display_names_file_channel_row() {
        let p = Problem { file: "a/ego.csv".into(), channel: "ego".into(), row: Some(7), message: "NaN".into() };
        assert_eq!(p.to_string(), "a/ego.csv: ego row 7: NaN");
        let p = Problem { row: None, ..p };
        assert_eq!(p.to_string(), "a/ego.csv: ego: NaN");
    }

    #[test]
    fn error_to_problem_keeps_row() {
        let e = IngestError::BadValue {
            file: "x/targets.csv".into(),
            channel: "targets".into(),
            row: 3,
            column: "dx".into(),
            value: "abc".into(),
            expected: "a number",
        };
        assert_eq!(e.to_string(), "x/targets.csv: targets row 3: column `dx`: cannot read \"abc\" as a number");
        assert_eq!(e.to_problem().to_string(), e.to_string());
    }
}
