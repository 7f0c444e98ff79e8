//! The one number reader of ingest: CSV cells, CSV fields scanned in a line, and JSON numbers all end in the
//! conversions of this module, so a number reads to the same bits whichever file it came from.
//!
//! - Short plain decimals (`-12.345`: ≤ 15 digits, no exponent), what loggers write: scanned here
//!   ([`scan_decimal`], in a CSV line up to the field's end) and converted by Clinger's fast path, m / 10ᵏ with
//!   both operands exact, one correctly rounded division.
//! - A JSON number's digits gathered by its scanner (eight at a time, [`eight_digits`]) as a significand `w` of
//!   at most [`MAX_DIGITS`] digits and a power of ten `q`: [`to_f64`], the Eisel–Lemire algorithm
//!   ([`eisel_lemire`], with its table of powers of five, [`pow5`]). The JSON scanner has the digits already,
//!   so converting them avoids scanning the text a second time (docs/performance.md "Number reading").
//! - Everything else (exponents, long mantissas, `NaN`, `inf`, padding): `fast-float2` on the text
//!   ([`parse_f64`]); it is also where [`to_f64`] declines (subnormals, undecidable rounding, `q` off the table).
//!
//! Every path gives the correctly rounded `f64` of the text: the tests compare each with `fast-float2` or the
//! standard library's `str::parse` on hundreds of thousands of numbers.

pub(crate) mod eisel_lemire;
mod pow5;

pub(crate) use eisel_lemire::{MAX_DIGITS, POW10, eight_digits, first_digits, to_f64};

/// Powers of ten exactly representable as f64 (10¹⁵ < 2⁵³).
const POW10_F64: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];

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
/// unspecified) for anything else: the caller then parses the field the general way. m / 10ᵏ with m < 2⁵³ and
/// k ≤ 15: both operands are exact doubles, so the one IEEE division is the correctly rounded value (Clinger's
/// fast path), bit for bit what `fast_float2` returns.
#[inline]
pub(crate) fn scan_decimal(line: &[u8], i: &mut usize) -> Option<f64> {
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
    let v = m as i64 as f64 / POW10_F64[frac];
    Some(if neg { -v } else { v })
}

/// Parses a plain integer at `line[*i..]` (optional minus, 1–18 digits) that ends at a comma or the end of the
/// line, advancing `*i` to that end; `None` for anything else (the caller parses the field the general way).
#[inline]
pub(crate) fn scan_integer(line: &[u8], i: &mut usize) -> Option<i64> {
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

/// A whole cell that is a short plain decimal ([`scan_decimal`] over all of it), else `None`.
fn short_decimal(b: &[u8]) -> Option<f64> {
    let mut i = 0;
    scan_decimal(b, &mut i).filter(|_| i == b.len())
}

/// Parses a number (correctly rounded, from bytes: no UTF-8 pass); an empty cell is NaN (a missing value).
pub(crate) fn parse_f64(b: &[u8]) -> Option<f64> {
    if let Some(x) = short_decimal(b) {
        return Some(x);
    }
    match fast_float2::parse::<f64, _>(b) {
        Ok(x) => Some(x),
        Err(_) => {
            let t = b.trim_ascii();
            if t.is_empty() { Some(f64::NAN) } else { fast_float2::parse::<f64, _>(t).ok() }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn short_decimals_equal_fast_float2_bit_for_bit() {
        let same = |t: &str| {
            let fast = short_decimal(t.as_bytes());
            if let Some(x) = fast {
                let r: f64 = fast_float2::parse(t.as_bytes()).unwrap();
                assert_eq!(x.to_bits(), r.to_bits(), "{t}");
            }
            fast.is_some()
        };
        for t in ["0", "-0", "-0.0", "10.66", "123456789012345", "0.00000000000001", "99999999999999.9", "-12.5"] {
            assert!(same(t), "{t} should take the fast path");
        }
        for t in ["", "-", ".5", "1.", "1e5", "+1", "--1", "1.2.3", "1234567890123456", " 1", "1 ", "0x1", "inf"] {
            assert!(!same(t), "{t} should not take the fast path");
        }
        // 200 000 pseudo-random decimals of 1–15 digits with 0–15 after the point.
        let mut next = crate::ingest::test_util::xorshift(0x9E37_79B9_7F4A_7C15);
        let mut fast = 0;
        for _ in 0..200_000 {
            let n = 1 + (next() % 15) as usize;
            let digits: String = (0..n).map(|_| char::from(b'0' + (next() % 10) as u8)).collect();
            let p = (next() % (n as u64 + 1)) as usize;
            let mut t = if p == 0 || p == n { digits.clone() } else { format!("{}.{}", &digits[..p], &digits[p..]) };
            if next() % 2 == 0 {
                t.insert(0, '-');
            }
            fast += usize::from(same(&t));
        }
        assert!(fast > 150_000, "{fast}");
    }

    #[test]
    fn integers_equal_the_general_parser() {
        let at = |s: &str| {
            let mut i = 0;
            scan_integer(s.as_bytes(), &mut i).map(|x| (x, i))
        };
        assert_eq!(at("11,truck"), Some((11, 2)));
        assert_eq!(at("-7"), Some((-7, 2)));
        assert_eq!(at("999999999999999999"), Some((999_999_999_999_999_999, 18)));
        for s in ["", "-", "1.0", " 1", "1e3", "9999999999999999999", "18446744073709551615", "1x"] {
            assert_eq!(at(s), None, "{s}");
        }
        for s in ["0", "-0", "123", "-123456789012345678"] {
            assert_eq!(at(s).map(|x| x.0), crate::ingest::columns::parse_i64(s.as_bytes()), "{s}");
        }
    }

    #[test]
    fn decimals_stop_at_the_field_end_and_decline_the_rest() {
        let at = |s: &str| {
            let mut i = 0;
            scan_decimal(s.as_bytes(), &mut i).map(|x| (x, i))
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
