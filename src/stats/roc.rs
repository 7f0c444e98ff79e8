//! ROC helpers: a point (FPR, TPR) and the area under the curve by the trapezoid rule.
//!
//! AUC = Σ (f_{k+1} − f_k)·(t_{k+1} + t_k)/2 over the points sorted by (FPR, TPR) with (0, 0) and (1, 1) added;
//! for a detector "score ≤ θ" swept over every observed score this equals the Mann–Whitney probability
//! P(s_dangerous < s_normal) + P(tie)/2.

use serde::{Deserialize, Serialize};

/// One ROC operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RocPoint {
    /// False-positive rate FP/(FP + TN).
    pub fpr: f64,
    /// True-positive rate TP/(TP + FN).
    pub tpr: f64,
}

/// Trapezoid AUC of the given points (any order, duplicates allowed); non-finite points are ignored.
pub fn auc_trapezoid(points: &[RocPoint]) -> f64 {
    sorted_with_ends(points).windows(2).map(|w| (w[1].0 - w[0].0) * (w[1].1 + w[0].1) / 2.0).sum()
}

/// The points sorted by (FPR, TPR) with (0, 0) and (1, 1) added, non-finite ones dropped.
fn sorted_with_ends(points: &[RocPoint]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.fpr.is_finite() && p.tpr.is_finite())
        .map(|p| (p.fpr, p.tpr))
        .chain([(0.0, 0.0), (1.0, 1.0)])
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    pts
}

/// Partial AUC over FPR ∈ [0, `max_fpr`]: the trapezoid area of the same curve as [`auc_trapezoid`], the
/// segment crossing `max_fpr` cut there by linear interpolation (unnormalised: at most `max_fpr`; a chance
/// curve has `max_fpr`²/2).
pub fn partial_auc_trapezoid(points: &[RocPoint], max_fpr: f64) -> f64 {
    let pts = sorted_with_ends(points);
    let mut area = 0.0;
    for w in pts.windows(2) {
        let ((f0, t0), (f1, t1)) = (w[0], w[1]);
        if f0 >= max_fpr {
            break;
        }
        if f1 <= max_fpr {
            area += (f1 - f0) * (t0 + t1) / 2.0;
        } else {
            let t = t0 + (t1 - t0) * (max_fpr - f0) / (f1 - f0);
            area += (max_fpr - f0) * (t0 + t) / 2.0;
        }
    }
    area
}

/// TPR of the curve at FPR `f`: the TPR at the curve's largest FPR ≤ f (the highest TPR there; (0, 0) is on
/// every curve), a step function of f.
pub fn tpr_at_fpr(points: &[RocPoint], f: f64) -> f64 {
    points
        .iter()
        .filter(|p| p.fpr.is_finite() && p.tpr.is_finite() && p.fpr <= f + 1e-12)
        .map(|p| p.tpr)
        .fold(0.0, f64::max)
}

/// ROC of "alarm when score ≤ θ" for θ over every distinct finite score (ascending), with TPR over `dangerous`
/// and FPR over `normal` scores. Returns (θ, point) pairs; +∞/NaN scores never alarm.
pub fn score_roc(dangerous: &[f64], normal: &[f64]) -> Vec<(f64, RocPoint)> {
    let mut thr: Vec<f64> = dangerous.iter().chain(normal).copied().filter(|v| v.is_finite()).collect();
    thr.sort_by(f64::total_cmp);
    thr.dedup();
    let rate = |s: &[f64], th: f64| {
        if s.is_empty() { 0.0 } else { s.iter().filter(|&&v| v <= th).count() as f64 / s.len() as f64 }
    };
    thr.into_iter().map(|th| (th, RocPoint { fpr: rate(normal, th), tpr: rate(dangerous, th) })).collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Deserialize, schemars::JsonSchema)]
    struct PointsCase {
        name: String,
        points: Vec<[f64; 2]>,
        auc: f64,
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct ScoreCase {
        name: String,
        dangerous: Vec<f64>,
        normal: Vec<f64>,
        auc: f64,
    }
    #[derive(Deserialize, schemars::JsonSchema)]
    struct Reference {
        auc_points: Vec<PointsCase>,
        score_auc: Vec<ScoreCase>,
    }

    /// numpy.trapezoid and scipy.stats.mannwhitneyu values (scripts/stats_reference.py).
    #[test]
    fn partial_auc_and_tpr_at_fpr_by_hand() {
        let p = |fpr, tpr| RocPoint { fpr, tpr };
        // Chance diagonal: pAUC(0.2) = 0.02; a perfect curve: 0.2.
        assert!((partial_auc_trapezoid(&[], 0.2) - 0.02).abs() < 1e-15);
        assert!((partial_auc_trapezoid(&[p(0.0, 1.0)], 0.2) - 0.2).abs() < 1e-15);
        // (0,0)-(0.1,0.5)-(0.3,0.7)-(1,1): 0.1·0.25 + 0.1·(0.5 + 0.6)/2 = 0.08 up to 0.2; full = auc_trapezoid.
        let c = [p(0.1, 0.5), p(0.3, 0.7)];
        assert!((partial_auc_trapezoid(&c, 0.2) - 0.08).abs() < 1e-15);
        assert!((partial_auc_trapezoid(&c, 1.0) - auc_trapezoid(&c)).abs() < 1e-15);
        assert_eq!(tpr_at_fpr(&c, 0.05), 0.0);
        assert_eq!(tpr_at_fpr(&c, 0.1), 0.5);
        assert_eq!(tpr_at_fpr(&c, 0.29), 0.5);
        assert_eq!(tpr_at_fpr(&[p(0.0, 0.3), p(0.0, 0.4)], 0.0), 0.4);
    }

    #[test]
    fn equals_numpy_trapezoid_and_mann_whitney() {
        let r: Reference = serde_json::from_str(crate::stats::REFERENCE_JSON).unwrap();
        for c in &r.auc_points {
            let pts: Vec<RocPoint> = c.points.iter().map(|p| RocPoint { fpr: p[0], tpr: p[1] }).collect();
            let got = auc_trapezoid(&pts);
            assert!((got - c.auc).abs() <= 1e-9, "{}: {got} vs {}", c.name, c.auc);
        }
        for c in &r.score_auc {
            let pts: Vec<RocPoint> = score_roc(&c.dangerous, &c.normal).into_iter().map(|(_, p)| p).collect();
            let got = auc_trapezoid(&pts);
            assert!((got - c.auc).abs() <= 1e-9, "{}: {got} vs Mann–Whitney {}", c.name, c.auc);
        }
    }
}
