//! One plain CSV line parsed straight into typed columns, in one pass over its bytes.
//!
//! The fast path of [`crate::ingest::csv`] used to cut a line at commas into field ranges and then parse each field
//! through the column builder, which looked up the column's kind per cell. Here the column layout is resolved
//! once per file into one [`Sink`] per header position, and each line is walked once: a number field is parsed
//! while it is scanned (digits, one point, a leading minus: Clinger's fast path, see
//! [`crate::ingest::columns::parse_f64`]), a 0/1 flag is read from its one byte, and only other text (exponents,
//! `NaN`, spaces, integers, class names) goes through the general cell parser. The result is bit for bit what
//! the split-then-parse path gives, and the same errors in the same order (tested against the `csv` crate
//! reader in `csv.rs` and by a property test here).
//!
//! A field holding a quote or a `\r` makes the whole line [`Fail::General`]: the caller reads the file again with
//! the general reader, as before.

use crate::ingest::columns::{Builder, ColData, parse_bool, parse_f64, parse_i64};
use crate::ingest::schema::Kind;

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
    Log(crate::ingest::error::LogError),
}

/// The sinks of one file, taken out of a builder for the row loop and put back by [`RowParser::finish`].
#[derive(Debug)]
pub(crate) struct RowParser {
    sinks: Vec<Sink>,
}

/// Powers of ten exactly representable as f64 (10¹⁵ < 2⁵³).
const POW10: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];

/// Accumulates the ASCII digits at `line[*p..]` into `m` (wrapping: callers reject more digits than fit) and
/// advances `*p` past them; returns how many there were.
#[inline]
fn digits(line: &[u8], p: &mut usize, m: &mut u64) -> usize {
    let start = *p;
    while let Some(&c) = line.get(*p) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *m = m.wrapping_mul(10).wrapping_add(u64::from(d));
        *p += 1;
    }
    *p - start
}

/// An optional leading minus at `line[*p]`, skipped.
#[inline]
fn minus(line: &[u8], p: &mut usize) -> bool {
    let neg = line.get(*p) == Some(&b'-');
    *p += usize::from(neg);
    neg
}

/// Whether `p` is the end of a field: a comma or the end of the line.
#[inline]
fn at_field_end(line: &[u8], p: usize) -> bool {
    line.get(p).is_none_or(|&c| c == b',')
}

/// Parses a plain decimal at `line[*i..]` (optional minus, digits, optionally a point and at least one digit,
/// ≤ 15 digits) that ends at a comma or the end of the line, advancing `*i` to that end. `None` (and `*i`
/// unspecified) for anything else: the caller then parses the field the general way. Same value, bit for bit,
/// as `columns::parse_short_decimal` (m / 10ᵏ with exact operands: one correctly rounded division).
#[inline]
fn decimal(line: &[u8], i: &mut usize) -> Option<f64> {
    let mut p = *i;
    let neg = minus(line, &mut p);
    let mut m: u64 = 0;
    let int_digits = digits(line, &mut p, &mut m);
    let mut frac = 0;
    if line.get(p) == Some(&b'.') {
        p += 1;
        frac = digits(line, &mut p, &mut m);
        if frac == 0 {
            return None;
        }
    }
    if int_digits == 0 || int_digits + frac > 15 || !at_field_end(line, p) {
        return None;
    }
    *i = p;
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_wrap)] // m < 10¹⁵ < 2⁵³: exact (and as i64 too)
    let v = m as i64 as f64 / POW10[frac];
    Some(if neg { -v } else { v })
}

/// Parses a plain integer at `line[*i..]` (optional minus, 1–18 digits) that ends at a comma or the end of the
/// line, advancing `*i` to that end; `None` for anything else (the caller parses the field the general way).
#[inline]
fn integer(line: &[u8], i: &mut usize) -> Option<i64> {
    let mut p = *i;
    let neg = minus(line, &mut p);
    let mut m: u64 = 0;
    let n = digits(line, &mut p, &mut m);
    if n == 0 || n > 18 || !at_field_end(line, p) {
        return None;
    }
    *i = p;
    #[allow(clippy::cast_possible_wrap)] // m < 10¹⁸ < 2⁶³
    let m = m as i64;
    Some(if neg { -m } else { m })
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn integers_equal_the_general_parser() {
        let at = |s: &str| {
            let mut i = 0;
            integer(s.as_bytes(), &mut i).map(|x| (x, i))
        };
        assert_eq!(at("11,truck"), Some((11, 2)));
        assert_eq!(at("-7"), Some((-7, 2)));
        assert_eq!(at("999999999999999999"), Some((999_999_999_999_999_999, 18)));
        for s in ["", "-", "1.0", " 1", "1e3", "9999999999999999999", "18446744073709551615", "1x"] {
            assert_eq!(at(s), None, "{s}");
        }
        for s in ["0", "-0", "123", "-123456789012345678"] {
            assert_eq!(at(s).map(|x| x.0), parse_i64(s.as_bytes()), "{s}");
        }
    }

    #[test]
    fn decimals_stop_at_the_field_end_and_decline_the_rest() {
        let at = |s: &str| {
            let mut i = 0;
            decimal(s.as_bytes(), &mut i).map(|x| (x, i))
        };
        assert_eq!(at("10.66,1"), Some((10.66, 5)));
        assert_eq!(at("-0.125"), Some((-0.125, 6)));
        assert_eq!(at("-0").map(|(x, _)| x.to_bits()), Some((-0.0f64).to_bits()));
        for s in ["", "-", ".5", "1.", "1e5", " 1", "1 ", "1.2.3", "1234567890123456", "nan", "1\r", "1\"", "--1"] {
            assert_eq!(at(s), None, "{s}");
        }
        // Bit-equal to fast_float2 on random short decimals.
        let mut next = crate::ingest::test_util::xorshift(0x2545_F491_4F6C_DD1D);
        for _ in 0..100_000 {
            let state = next();
            let digits = format!("{}", state % 10_000_000_000);
            let p = (state >> 40) as usize % (digits.len() + 1);
            let t = if p == 0 || p == digits.len() { digits } else { format!("{}.{}", &digits[..p], &digits[p..]) };
            let r: f64 = fast_float2::parse(t.as_bytes()).unwrap();
            assert_eq!(at(&t).unwrap().0.to_bits(), r.to_bits(), "{t}");
        }
    }
}
