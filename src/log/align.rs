//! Aligning channels of different rates (SPEC: nearest sample within a tolerance, default 0.15 s,
//! `IngestSettings::align_tolerance_s`).

/// For each query time, the index of the nearest sample of `t` (sorted ascending) if it lies within `tol`;
/// ties go to the earlier sample. O(n + m) for sorted queries, still correct for unsorted ones.
pub fn nearest_within(t: &[f64], queries: &[f64], tol: f64) -> Vec<Option<usize>> {
    queries.iter().map(|&q| nearest_one(t, q, tol)).collect()
}

/// The index of the sample of `t` (sorted ascending) nearest to `q`, if within `tol`.
pub fn nearest_one(t: &[f64], q: f64, tol: f64) -> Option<usize> {
    if t.is_empty() || !q.is_finite() {
        return None;
    }
    let k = t.partition_point(|&x| x < q);
    let mut best: Option<(f64, usize)> = None;
    for i in [k.wrapping_sub(1), k] {
        if let Some(&x) = t.get(i) {
            let d = (x - q).abs();
            if d <= tol && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, i));
            }
        }
    }
    best.map(|(_, i)| i)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn nearest_with_tolerance() {
        let t = [0.0, 0.1, 0.2, 0.5];
        assert_eq!(
            nearest_within(&t, &[0.04, 0.06, 0.35, 0.36, 0.9, -0.1], 0.15),
            vec![Some(0), Some(1), Some(2), Some(3), None, Some(0)]
        );
        assert_eq!(nearest_one(&t, 0.05, 0.15), Some(0), "tie goes to the earlier sample");
        assert_eq!(nearest_one(&[], 0.0, 1.0), None);
        assert_eq!(nearest_one(&t, f64::NAN, 1.0), None);
    }
}
