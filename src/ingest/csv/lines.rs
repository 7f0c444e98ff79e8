//! The fast path of CSV reading: unquoted lines split at commas straight out of a large read buffer.
//!
//! Logs written by loggers and by ndrisk itself are plain numeric CSV: no quotes, one record per line. For them
//! the general CSV state machine (quotes, escapes, a copy of every record) is the main cost of ingest. [`Lines`]
//! hands out each line as a slice of its buffer (`memchr` for the line end, no copy, no allocation), and
//! [`split_fields`] cuts it at commas. A line holding a quote character or a lone `\r` returns
//! [`Split::General`]: the caller then reads the whole file again with the general reader (`csv` crate), so such
//! files keep their exact meaning (quoted fields; `\r` as a record end, as the `csv` crate reads it).
//!
//! Semantics match the `csv` crate's defaults for the input the fast path accepts: `\n` or `\r\n` ends a record,
//! empty lines are skipped by the caller (they are not rows), the last line needs no line break, and a line
//! longer than the limit is an error before it is buffered whole.

use memchr::memchr;
use std::io::Read;
use std::ops::Range;

/// A line was longer than the limit (bytes, without the line break).
#[derive(Debug)]
pub(crate) struct TooLong;

/// Lines of a reader, each without its `\n` / `\r\n`.
#[derive(Debug)]
pub(crate) struct Lines<R> {
    inner: R,
    /// The buffered input: `buf[start..]` is not handed out yet. Filled by `read_to_end` into its spare
    /// capacity, so no buffer is ever zeroed first.
    buf: Vec<u8>,
    /// How much `buf` may hold before a refill must wait for lines to be handed out.
    cap: usize,
    start: usize,
    eof: bool,
    max: usize,
}

/// Error of [`Lines::next_line`].
#[derive(Debug)]
pub(crate) enum LineError {
    /// Reading failed.
    Io(std::io::Error),
    /// A line exceeded the limit.
    TooLong(TooLong),
}

/// Read buffer size: large enough that refills are rare, small enough to stay in L2/L3.
const BUFFER: usize = 1 << 20;

impl<R: Read> Lines<R> {
    /// Lines of `inner`, each at most `max` bytes; `size` (the file's length, when known) bounds the buffer.
    pub(crate) fn new(inner: R, max: usize, size: Option<u64>) -> Self {
        let cap = size.map_or(BUFFER, |s| usize::try_from(s.saturating_add(1)).unwrap_or(BUFFER).clamp(1, BUFFER));
        Self { inner, buf: Vec::with_capacity(cap), cap, start: 0, eof: false, max }
    }

    /// Reads more input into the buffer's free room (`eof` when there is none to read).
    fn fill(&mut self) -> std::io::Result<()> {
        let room = self.cap.saturating_sub(self.buf.len());
        self.buf.reserve_exact(room);
        let n = (&mut self.inner).take(room as u64).read_to_end(&mut self.buf)?;
        if n < room {
            self.eof = true;
        }
        Ok(())
    }

    /// The first block of the input (read now when nothing is buffered yet), for encoding checks.
    pub(crate) fn head(&mut self) -> std::io::Result<&[u8]> {
        if self.buf.is_empty() && !self.eof {
            self.fill()?;
        }
        Ok(&self.buf[self.start..])
    }

    fn strip(&self, r: Range<usize>) -> Range<usize> {
        if r.end > r.start && self.buf[r.end - 1] == b'\r' { r.start..r.end - 1 } else { r }
    }

    /// The next line, `None` at the end of the input.
    pub(crate) fn next_line(&mut self) -> Result<Option<&[u8]>, LineError> {
        loop {
            let end = self.buf.len();
            if let Some(p) = memchr(b'\n', &self.buf[self.start..end]) {
                if p > self.max {
                    return Err(LineError::TooLong(TooLong));
                }
                let r = self.strip(self.start..self.start + p);
                self.start += p + 1;
                return Ok(Some(&self.buf[r]));
            }
            if end - self.start > self.max {
                return Err(LineError::TooLong(TooLong));
            }
            if self.eof {
                if self.start == end {
                    return Ok(None);
                }
                let r = self.strip(self.start..end);
                self.start = end;
                return Ok(Some(&self.buf[r]));
            }
            if self.start > 0 {
                self.buf.drain(..self.start);
                self.start = 0;
            }
            if self.buf.len() >= self.cap {
                // A line longer than the buffer (but within the limit): grow, up to the limit.
                self.cap = (self.cap * 2).min(self.max.saturating_add(2)).max(self.cap + 1);
            }
            self.fill().map_err(LineError::Io)?;
        }
    }
}

