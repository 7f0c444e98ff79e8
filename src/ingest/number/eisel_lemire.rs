//! Decimal to binary: a JSON number's digits gathered while it is scanned, then converted to the nearest
//! `f64` by the Eisel–Lemire algorithm (D. Lemire, "Number parsing at a gigabyte per second", Software:
//! Practice and Experience 51(8), 2021, section 5; the method of Rust's `str::parse` and of `fast-float2`).
//!
//! The JSON fast path (`ingest::mcap::decode::json`) reads a number's digits once, eight at a time, into a decimal
//! significand `w` (at most 19 digits, so exact in a `u64`) and a power of ten `q`; [`to_f64`] then needs one
//! or two 64 × 64-bit products with a 128-bit power of five ([`super::pow5`]). Where the algorithm cannot
//! decide the rounding from those bits, or `q` is outside the table, or the value would be subnormal,
//! [`to_f64`] returns `None` and the caller converts the number's text with `fast-float2` instead: the
//! result is always the correctly rounded `f64` (tests compare with `str::parse` on millions of numbers).

use super::pow5::{POW5, Q_MAX, Q_MIN};

/// Explicit mantissa bits of an `f64`.
const MANTISSA_BITS: i32 = 52;
/// Exponent bias of an `f64`.
const MINIMUM_EXPONENT: i32 = -1023;
/// Biased exponent of infinity.
const INFINITE_POWER: i32 = 0x7ff;
/// The powers of ten for which a product ending in all ones can still be decided (the paper, section 8).
const SAFE_Q: std::ops::RangeInclusive<i32> = -27..=55;
/// The powers of ten for which a decimal can lie exactly halfway between two doubles (the paper, section 7).
const ROUND_TO_EVEN_Q: std::ops::RangeInclusive<i32> = -4..=23;

/// The most digits [`to_f64`] takes: every 19-digit decimal fits a `u64`.
pub(crate) const MAX_DIGITS: usize = 19;

/// `w · 10^q` rounded to the nearest `f64` (ties to even), `w` non-zero; `None` where the caller must use a
/// full conversion (see the module docs).
#[inline]
pub(crate) fn to_f64(w: u64, q: i32) -> Option<f64> {
    if w == 0 || !(Q_MIN..=Q_MAX).contains(&q) {
        return None;
    }
    let lz = w.leading_zeros();
    let w = w << lz;
    let (hi5, lo5) = POW5[(q - Q_MIN) as usize];
    // The upper 64 bits of w · 5^q; the second product only when the first leaves the needed bits unsure.
    let wide = u128::from(w) * u128::from(hi5);
    let (mut lo, mut hi) = (wide as u64, (wide >> 64) as u64);
    let mask = u64::MAX >> (MANTISSA_BITS + 3);
    if hi & mask == mask {
        let second_hi = ((u128::from(w) * u128::from(lo5)) >> 64) as u64;
        lo = lo.wrapping_add(second_hi);
        if second_hi > lo {
            hi += 1;
        }
    }
    if lo == u64::MAX && !SAFE_Q.contains(&q) {
        return None;
    }
    let upper = (hi >> 63) as i32;
    let shift = upper + 64 - MANTISSA_BITS - 3;
    let mut mantissa = hi >> shift;
    // floor(log2(10^q)) + 63, as the paper's `(152170 + 65536) · q >> 16`.
    let power = ((q.wrapping_mul(152_170 + 65_536)) >> 16) + 63;
    let mut power2 = power + upper - lz as i32 - MINIMUM_EXPONENT;
    if power2 <= 0 {
        // Subnormal: rare enough to leave to the full conversion.
        return None;
    }
    // Exactly halfway between two doubles: round to even, not up.
    if lo <= 1 && ROUND_TO_EVEN_Q.contains(&q) && mantissa & 3 == 1 && (mantissa << shift) == hi {
        mantissa &= !1;
    }
    mantissa += mantissa & 1;
    mantissa >>= 1;
    if mantissa >= (2 << MANTISSA_BITS) {
        mantissa = 1 << MANTISSA_BITS;
        power2 += 1;
    }
    mantissa &= !(1 << MANTISSA_BITS);
    if power2 >= INFINITE_POWER {
        return None;
    }
    Some(f64::from_bits(mantissa | ((power2 as u64) << MANTISSA_BITS)))
}

/// The eight ASCII digits of `chunk` (first digit in the lowest byte) as a number: pairs, then fours, then
/// the eight, by three multiplications (the paper, section 6).
#[inline]
pub(crate) fn eight_digits(chunk: u64) -> u64 {
    let v = chunk.wrapping_sub(0x3030_3030_3030_3030);
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    let a = (v & 0x0000_00ff_0000_00ff).wrapping_mul(100 + (1_000_000 << 32));
    let b = ((v >> 16) & 0x0000_00ff_0000_00ff).wrapping_mul(1 + (10_000 << 32));
    a.wrapping_add(b) >> 32
}

