//! Quantiles by linear interpolation between order statistics — Hyndman & Fan (1996) type 7, numpy's default
//! (`numpy.quantile(x, p)`, `method="linear"`): with the sorted sample x₍₀₎ ≤ … ≤ x₍ₙ₋₁₎ and h = (n − 1)·p,
//! Q(p) = x₍⌊h⌋₎ + (h − ⌊h⌋)·(x₍⌊h⌋+1₎ − x₍⌊h⌋₎).
//!
//! docs/statistics.md "Percentiles": the paper's p-th percentile of 1/TTC is `quantile(p)`; of TM (which falls as danger grows)
//! it is `quantile(1 − p)`. That mapping is applied by the caller (`calibrate`), not here.

/// Why a quantile could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantileError {
    /// No values.
    #[error("quantile of an empty sample")]
    Empty,
    /// A value is NaN or infinite.
    #[error("quantile: value {value} at index {index} is not finite")]
    NotFinite {
        /// Position in the input.
        index: usize,
        /// The value.
        value: f64,
    },
    /// p outside [0, 1].
    #[error("quantile: probability {0} is outside [0, 1]")]
    Probability(f64),
}

/// Type-7 quantile of an unsorted sample (copies and sorts it).
pub fn quantile(x: &[f64], p: f64) -> Result<f64, QuantileError> {
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(QuantileError::NotFinite { index, value });
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    quantile_sorted(&s, p)
}

/// Type-7 quantile of an ascending, finite sample (not re-checked).
pub fn quantile_sorted(sorted: &[f64], p: f64) -> Result<f64, QuantileError> {
    if !(0.0..=1.0).contains(&p) {
        return Err(QuantileError::Probability(p));
    }
    let n = sorted.len();
    let (Some(&first), Some(&last)) = (sorted.first(), sorted.last()) else {
        return Err(QuantileError::Empty);
    };
    if n == 1 || p == 0.0 {
        return Ok(first);
    }
    if p == 1.0 {
        return Ok(last);
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor();
    let i = lo as usize;
    let frac = h - lo;
    let a = sorted[i.min(n - 1)];
    let b = sorted[(i + 1).min(n - 1)];
    // numpy's lerp: a + (b − a)·g, switching to b − (b − a)·(1 − g) for g ≥ 0.5 (same value to rounding).
    let d = b - a;
    Ok(if frac >= 0.5 { b - d * (1.0 - frac) } else { a + d * frac })
}

/// [`quantile_sorted`] of the values of `buf` without sorting them: the one or two order statistics it needs are
/// found by selection (O(n) instead of O(n log n); `buf` is reordered), and combined by the same arithmetic, so the
/// result is bit for bit that of sorting by `f64::total_cmp` first. For resampling loops over many values.
pub fn quantile_select(buf: &mut [f64], p: f64) -> Result<f64, QuantileError> {
    if !(0.0..=1.0).contains(&p) {
        return Err(QuantileError::Probability(p));
    }
    let n = buf.len();
    if n == 0 {
        return Err(QuantileError::Empty);
    }
    let nth = |buf: &mut [f64], k: usize| *buf.select_nth_unstable_by(k, f64::total_cmp).1;
    if n == 1 || p == 0.0 {
        return Ok(nth(buf, 0));
    }
    if p == 1.0 {
        return Ok(nth(buf, n - 1));
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor();
    let i = (lo as usize).min(n - 1);
    let frac = h - lo;
    let (_, &mut a, rest) = buf.select_nth_unstable_by(i, f64::total_cmp);
    let b = rest.iter().copied().min_by(f64::total_cmp).unwrap_or(a);
    let d = b - a;
    Ok(if frac >= 0.5 { b - d * (1.0 - frac) } else { a + d * frac })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn selection_equals_sorting_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [1usize, 2, 3, 10, 101, 1000] {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).chain([0.0, -0.0]).collect();
            let mut sorted = x.clone();
            sorted.sort_by(f64::total_cmp);
            for p in [0.0, 0.05, 0.1, 0.333, 0.5, 0.75, 0.95, 0.999, 1.0] {
                let mut buf = x.clone();
                let got = quantile_select(&mut buf, p).unwrap();
                assert_eq!(got.to_bits(), quantile_sorted(&sorted, p).unwrap().to_bits(), "n = {n}, p = {p}");
            }
        }
        assert_eq!(quantile_select(&mut [], 0.5), Err(QuantileError::Empty));
        assert_eq!(quantile_select(&mut [1.0], 1.5), Err(QuantileError::Probability(1.5)));
    }
    use serde::Deserialize;

    #[derive(Deserialize, schemars::JsonSchema)]
    struct Case {
        name: String,
        x: Vec<f64>,
        p: Vec<f64>,
        q: Vec<f64>,
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct Reference {
        quantiles: Vec<Case>,
    }

    /// numpy.quantile (numpy 2.4.6) values from `scripts/stats_reference.py` → fixtures/stats/reference.json.
    #[test]
    fn equals_numpy_quantile() {
        let r: Reference = serde_json::from_str(crate::stats::REFERENCE_JSON).unwrap();
        assert_eq!(r.quantiles.len(), 5);
        for c in &r.quantiles {
            for (&p, &want) in c.p.iter().zip(&c.q) {
                let got = quantile(&c.x, p).unwrap();
                assert!((got - want).abs() <= 1e-9, "{} p={p}: {got} vs numpy {want}", c.name);
            }
        }
    }

    #[test]
    fn hand_examples() {
        // h = 4·0.3 = 1.2 → 2 + 0.2·(3 − 2).
        assert!((quantile(&[5.0, 1.0, 4.0, 2.0, 3.0], 0.3).unwrap() - 2.2).abs() < 1e-15);
        assert_eq!(quantile(&[7.0], 0.95).unwrap(), 7.0);
    }

    #[test]
    fn errors() {
        assert_eq!(quantile(&[], 0.5), Err(QuantileError::Empty));
        assert!(matches!(quantile(&[1.0, f64::NAN], 0.5), Err(QuantileError::NotFinite { index: 1, .. })));
        assert_eq!(quantile(&[1.0], 1.5), Err(QuantileError::Probability(1.5)));
    }
}
