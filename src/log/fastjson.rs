//! Fast path for decoding the compact JSON objects ndrisk itself writes to MCAP (no whitespace, no escapes):
//! numbers go straight to `fast-float2` (correctly rounded, so still bit-exact) and keys are matched as bytes.
//! Anything unexpected returns `None` and the caller falls back to the general serde_json decoder, so foreign
//! or hand-written JSON is still read — this only makes the common case fast. What it accepts is strict JSON
//! (numbers by the JSON grammar, no control characters in strings, UTF-8 keys and strings); everything else
//! goes to serde_json, which rejects invalid JSON such as `01`.

use super::columns::{Cell, class_fast};

/// Scanner state over one message.
struct Scan<'a> {
    b: &'a [u8],
    i: usize,
}

impl<'a> Scan<'a> {
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }
    fn eat(&mut self, c: u8) -> Option<()> {
        (self.peek()? == c).then(|| self.i += 1)
    }
    /// A string without escapes; returns its bytes.
    fn string(&mut self) -> Option<&'a [u8]> {
        self.eat(b'"')?;
        let start = self.i;
        let b: &'a [u8] = self.b;
        let rest = b.get(start..)?;
        // A control character (< 0x20) is invalid JSON, an escape is left to serde_json: both fall back.
        let len = string_run(rest);
        if rest.get(len) != Some(&b'"') {
            return None;
        }
        self.i = start + len + 1;
        b.get(start..start + len)
    }
    /// Scans a number in the strict JSON grammar `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`; returns
    /// whether it has a fraction or exponent, `None` for anything else (`01`, `+1`, `1.`, `.5`, `1e`).
    fn number(&mut self) -> Option<bool> {
        let digits = |s: &mut Self| {
            let from = s.i;
            s.i += digit_run(&s.b[s.i.min(s.b.len())..]);
            (s.i > from).then_some(())
        };
        let _ = self.eat(b'-');
        if self.eat(b'0').is_none() {
            digits(self)?;
        }
        let mut float = false;
        if self.eat(b'.').is_some() {
            float = true;
            digits(self)?;
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            float = true;
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            digits(self)?;
        }
        // A digit right after `0` (as in `01`) is not JSON.
        (!self.peek().is_some_and(|c| c.is_ascii_digit())).then_some(float)
    }
    fn literal(&mut self, word: &[u8]) -> Option<()> {
        let end = self.i + word.len();
        (self.b.get(self.i..end)? == word).then(|| self.i = end)
    }
    fn value(&mut self) -> Option<Cell> {
        match self.peek()? {
            b'"' => {
                let s = std::str::from_utf8(self.string()?).ok()?;
                Some(class_fast(s).map_or_else(|| Cell::S(s.to_string()), Cell::Class))
            }
            b'n' => self.literal(b"null").map(|()| Cell::Null),
            b't' => self.literal(b"true").map(|()| Cell::B(true)),
            b'f' => self.literal(b"false").map(|()| Cell::B(false)),
            b'-' | b'0'..=b'9' => {
                let start = self.i;
                let float = self.number()?;
                let text = self.b.get(start..self.i)?;
                if float {
                    fast_float2::parse::<f64, _>(text).ok().map(Cell::F)
                } else {
                    // serde_json's convention: non-negative integers are u64, negative ones i64; "-0" is a float.
                    // `text` is `-?digits` (checked by `number`); an overflow goes to serde_json.
                    let (neg, digits) = match text.split_first() {
                        Some((b'-', d)) => (true, d),
                        _ => (false, text),
                    };
                    let mut x: u64 = 0;
                    for &d in digits {
                        x = x.checked_mul(10)?.checked_add(u64::from(d - b'0'))?;
                    }
                    match (neg, x) {
                        (true, 0) => Some(Cell::F(-0.0)),
                        (true, x) => 0i64.checked_sub_unsigned(x).map(Cell::I),
                        (false, x) => Some(Cell::U(x)),
                    }
                }
            }
            _ => None,
        }
    }
}

/// `a == b` for the short keys of a message, inline: the lengths, then eight bytes at a time, then bytewise
/// (a slice comparison calls `memcmp`, costly for a few bytes).
#[inline]
fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let (mut a, mut b) = (a, b);
    while let (Some((x, ra)), Some((y, rb))) = (a.split_first_chunk::<8>(), b.split_first_chunk::<8>()) {
        if x != y {
            return false;
        }
        (a, b) = (ra, rb);
    }
    a.iter().zip(b).all(|(x, y)| x == y)
}

