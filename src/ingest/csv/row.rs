//! One plain CSV line parsed straight into typed columns, in one pass over its bytes.
//!
//! The fast path of [`crate::ingest::csv`]: instead of cutting a line at commas into field ranges and then parsing
//! each field through the column builder (a look-up of the column's kind per cell), the column layout is resolved
//! once per file into one [`Sink`] per header position, and each line is walked once: a number field is parsed
//! while it is scanned ([`crate::ingest::number::scan_decimal`]: digits, one point, a leading minus,
//! Clinger's fast path), a 0/1 flag is read from its one byte, and only other text (exponents,
//! `NaN`, spaces, integers, class names) goes through the general cell parser. The result is bit for bit what
//! the split-then-parse path gives, and the same errors in the same order (tested against the `csv` crate
//! reader by the property test `fast_path_equals_the_general_reader` of `csv/mod.rs`).
//!
//! A field holding a quote or a `\r` makes the whole line [`Fail::General`]: the caller reads the file again with
//! the general reader.

use crate::ingest::channels::Kind;
use crate::ingest::columns::{Builder, ColData, parse_bool, parse_i64};
use crate::ingest::number::{parse_f64, scan_decimal as decimal, scan_integer as integer};

/// Where the field at one header position goes.
#[derive(Debug)]
pub(crate) enum Sink {
    /// Not a canonical column (or not mapped): skipped.
    Skip,
    /// A number column (canonical index, values).
    F64(usize, Vec<f64>),
    /// A 0/1 flag column.
    Flag(usize, Vec<bool>),
    /// An integer column (target ids).
    Int(usize, Vec<i64>),
    /// Parsed by [`Builder::push_text`] (integers, classes).
    Text(usize),
}

/// Why a line could not be parsed.
#[derive(Debug)]
pub(crate) enum Fail {
    /// A quote or a `\r`: the general reader must read the file.
    General,
    /// The line has this many fields, not the header's.
    Ragged(usize),
    /// A cell could not be parsed (the caller finds the first such cell in the general reader's order).
    Bad,
    /// An error from the cell parser.
    Log(crate::ingest::error::IngestError),
}

/// The sinks of one file, taken out of a builder for the row loop and put back by [`RowParser::finish`].
#[derive(Debug)]
pub(crate) struct RowParser {
    sinks: Vec<Sink>,
}

/// End of the field starting at `start` (the next comma or the line's end); a quote or `\r` is [`Fail::General`].
#[inline]
fn field_end(line: &[u8], start: usize) -> Result<usize, Fail> {
    for (k, &c) in line[start..].iter().enumerate() {
        match c {
            b',' => return Ok(start + k),
            b'"' | b'\r' => return Err(Fail::General),
            _ => {}
        }
    }
    Ok(line.len())
}

impl RowParser {
    /// Sinks for a header of `width` fields whose `slots` are (position, canonical column) pairs declared in `b`;
    /// the number and flag columns are taken out of `b` until [`RowParser::finish`].
    pub(crate) fn new(b: &mut Builder<'_>, width: usize, slots: &[(usize, usize)]) -> Self {
        let mut sinks: Vec<Sink> = (0..width).map(|_| Sink::Skip).collect();
        for &(p, ci) in slots {
            sinks[p] = match (b.ch.columns()[ci].kind, b.cols[ci].take()) {
                (Kind::F64, Some(ColData::F64(v))) => Sink::F64(ci, v),
                (Kind::Bool, Some(ColData::Bool(v))) => Sink::Flag(ci, v),
                (Kind::I64, Some(ColData::I64(v))) => Sink::Int(ci, v),
                (_, data) => {
                    b.cols[ci] = data;
                    Sink::Text(ci)
                }
            };
        }
        Self { sinks }
    }

    /// Puts the columns back into `b`.
    pub(crate) fn finish(self, b: &mut Builder<'_>) {
        for s in self.sinks {
            match s {
                Sink::F64(ci, v) => b.cols[ci] = Some(ColData::F64(v)),
                Sink::Flag(ci, v) => b.cols[ci] = Some(ColData::Bool(v)),
                Sink::Int(ci, v) => b.cols[ci] = Some(ColData::I64(v)),
                Sink::Skip | Sink::Text(_) => {}
            }
        }
    }

    /// Parses one line (1-based data `row`, for the cell parser's messages). On `Err` the columns may hold part
    /// of the row: the caller abandons the file.
    pub(crate) fn push(&mut self, b: &mut Builder<'_>, line: &[u8], row: usize) -> Result<(), Fail> {
        let n = line.len();
        let last = self.sinks.len().saturating_sub(1);
        let mut i = 0;
        for (p, sink) in self.sinks.iter_mut().enumerate() {
            let start = i;
            match sink {
                Sink::F64(_, v) => {
                    if let Some(x) = decimal(line, &mut i) {
                        v.push(x);
                    } else {
                        i = field_end(line, start)?;
                        v.push(parse_f64(&line[start..i]).ok_or(Fail::Bad)?);
                    }
                }
                Sink::Flag(_, v) => {
                    let one =
                        start < n && matches!(line[start], b'0' | b'1') && (start + 1 == n || line[start + 1] == b',');
                    if one {
                        v.push(line[start] == b'1');
                        i = start + 1;
                    } else {
                        i = field_end(line, start)?;
                        v.push(parse_bool(&line[start..i]).ok_or(Fail::Bad)?);
                    }
                }
                Sink::Int(_, v) => {
                    if let Some(x) = integer(line, &mut i) {
                        v.push(x);
                    } else {
                        i = field_end(line, start)?;
                        v.push(parse_i64(&line[start..i]).ok_or(Fail::Bad)?);
                    }
                }
                Sink::Text(ci) => {
                    i = field_end(line, start)?;
                    b.push_text(*ci, &line[start..i], row).map_err(Fail::Log)?;
                }
                Sink::Skip => i = field_end(line, start)?,
            }
            if p < last {
                if i < n {
                    i += 1; // the comma
                } else {
                    return Err(Fail::Ragged(p + 1));
                }
            }
        }
        if i < n {
            // More fields than the header: count them (a quote or `\r` further on still means the general reader).
            let mut fields = self.sinks.len();
            while i < n {
                i = field_end(line, i + 1)?;
                fields += 1;
            }
            return Err(Fail::Ragged(fields));
        }
        Ok(())
    }
}

/// What is wrong with the shape of a line of `width` fields, if anything: a quote or `\r`, or another field count.
pub(crate) fn shape(line: &[u8], width: usize) -> Option<Fail> {
    let mut fields = 1;
    for &c in line {
        match c {
            b',' => fields += 1,
            b'"' | b'\r' => return Some(Fail::General),
            _ => {}
        }
    }
    (fields != width).then_some(Fail::Ragged(fields))
}
