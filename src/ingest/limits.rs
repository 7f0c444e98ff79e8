//! Resource limits of the readers (`[ingest.limits]` of `--config`), so that a corrupt or hostile input costs a
//! bounded amount of memory and time. Exceeding one makes that trip unreadable with a [`IngestError::Limit`]
//! naming the file, the channel or row, and the setting; the command skips the trip and goes on (exit 3).
//! Defaults and the reasoning behind them: docs/reliability.md.

use super::error::IngestError;
use serde::{Deserialize, Serialize};

/// Limits applied while discovering and reading trips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestLimits {
    /// Largest MCAP record accepted, bytes (a message, schema, metadata, or a chunk's compressed payload).
    /// A length field larger than the bytes actually in the file never allocates more than the file holds.
    pub mcap_max_record_bytes: usize,
    /// Largest decompressed size of one MCAP chunk, bytes (the whole chunk is decompressed in memory to check
    /// its CRC before any record is used).
    pub mcap_max_chunk_bytes: usize,
    /// Most MCAP messages read from one trip (all topics).
    pub max_messages_per_trip: usize,
    /// Most samples (rows over all channels: ego, targets, lanes) read from one trip.
    pub max_samples_per_trip: usize,
    /// Most targets in one sensor frame (one MCAP `/targets` message, or CSV rows with the same `t`).
    pub max_targets_per_frame: usize,
    /// Longest CSV line accepted, bytes.
    pub max_csv_line_bytes: usize,
    /// Deepest folder searched for trips below LOGS (LOGS itself is depth 0).
    pub max_folder_depth: usize,
    /// Largest input file of `ndrisk import`, bytes (OpenACC, comma2k19 and highD files are read whole into
    /// memory; CommonRoad XML is streamed but checked too).
    pub max_import_file_bytes: usize,
}

impl Default for IngestLimits {
    fn default() -> Self {
        Self {
            mcap_max_record_bytes: 64 << 20,
            mcap_max_chunk_bytes: 64 << 20,
            max_messages_per_trip: 20_000_000,
            max_samples_per_trip: 20_000_000,
            max_targets_per_frame: 256,
            max_csv_line_bytes: 1 << 20,
            max_folder_depth: 32,
            max_import_file_bytes: 2 << 30,
        }
    }
}

/// Largest value accepted for any limit (sanity: 2⁴⁰).
const MAX_LIMIT: usize = 1 << 40;

impl IngestLimits {
    /// Checks that every limit is in `[1, 2⁴⁰]`; `bad(key, value, why)` receives each problem.
    pub fn check(&self, bad: &mut dyn FnMut(&str, String, String)) {
        for (k, v) in [
            ("mcap_max_record_bytes", self.mcap_max_record_bytes),
            ("mcap_max_chunk_bytes", self.mcap_max_chunk_bytes),
            ("max_messages_per_trip", self.max_messages_per_trip),
            ("max_samples_per_trip", self.max_samples_per_trip),
            ("max_targets_per_frame", self.max_targets_per_frame),
            ("max_csv_line_bytes", self.max_csv_line_bytes),
            ("max_folder_depth", self.max_folder_depth),
            ("max_import_file_bytes", self.max_import_file_bytes),
        ] {
            if !(1..=MAX_LIMIT).contains(&v) {
                bad(&format!("ingest.limits.{k}"), v.to_string(), format!("must be in [1, {MAX_LIMIT}]"));
            }
        }
    }

    /// The error for exceeding limit `key` (a field name of this struct) in `file`.
    pub(crate) fn exceeded(&self, key: &'static str, file: &str, channel: &str, row: Option<usize>) -> IngestError {
        let value = match key {
            "mcap_max_record_bytes" => self.mcap_max_record_bytes,
            "mcap_max_chunk_bytes" => self.mcap_max_chunk_bytes,
            "max_messages_per_trip" => self.max_messages_per_trip,
            "max_samples_per_trip" => self.max_samples_per_trip,
            "max_targets_per_frame" => self.max_targets_per_frame,
            "max_csv_line_bytes" => self.max_csv_line_bytes,
            "max_import_file_bytes" => self.max_import_file_bytes,
            _ => self.max_folder_depth,
        };
        IngestError::Limit { file: file.into(), channel: channel.into(), row, key, value }
    }
}

/// A reader that fails when a line (bytes between two `\n`) is longer than `max` bytes, so that a file without
/// line breaks (or `/dev/zero` behind a link) cannot grow the CSV record buffer without bound.
#[derive(Debug)]
pub(crate) struct LineLimit<R> {
    inner: R,
    max: usize,
    current: usize,
}

/// The marker error of [`LineLimit`] (found again by downcasting the CSV reader's I/O error).
#[derive(Debug, thiserror::Error)]
#[error("line longer than {0} bytes")]
pub(crate) struct LineTooLong(pub usize);

impl<R> LineLimit<R> {
    pub(crate) fn new(inner: R, max: usize) -> Self {
        Self { inner, max, current: 0 }
    }
}

impl<R: std::io::Read> std::io::Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if b == b'\n' {
                self.current = 0;
            } else {
                self.current += 1;
                if self.current > self.max {
                    return Err(std::io::Error::other(LineTooLong(self.max)));
                }
            }
        }
        Ok(n)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn line_limit_stops_long_lines_only() {
        let mut ok = LineLimit::new(&b"abc\ndef\n"[..], 3);
        let mut s = String::new();
        ok.read_to_string(&mut s).unwrap();
        assert_eq!(s, "abc\ndef\n");
        let mut bad = LineLimit::new(&b"abc\ndefg\n"[..], 3);
        let e = bad.read_to_string(&mut s).unwrap_err();
        assert!(e.get_ref().is_some_and(|e| e.is::<LineTooLong>()), "{e}");
    }

    #[test]
    fn defaults_pass_their_own_check() {
        let mut n = 0;
        IngestLimits::default().check(&mut |_, _, _| n += 1);
        assert_eq!(n, 0);
        let l = IngestLimits { max_folder_depth: 0, ..IngestLimits::default() };
        l.check(&mut |k, _, _| assert_eq!(k, "ingest.limits.max_folder_depth"));
    }
}