/// Outcome of [`split_fields`].
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Split {
    /// `fields` holds the field ranges.
    Fields,
    /// The line holds a quote or a lone `\r`: use the general reader.
    General,
}

/// Cuts `line` at commas into `fields` (ranges into `line`, cleared first).
pub(crate) fn split_fields(line: &[u8], fields: &mut Vec<Range<usize>>) -> Split {
    // A plain byte loop: fields are a few bytes long, too short for a vectorised search to pay for its setup.
    fields.clear();
    let mut start = 0;
    for (p, &c) in line.iter().enumerate() {
        match c {
            b',' => {
                fields.push(start..p);
                start = p + 1;
            }
            b'"' | b'\r' => return Split::General,
            _ => {}
        }
    }
    fields.push(start..line.len());
    Split::Fields
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn lines(input: &[u8], max: usize) -> Result<Vec<Vec<u8>>, String> {
        let mut l = Lines::new(input, max, None);
        let mut out = Vec::new();
        loop {
            match l.next_line() {
                Ok(Some(x)) => out.push(x.to_vec()),
                Ok(None) => return Ok(out),
                Err(e) => return Err(format!("{e:?}")),
            }
        }
    }

    #[test]
    fn line_ends_and_limits() {
        assert_eq!(lines(b"a,b\r\n1,2\n\n3,4", 10).unwrap(), [&b"a,b"[..], b"1,2", b"", b"3,4"]);
        assert_eq!(lines(b"x\ry\n", 10).unwrap(), [&b"x\ry"[..]]);
        assert_eq!(split_fields(b"x\ry", &mut Vec::new()), Split::General);
        assert_eq!(lines(b"", 10).unwrap(), Vec::<Vec<u8>>::new());
        assert!(lines(b"abc\nabcd\n", 3).unwrap_err().contains("TooLong"));
        assert!(lines(b"abcd", 3).unwrap_err().contains("TooLong"));
        assert_eq!(lines(b"abc", 3).unwrap(), [&b"abc"[..]]);
    }

    #[test]
    fn lines_longer_than_the_buffer_and_across_refills() {
        let long = vec![b'7'; BUFFER + 10];
        let mut input = b"h\n".to_vec();
        input.extend_from_slice(&long);
        input.extend_from_slice(b"\n1\n");
        let got = lines(&input, BUFFER * 4).unwrap();
        assert_eq!(got.len(), 3);
        assert_eq!(got[1], long);
        assert!(lines(&input, BUFFER).unwrap_err().contains("TooLong"));
        // Many short lines across several refills of a reader that returns a few bytes at a time.
        let text: String = (0..50_000).map(|i| format!("{i},{}\n", i * 2)).collect();
        struct Slow<'a>(&'a [u8]);
        impl Read for Slow<'_> {
            fn read(&mut self, b: &mut [u8]) -> std::io::Result<usize> {
                let n = self.0.len().min(b.len()).min(7);
                b[..n].copy_from_slice(&self.0[..n]);
                self.0 = &self.0[n..];
                Ok(n)
            }
        }
        let mut l = Lines::new(Slow(text.as_bytes()), 100, None);
        let mut n = 0;
        while let Some(x) = l.next_line().unwrap() {
            assert_eq!(x, format!("{n},{}", n * 2).as_bytes());
            n += 1;
        }
        assert_eq!(n, 50_000);
    }

    #[test]
    fn fields_and_quotes() {
        let mut f = Vec::new();
        assert_eq!(split_fields(b"1,,2.5,", &mut f), Split::Fields);
        assert_eq!(f, [0..1, 2..2, 3..6, 7..7]);
        assert_eq!(split_fields(b"", &mut f), Split::Fields);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0], 0..0);
        assert_eq!(split_fields(b"1,\"a,b\"", &mut f), Split::General);
    }
}
