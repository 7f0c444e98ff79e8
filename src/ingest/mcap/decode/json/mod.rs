//! Fast path for decoding the compact JSON objects ndrisk itself writes to MCAP (no whitespace, no escapes):
//! a number's digits are gathered once, eight at a time, and converted by [`to_f64`](crate::ingest::number::to_f64) (Eisel–Lemire,
//! correctly rounded, so still bit-exact; `fast-float2` where it declines); the key a message is expected to
//! have next is compared in place as one masked word, any other is scanned and looked up. Anything unexpected returns `None` and the caller falls back to the general serde_json decoder, so foreign
//! or hand-written JSON is still read — this only makes the common case fast. What it accepts is strict JSON
//! (numbers by the JSON grammar, no control characters in strings, UTF-8 keys and strings); everything else
//! goes to serde_json, which rejects invalid JSON such as `01`.

use crate::ingest::columns::{Cell, class_bytes, class_fast};
use crate::ingest::number::{MAX_DIGITS, POW10, eight_digits, first_digits, to_f64};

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
    /// The digits at the cursor, eight at a time, appended to the decimal `w` (wrapping: the caller counts
    /// the digits and uses `w` only for at most [`MAX_DIGITS`]); returns the new `w` and the digit count.
    #[inline(always)]
    fn digits(&mut self, mut w: u64) -> (u64, usize) {
        let from = self.i;
        while let Some(chunk) = self.b.get(self.i..self.i + 8).and_then(|c| <[u8; 8]>::try_from(c).ok()) {
            let x = u64::from_le_bytes(chunk);
            let k = not_digit(x).trailing_zeros() / 8;
            if k == 8 {
                w = w.wrapping_mul(100_000_000).wrapping_add(eight_digits(x));
                self.i += 8;
                continue;
            }
            if k > 0 {
                w = w.wrapping_mul(POW10[k as usize]).wrapping_add(first_digits(x, k));
                self.i += k as usize;
            }
            return (w, self.i - from);
        }
        while let Some(&c) = self.b.get(self.i).filter(|c| c.is_ascii_digit()) {
            w = w.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
            self.i += 1;
        }
        (w, self.i - from)
    }

    /// A number in the strict JSON grammar `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`, read once: its
    /// digits are gathered while scanned and converted by [`to_f64`] (the text by `fast-float2`
    /// where that declines); `None` for anything else (`01`, `+1`, `1.`, `.5`, `1e`) and for integers beyond
    /// `u64` / `i64` (serde_json reads those).
    fn number(&mut self) -> Option<Cell> {
        let start = self.i;
        let neg = self.eat(b'-').is_some();
        let first = self.i;
        let (mut w, int_digits) = self.digits(0);
        // No digit, or a leading zero followed by digits (`01`), is not JSON.
        if int_digits == 0 || (int_digits > 1 && self.b[first] == b'0') {
            return None;
        }
        let mut n = int_digits;
        let mut q: i64 = 0;
        let mut float = false;
        if self.eat(b'.').is_some() {
            float = true;
            let (w2, frac) = self.digits(w);
            if frac == 0 {
                return None;
            }
            (w, n, q) = (w2, n + frac, -(frac as i64));
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            float = true;
            self.i += 1;
            let exp_neg = match self.peek() {
                Some(b'-') => {
                    self.i += 1;
                    true
                }
                Some(b'+') => {
                    self.i += 1;
                    false
                }
                _ => false,
            };
            let mut e: i64 = 0;
            let from = self.i;
            while let Some(&c) = self.b.get(self.i).filter(|c| c.is_ascii_digit()) {
                // Saturated far beyond any double's range (the text conversion then gives 0 or infinity).
                e = (e * 10 + i64::from(c - b'0')).min(1 << 20);
                self.i += 1;
            }
            if self.i == from {
                return None;
            }
            q += if exp_neg { -e } else { e };
        }
        let text = &self.b[start..self.i];
        if !float {
            // serde_json's convention: non-negative integers are u64, negative ones i64; "-0" is a float.
            let x = if n <= MAX_DIGITS { w } else { checked_integer(&self.b[first..self.i])? };
            return match (neg, x) {
                (true, 0) => Some(Cell::F(-0.0)),
                (true, x) => 0i64.checked_sub_unsigned(x).map(Cell::I),
                (false, x) => Some(Cell::U(x)),
            };
        }
        let fast = if n <= MAX_DIGITS && w == 0 {
            Some(0.0)
        } else if n <= MAX_DIGITS {
            i32::try_from(q).ok().and_then(|q| to_f64(w, q))
        } else {
            None
        };
        match fast {
            Some(x) => Some(Cell::F(if neg { -x } else { x })),
            None => fast_float2::parse::<f64, _>(text).ok().map(Cell::F),
        }
    }
    fn literal(&mut self, word: &[u8]) -> Option<()> {
        let end = self.i + word.len();
        (self.b.get(self.i..end)? == word).then(|| self.i = end)
    }
    fn value(&mut self) -> Option<Cell> {
        match self.peek()? {
            b'"' => {
                let b = self.string()?;
                // A class name (ASCII) without the UTF-8 check; any other string is checked.
                if let Some(c) = class_bytes(b) {
                    return Some(Cell::Class(c));
                }
                let s = std::str::from_utf8(b).ok()?;
                // `Cell::of_text` written out: calling it here made the compiler lay out `object` with 1.8 % more
                // instructions per byte (cachegrind), though the call is rarely reached.
                Some(class_fast(s).map_or_else(|| Cell::S(Box::new(s.to_string())), Cell::Class))
            }
            b'n' => self.literal(b"null").map(|()| Cell::Null),
            b't' => self.literal(b"true").map(|()| Cell::B(true)),
            b'f' => self.literal(b"false").map(|()| Cell::B(false)),
            b'-' | b'0'..=b'9' => self.number(),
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

/// Marks (the top bit of each byte) the bytes of `x` that are not ASCII digits: a byte `c` is a digit when
/// both `c & 0xf0` and `(c + 6) & 0xf0` are `0x30`; a carry out of `c + 6` (only for `c >= 0xfa`, not a digit)
/// can only spoil the bytes after it, so the lowest mark is the first byte that is not a digit.
#[inline]
fn not_digit(x: u64) -> u64 {
    const HI: u64 = 0xf0f0_f0f0_f0f0_f0f0;
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    const SIX: u64 = 0x0606_0606_0606_0606;
    ((x & HI) ^ ZEROS) | ((x.wrapping_add(SIX) & HI) ^ ZEROS)
}

/// The value of more than [`MAX_DIGITS`] decimal digits, `None` beyond `u64`.
fn checked_integer(digits: &[u8]) -> Option<u64> {
    digits.iter().try_fold(0u64, |x, &d| x.checked_mul(10)?.checked_add(u64::from(d - b'0')))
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

/// The column of `key`: `names` holds each name once, so the search may start at `hint` (the name after the
/// last key matched: messages list their fields in the same order) and wrap around; `hint` moves past a match.
fn slot(names: &[(String, usize)], key: &[u8], hint: &mut usize) -> Option<usize> {
    let (before, after) = names.split_at((*hint).min(names.len()));
    let start = before.len();
    let at = after.iter().position(|(n, _)| same(n.as_bytes(), key)).map(|p| start + p);
    let at = at.or_else(|| before.iter().position(|(n, _)| same(n.as_bytes(), key)))?;
    *hint = at + 1;
    Some(names[at].1)
}

/// A name, its closing quote and the colon as one little-endian word with the mask of its bytes, for names of
/// at most six bytes (mask 0: a longer name, compared by [`same`]).
pub(crate) type KeyWord = (u64, u64);

/// The key at the cursor when it is `names[hint]` (the usual case: messages list their fields in the same
/// order), compared in place with the colon after it: the quote, then the name, closing quote and colon as one
/// masked word (or by [`same`]). Only with `words` (see [`key_words`]). Returns the key and its column, the
/// cursor after the colon; `hint` moves past it.
#[inline]
fn predicted<'a>(
    s: &mut Scan<'a>,
    names: &[(String, usize)],
    words: Option<&[KeyWord]>,
    hint: &mut usize,
) -> Option<(&'a [u8], usize)> {
    let (name, col) = names.get(*hint)?;
    let (mask, word) = *words?.get(*hint)?;
    let n = name.len();
    let b: &'a [u8] = s.b;
    if b.get(s.i) != Some(&b'"') {
        return None;
    }
    let after = s.i + 1;
    let hit = match b.get(after..after + 8) {
        Some(chunk) if mask != 0 => u64::from_le_bytes(chunk.try_into().ok()?) & mask == word,
        _ => b.get(after + n..after + n + 2) == Some(b"\":") && same(b.get(after..after + n)?, name.as_bytes()),
    };
    if !hit {
        return None;
    }
    s.i = after + n + 2;
    *hint += 1;
    Some((&b[after..after + n], *col))
}

/// One object into `cells`; with `array`, the objects of that field go to `rows` (`width` cells each).
fn object(
    s: &mut Scan<'_>,
    names: &[(String, usize)],
    words: Option<&[KeyWord]>,
    cells: &mut [Cell],
    mut targets: Option<(&str, &mut Vec<Cell>)>,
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
        let (key, k) = match predicted(s, names, words, &mut hint) {
            Some((key, k)) => (key, Some(k)),
            None => {
                let key = s.string()?;
                let k = slot(names, key, &mut hint);
                // A key equal to a known name is UTF-8; any other is checked.
                if k.is_none() {
                    std::str::from_utf8(key).ok()?;
                }
                s.eat(b':')?;
                (key, k)
            }
        };
        if let Some((_, rows)) = targets.as_mut().filter(|(a, _)| same(a.as_bytes(), key)) {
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
                    object(s, names, words, &mut rows[start..], None, width, 0)?;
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

/// The [`KeyWord`]s of `names` for [`decode`]; `None` when a name holds a character a JSON string must
/// escape (`"`, `\\`, control characters): matched in place, such a name would accept invalid JSON.
pub(crate) fn key_words(names: &[(String, usize)]) -> Option<Vec<KeyWord>> {
    let word = |n: &[u8]| {
        if n.len() > 6 {
            return (0, 0);
        }
        let mut b = [0u8; 8];
        b[..n.len()].copy_from_slice(n);
        b[n.len()..n.len() + 2].copy_from_slice(b"\":");
        let mask = u64::MAX >> (8 * (6 - n.len()));
        (mask, u64::from_le_bytes(b))
    };
    names.iter().map(|(n, _)| (string_run(n.as_bytes()) == n.len()).then(|| word(n.as_bytes()))).collect()
}

/// Decodes a whole message (`names`: each name once, `words` from [`key_words`]; `targets`: the array
/// field's name and the flat rows of its objects); `None` when it is not in the compact form, or has more than `max_rows` targets
/// (the caller then uses serde_json, which reports the latter). On `None`, `cells` and `rows` may hold partial
/// data and must be reset by the caller.
pub(crate) fn decode(
    data: &[u8],
    names: &[(String, usize)],
    words: Option<&[KeyWord]>,
    cells: &mut [Cell],
    targets: Option<(&str, &mut Vec<Cell>)>,
    width: usize,
    max_rows: usize,
) -> Option<bool> {
    let mut s = Scan { b: data, i: 0 };
    let had = object(&mut s, names, words, cells, targets, width, max_rows)?;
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
        let had =
            decode(msg, &names(), key_words(&names()).as_deref(), &mut cells, Some(("targets", &mut rows)), 4, 10)
                .unwrap();
        assert!(had);
        assert_eq!(cells[0], Cell::F(1.5));
        assert_eq!(rows.len(), 8);
        assert_eq!(rows[1], Cell::U(3));
        assert_eq!(rows[2], Cell::Class(crate::ingest::TargetClass::Car));
        assert!(matches!(rows[3], Cell::F(x) if x == 0.0 && x.is_sign_negative()));
        assert_eq!(rows[5], Cell::I(-4));
        assert_eq!(rows[6], Cell::S(Box::new("Lorry".into())));
        assert_eq!(rows[7], Cell::Null);
    }

    #[test]
    fn keys_in_any_order_find_their_column() {
        let want = [Cell::F(1.5), Cell::U(3), Cell::Class(crate::ingest::TargetClass::Car), Cell::I(-2)];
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
                assert_eq!(
                    decode(msg.as_bytes(), &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10),
                    Some(false),
                    "{msg}"
                );
                assert_eq!(cells, want, "{msg}");
            }
        }
        // A key given twice: the last value.
        let mut cells = vec![Cell::Absent; 4];
        assert_eq!(
            decode(br#"{"dx":1,"t":2,"dx":3}"#, &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10),
            Some(false)
        );
        assert_eq!((&cells[0], &cells[3]), (&Cell::U(2), &Cell::U(3)));
    }

    #[test]
    fn keys_matched_in_place_are_valid_json_strings() {
        // A name holding a quote or a backslash: the in-place match must not accept the invalid `"a"b"`, and
        // the escaped form is serde_json's.
        for name in ["a\"b", "a\\b", "a\tb"] {
            let names = vec![(name.to_string(), 0)];
            assert_eq!(key_words(&names), None, "{name}");
            let mut cells = vec![Cell::Absent; 1];
            let raw = format!("{{\"{name}\":1}}");
            assert_eq!(
                decode(raw.as_bytes(), &names, key_words(&names).as_deref(), &mut cells, None, 1, 10),
                None,
                "{raw}"
            );
            let escaped = format!("{{{}:1}}", serde_json::to_string(name).unwrap());
            assert_eq!(
                decode(escaped.as_bytes(), &names, key_words(&names).as_deref(), &mut cells, None, 1, 10),
                None,
                "{escaped}"
            );
            assert!(serde_json::from_str::<serde_json::Value>(&escaped).is_ok());
        }
        // Names longer than a word, and keys near the message's end (fewer than eight bytes left).
        let names = vec![("yaw_rate_x".to_string(), 0), ("yaw_rate".to_string(), 1), ("e".to_string(), 2)];
        let mut cells = vec![Cell::Absent; 3];
        let msg = br#"{"yaw_rate_x":1,"yaw_rate":2,"e":3}"#;
        assert_eq!(decode(msg, &names, key_words(&names).as_deref(), &mut cells, None, 3, 10), Some(false));
        assert_eq!(cells, [Cell::U(1), Cell::U(2), Cell::U(3)]);
        let msg = br#"{"yaw_rate":2,"yaw_rate_x":1,"e":3,"yaw_rate_":4}"#;
        assert_eq!(decode(msg, &names, key_words(&names).as_deref(), &mut cells, None, 3, 10), Some(false));
        assert_eq!(cells, [Cell::U(1), Cell::U(2), Cell::U(3)]);
        // In order, out of order, and a name that is a prefix of the key.
        let names = vec![("d".to_string(), 0), ("dx".to_string(), 1)];
        let mut cells = vec![Cell::Absent; 2];
        for (msg, want) in
            [(r#"{"d":1,"dx":2}"#, [1, 2]), (r#"{"dx":2,"d":1}"#, [1, 2]), (r#"{"dx":3,"dx":4}"#, [0, 4])]
        {
            cells.iter_mut().for_each(|c| *c = Cell::Absent);
            assert_eq!(
                decode(msg.as_bytes(), &names, key_words(&names).as_deref(), &mut cells, None, 2, 10),
                Some(false),
                "{msg}"
            );
            let got: Vec<u64> = cells.iter().map(|c| if let Cell::U(x) = c { *x } else { 0 }).collect();
            assert_eq!(got, want, "{msg}");
        }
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
    fn digits_eight_at_a_time_equal_byte_by_byte() {
        let mut next = crate::ingest::test_util::xorshift(0x9E37_79B9_7F4A_7C15u64);
        let check = |b: &[u8]| {
            let run = b.iter().take_while(|c| c.is_ascii_digit()).count();
            let mut s = Scan { b, i: 0 };
            let (w, n) = s.digits(7);
            assert_eq!((n, s.i), (run, run), "{b:?}");
            if run < MAX_DIGITS {
                let want: u64 = format!("7{}", std::str::from_utf8(&b[..run]).unwrap()).parse().unwrap();
                assert_eq!(w, want, "{b:?}");
            }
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
            check(&b);
        }
        for t in ["", "1", "12345678", "123456789", "1234567.", "12345678901234567", "x1"] {
            check(t.as_bytes());
        }
    }

    #[test]
    fn string_runs_eight_at_a_time_equal_byte_by_byte() {
        let mut next = crate::ingest::test_util::xorshift(0x2545_F491_4F6C_DD1Du64);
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

    /// Numbers as the writers print them (Rust's `Display` and `{:e}`, serde_json's shortest form) and as
    /// random digit strings decode to the correctly rounded double of their text (`str::parse`).
    #[test]
    fn numbers_equal_the_correctly_rounded_value_of_their_text() {
        let mut next = crate::ingest::test_util::xorshift(0x2545_F491_4F6C_DD1Du64);
        let mut cells = vec![Cell::Absent; 4];
        for i in 0..200_000 {
            let x = f64::from_bits(next());
            let text = match i % 5 {
                _ if !x.is_finite() => continue,
                0 => format!("{x}"),
                1 => format!("{x:e}"),
                2 => serde_json::to_string(&x).unwrap(),
                3 => format!("{}", (x.abs().log2() as i64 % 60) as f64 / 7.0 + (next() % 1000) as f64 / 64.0),
                _ => {
                    let int = next() % 10u64.pow((next() % 12) as u32 + 1);
                    let frac: String = (0..next() % 24).map(|_| char::from(b'0' + (next() % 10) as u8)).collect();
                    let frac = if frac.is_empty() { String::new() } else { format!(".{frac}") };
                    let exp = if next() % 3 == 0 { format!("e{}", (next() % 80) as i64 - 40) } else { String::new() };
                    let sign = if next() % 2 == 0 { "-" } else { "" };
                    format!("{sign}{int}{frac}{exp}")
                }
            };
            let msg = format!("{{\"t\":{text}}}");
            cells[0] = Cell::Absent;
            let got = decode(msg.as_bytes(), &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10);
            let want = if text.contains(['.', 'e', 'E']) || text == "-0" {
                Cell::F(text.parse().unwrap())
            } else if let Ok(x) = text.parse::<u64>() {
                Cell::U(x)
            } else if let Ok(x) = text.parse::<i64>() {
                Cell::I(x)
            } else {
                // Integers beyond u64 / i64 are serde_json's (it reads them as floats).
                assert_eq!(got, None, "{msg}");
                continue;
            };
            assert_eq!(got, Some(false), "{msg}");
            match (&cells[0], &want) {
                (Cell::F(a), Cell::F(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{msg}"),
                (a, b) => assert_eq!(a, b, "{msg}"),
            }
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
            assert_eq!(decode(msg, &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10), Some(false));
            assert_eq!(cells[0], want);
        }
    }

    #[test]
    fn falls_back_on_anything_else() {
        let mut cells = vec![Cell::Absent; 4];
        // Integers beyond u64 / i64 go to serde_json (which reads them as floats).
        for msg in [&br#"{"t":18446744073709551616}"#[..], br#"{"t":-9223372036854775809}"#] {
            assert_eq!(decode(msg, &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10), None);
        }
        for msg in [&br#"{ "t": 1 }"#[..], br#"{"t":"a\"b"}"#, br#"{"t":1}x"#, br#"{"t":{"a":1}}"#, b"{\"t\":1", b""]
            .into_iter()
            .chain(INVALID.iter().copied())
        {
            assert_eq!(
                decode(msg, &names(), key_words(&names()).as_deref(), &mut cells, None, 4, 10),
                None,
                "{}",
                String::from_utf8_lossy(msg)
            );
        }
    }
}