/// The column of `key`: `names` holds each name once, so the search may start at `hint` (the name after the
/// last key matched: messages list their fields in the same order) and wrap around; `hint` moves past a match.
/// The number of ASCII digits `b` starts with, eight bytes at a time: a byte `c` is a digit when both
/// `c & 0xf0` and `(c + 6) & 0xf0` are `0x30`; a carry out of `c + 6` (only for `c >= 0xfa`, not a digit) can
/// only spoil the bytes after it, and the run ends at the first byte that is not a digit.
fn digit_run(b: &[u8]) -> usize {
    const HI: u64 = 0xf0f0_f0f0_f0f0_f0f0;
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    const SIX: u64 = 0x0606_0606_0606_0606;
    let mut n = 0;
    while let Some(chunk) = b.get(n..n + 8).and_then(|c| <[u8; 8]>::try_from(c).ok()) {
        let x = u64::from_le_bytes(chunk);
        let not_digit = ((x & HI) ^ ZEROS) | ((x.wrapping_add(SIX) & HI) ^ ZEROS);
        if not_digit != 0 {
            return n + (not_digit.trailing_zeros() / 8) as usize;
        }
        n += 8;
    }
    n + b[n..].iter().take_while(|c| c.is_ascii_digit()).count()
}

/// The number of bytes `b` starts with that are neither `"`, `\\` nor a control character (< 0x20), eight
/// at a time: the classic "has a zero byte" test (`(v - 0x01…) & !v & 0x80…`) of `x ^ '"'`, of `x ^ '\\'`,
/// and `(x - 0x20…) & !x & 0x80…` for the bytes below 0x20; a borrow can only mark bytes after a true mark,
/// so the lowest mark is the first such byte.
fn string_run(b: &[u8]) -> usize {
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    let zero = |v: u64| v.wrapping_sub(ONES) & !v & HIGH;
    let mut n = 0;
    while let Some(chunk) = b.get(n..n + 8).and_then(|c| <[u8; 8]>::try_from(c).ok()) {
        let x = u64::from_le_bytes(chunk);
        let marks = zero(x ^ (ONES * u64::from(b'"')))
            | zero(x ^ (ONES * u64::from(b'\\')))
            | (x.wrapping_sub(ONES * 0x20) & !x & HIGH);
        if marks != 0 {
            return n + (marks.trailing_zeros() / 8) as usize;
        }
        n += 8;
    }
    n + b[n..].iter().take_while(|&&c| c != b'"' && c != b'\\' && c >= 0x20).count()
}

fn slot(names: &[(String, usize)], key: &[u8], hint: &mut usize) -> Option<usize> {
    let (before, after) = names.split_at((*hint).min(names.len()));
    let start = before.len();
    let at = after.iter().position(|(n, _)| same(n.as_bytes(), key)).map(|p| start + p);
    let at = at.or_else(|| before.iter().position(|(n, _)| same(n.as_bytes(), key)))?;
    *hint = at + 1;
    Some(names[at].1)
}

/// One object into `cells`; with `array`, the objects of that field go to `rows` (`width` cells each).
fn object(
    s: &mut Scan<'_>,
    names: &[(String, usize)],
    cells: &mut [Cell],
    array: Option<&str>,
    mut rows: Option<&mut Vec<Cell>>,
    width: usize,
    max_rows: usize,
) -> Option<bool> {
    s.eat(b'{')?;
    let mut had_array = false;
    if s.eat(b'}').is_some() {
        return Some(false);
    }
    let mut hint = 0;
    loop {
        let key = s.string()?;
        let k = slot(names, key, &mut hint);
        // A key equal to a known name is UTF-8; any other is checked.
        if k.is_none() {
            std::str::from_utf8(key).ok()?;
        }
        s.eat(b':')?;
        if array.is_some_and(|a| same(a.as_bytes(), key)) {
            let rows = rows.as_deref_mut()?;
            had_array = true;
            s.eat(b'[')?;
            if s.eat(b']').is_none() {
                loop {
                    let start = rows.len();
                    if start >= max_rows.saturating_mul(width) {
                        // Too many targets: the general decoder reports it.
                        return None;
                    }
                    rows.resize(start + width, Cell::Absent);
                    object(s, names, &mut rows[start..], None, None, width, 0)?;
                    if s.eat(b',').is_none() {
                        s.eat(b']')?;
                        break;
                    }
                }
            }
        } else {
            let v = s.value()?;
            if let Some(k) = k {
                *cells.get_mut(k)? = v;
            }
        }
        if s.eat(b',').is_none() {
            s.eat(b'}')?;
            return Some(had_array);
        }
    }
}