/// The first `k` (1..=7) ASCII digits of `chunk` as a number: they are moved to the top of the word, below
/// zeros, and read as eight.
#[inline]
pub(crate) fn first_digits(chunk: u64, k: u32) -> u64 {
    debug_assert!((1..8).contains(&k));
    let zeros = 0x3030_3030_3030_3030u64;
    let shift = 8 * (8 - k);
    eight_digits((chunk << shift) | (zeros >> (64 - shift)))
}

/// `10^k` for `k` in 0..8.
pub(crate) const POW10: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    use crate::ingest::test_util::xorshift;

    /// The reference: the standard library's correctly rounded conversion of the same decimal.
    fn reference(w: u64, q: i32) -> f64 {
        format!("{w}e{q}").parse().unwrap()
    }

    #[test]
    fn digits_eight_and_fewer_equal_their_value() {
        let mut next = xorshift(0x1234_5678_9abc_def1);
        for _ in 0..100_000 {
            let n = next() % 100_000_000;
            let text = format!("{n:08}");
            let chunk = u64::from_le_bytes(text.as_bytes().try_into().unwrap());
            assert_eq!(eight_digits(chunk), n, "{text}");
            for k in 1..8u32 {
                // The first k digits followed by any bytes.
                let junk = (next() & !((1u64 << (8 * k)) - 1)) | (chunk & ((1u64 << (8 * k)) - 1));
                assert_eq!(first_digits(junk, k), text[..k as usize].parse::<u64>().unwrap(), "{text} {k}");
            }
        }
    }

    #[test]
    fn table_powers_are_normalised_and_five_apart() {
        for (i, &(hi, _)) in POW5.iter().enumerate() {
            assert!(hi >> 63 == 1, "entry {i}");
            if i > 0 {
                // 5^(q+1) / 5^q = 5 = 1.25 · 4: the normalised high words differ by 1.25 or 1.25 / 2.
                let r = hi as f64 / POW5[i - 1].0 as f64;
                assert!((r - 1.25).abs() < 1e-12 || (r - 0.625).abs() < 1e-12, "entry {i}: {r}");
            }
        }
        // Exact powers for q >= 0: 5^27 < 2^64 fills the high word after the shift.
        assert_eq!(POW5[(27 - Q_MIN) as usize].0, 5u64.pow(27) << 5u64.pow(27).leading_zeros());
    }

    #[test]
    fn conversion_equals_std_on_shortest_and_random_decimals() {
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
        let mut decided = 0;
        let n = 400_000;
        for i in 0..n {
            // Shortest round-trip decimals of random doubles across the range ndrisk meets (Display, as the
            // writers print them), and random digit strings of 1..=19 digits with random exponents.
            let (w, q) = if i % 2 == 0 {
                let x = f64::from_bits(next() >> 2 | 0x3e00_0000_0000_0000) * [1.0, 1e6, 1e-6, 1e12][i % 4];
                let s = format!("{x:e}");
                let (m, e) = s.split_once('e').unwrap();
                let (a, b) = m.split_once('.').unwrap_or((m, ""));
                let w: u64 = format!("{a}{b}").parse().unwrap();
                (w, e.parse::<i32>().unwrap() - b.len() as i32)
            } else {
                let digits = 1 + (next() % 19) as u32;
                let w = next() % 10u64.pow(digits).max(2);
                (w.max(1), (next() % 140) as i32 - 70)
            };
            if let Some(x) = to_f64(w, q) {
                decided += 1;
                assert_eq!(x.to_bits(), reference(w, q).to_bits(), "{w}e{q}");
            }
        }
        // The conversion declines only outside the table and for rare unsure products.
        assert!(decided > n * 9 / 10, "decided {decided} of {n}");
    }

    #[test]
    fn halfway_cases_round_to_even() {
        // 2^53 + 1 and 2^53 + 3 lie halfway between doubles (ties to even: 2^53 and 2^53 + 4), as do
        // 2^52 + 1.5 and 2^52 + 2.5; then just below and above such a point, and the edges of the table.
        for (w, q) in [
            (9_007_199_254_740_993u64, 0),
            (9_007_199_254_740_995, 0),
            (45_035_996_273_704_975, -1),
            (45_035_996_273_704_985, -1),
            (450_359_962_737_049_749, -2),
            (450_359_962_737_049_751, -2),
            (1, Q_MIN),
            (1, Q_MAX),
        ] {
            assert_eq!(to_f64(w, q).map(f64::to_bits), Some(reference(w, q).to_bits()), "{w}e{q}");
        }
        assert_eq!(to_f64(1, Q_MAX + 1), None);
        assert_eq!(to_f64(1, Q_MIN - 1), None);
        assert_eq!(to_f64(0, 0), None);
    }
}