/// Decodes a whole message (`names`: each name once); `None` when it is not in the compact form, or has more than `max_rows` targets
/// (the caller then uses serde_json, which reports the latter). On `None`, `cells` and `rows` may hold partial
/// data and must be reset by the caller.
pub(crate) fn decode(
    data: &[u8],
    names: &[(String, usize)],
    cells: &mut [Cell],
    array: Option<&str>,
    rows: Option<&mut Vec<Cell>>,
    width: usize,
    max_rows: usize,
) -> Option<bool> {
    let mut s = Scan { b: data, i: 0 };
    let had = object(&mut s, names, cells, array, rows, width, max_rows)?;
    (s.i == data.len()).then_some(had)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn names() -> Vec<(String, usize)> {
        vec![("t".into(), 0), ("id".into(), 1), ("class".into(), 2), ("dx".into(), 3)]
    }

    #[test]
    fn decodes_compact_frames() {
        let mut cells = vec![Cell::Absent; 4];
        let mut rows = Vec::new();
        let msg =
            br#"{"t":1.5,"targets":[{"id":3,"class":"car","dx":-0.0},{"id":-4,"class":"Lorry","dx":null}],"x":true}"#;
        let had = decode(msg, &names(), &mut cells, Some("targets"), Some(&mut rows), 4, 10).unwrap();
        assert!(had);
        assert_eq!(cells[0], Cell::F(1.5));
        assert_eq!(rows.len(), 8);
        assert_eq!(rows[1], Cell::U(3));
        assert_eq!(rows[2], Cell::Class(crate::log::TargetClass::Car));
        assert!(matches!(rows[3], Cell::F(x) if x == 0.0 && x.is_sign_negative()));
        assert_eq!(rows[5], Cell::I(-4));
        assert_eq!(rows[6], Cell::S("Lorry".into()));
        assert_eq!(rows[7], Cell::Null);
    }

    #[test]
    fn keys_in_any_order_find_their_column() {
        let want = [Cell::F(1.5), Cell::U(3), Cell::Class(crate::log::TargetClass::Car), Cell::I(-2)];
        let keys = [r#""t":1.5"#, r#""id":3"#, r#""class":"car""#, r#""dx":-2"#, r#""zz":0"#];
        // Every rotation and both directions, the unknown key anywhere.
        for r in 0..keys.len() {
            for rev in [false, true] {
                let mut order: Vec<&str> = keys.iter().cycle().skip(r).take(keys.len()).copied().collect();
                if rev {
                    order.reverse();
                }
                let msg = format!("{{{}}}", order.join(","));
                let mut cells = vec![Cell::Absent; 4];
                assert_eq!(decode(msg.as_bytes(), &names(), &mut cells, None, None, 4, 10), Some(false), "{msg}");
                assert_eq!(cells, want, "{msg}");
            }
        }
        // A key given twice: the last value.
        let mut cells = vec![Cell::Absent; 4];
        assert_eq!(decode(br#"{"dx":1,"t":2,"dx":3}"#, &names(), &mut cells, None, None, 4, 10), Some(false));
        assert_eq!((&cells[0], &cells[3]), (&Cell::U(2), &Cell::U(3)));
    }

    #[test]
    fn short_key_comparison_equals_slice_equality() {
        let words: [&[u8]; 12] = [
            b"",
            b"t",
            b"dx",
            b"dy",
            b"speed",
            b"yaw_rate",
            b"yaw_rat",
            b"yaw_ratf",
            b"targets",
            b"ax_rel",
            b"longitudinal_velocity",
            b"longitudinal_velocitz",
        ];
        for a in words {
            for b in words {
                assert_eq!(same(a, b), a == b, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn digit_runs_eight_at_a_time_equal_byte_by_byte() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..100_000 {
            let len = (next() % 24) as usize;
            // Mostly digits, sometimes any byte (0xfa..=0xff included: the carry case).
            let b: Vec<u8> = (0..len)
                .map(|_| match next() % 8 {
                    0 => (next() % 256) as u8,
                    1 => [b'/', b':', b'.', 0xfa, 0xff, 0x39 + 0xc0][(next() % 6) as usize],
                    _ => b'0' + (next() % 10) as u8,
                })
                .collect();
            let want = b.iter().take_while(|c| c.is_ascii_digit()).count();
            assert_eq!(digit_run(&b), want, "{b:?}");
        }
        for t in ["", "1", "12345678", "123456789", "1234567.", "12345678901234567", "x1"] {
            assert_eq!(digit_run(t.as_bytes()), t.bytes().take_while(u8::is_ascii_digit).count(), "{t}");
        }
    }

    #[test]
    fn string_runs_eight_at_a_time_equal_byte_by_byte() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..100_000 {
            let len = (next() % 24) as usize;
            let b: Vec<u8> = (0..len)
                .map(|_| match next() % 10 {
                    0 => (next() % 256) as u8,
                    1 => [b'"', b'\\', 0x00, 0x1f, 0x20, 0x21, 0x5b, 0x5d, 0x80, 0xff][(next() % 10) as usize],
                    _ => b'a' + (next() % 26) as u8,
                })
                .collect();
            let want = b.iter().position(|&c| c == b'"' || c == b'\\' || c < 0x20).unwrap_or(b.len());
            assert_eq!(string_run(&b), want, "{b:?}");
        }
    }

    /// Invalid JSON the fast path must not accept (serde_json then rejects it).
    const INVALID: &[&[u8]] = &[
        br#"{"t":01}"#,
        br#"{"t":-01}"#,
        br#"{"t":+1}"#,
        br#"{"t":1.}"#,
        br#"{"t":.5}"#,
        br#"{"t":1e}"#,
        br#"{"t":1e+}"#,
        br#"{"t":--1}"#,
        br#"{"t":1-2}"#,
        b"{\"t\":\"a\tb\"}",
        b"{\"\xff\":1}",
        br#"{"t":0x10}"#,
    ];

    #[test]
    fn invalid_json_is_rejected_by_both_paths() {
        let mut cells = vec![Cell::Absent; 4];
        for msg in INVALID {
            assert!(serde_json::from_slice::<serde_json::Value>(msg).is_err(), "{}", String::from_utf8_lossy(msg));
        }
        for (msg, want) in [
            (&br#"{"t":18446744073709551615}"#[..], Cell::U(u64::MAX)),
            (br#"{"t":-9223372036854775808}"#, Cell::I(i64::MIN)),
            (br#"{"t":-0}"#, Cell::F(-0.0)),
            (br#"{"t":-12}"#, Cell::I(-12)),
            (&br#"{"t":0}"#[..], Cell::U(0)),
            (br#"{"t":-0.5e-3}"#, Cell::F(-0.5e-3)),
            (br#"{"t":1E2}"#, Cell::F(100.0)),
        ] {
            assert_eq!(decode(msg, &names(), &mut cells, None, None, 4, 10), Some(false));
            assert_eq!(cells[0], want);
        }
    }

    #[test]
    fn falls_back_on_anything_else() {
        let mut cells = vec![Cell::Absent; 4];
        // Integers beyond u64 / i64 go to serde_json (which reads them as floats), as before.
        for msg in [&br#"{"t":18446744073709551616}"#[..], br#"{"t":-9223372036854775809}"#] {
            assert_eq!(decode(msg, &names(), &mut cells, None, None, 4, 10), None);
        }
        for msg in [&br#"{ "t": 1 }"#[..], br#"{"t":"a\"b"}"#, br#"{"t":1}x"#, br#"{"t":{"a":1}}"#, b"{\"t\":1", b""]
            .into_iter()
            .chain(INVALID.iter().copied())
        {
            assert_eq!(decode(msg, &names(), &mut cells, None, None, 4, 10), None, "{}", String::from_utf8_lossy(msg));
        }
    }
}
