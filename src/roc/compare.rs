//! What is tested on a set of curves: AUCs and partial AUCs with cluster-bootstrap CIs, the calibrated
//! operating points, paired DeLong tests (plain and cluster-robust) with a cluster-bootstrap CI of each AUC
//! difference, and the containment band of TPR_risk − TPR_ttc (docs/statistics.md).
//!
//! One cluster bootstrap serves all of it: the clusters (`[roc] cluster_by`) are resampled with replacement,
//! every case of a drawn cluster enters with its labels (so the numbers of dangerous and normal cases vary), and
//! every statistic is recomputed from the case multiplicities. A replicate without a dangerous or without a
//! normal case is dropped.

use super::curves::{CaseScore, Curve};
use super::delong::{self, DelongStatus};
use super::{DelongComparison, DetectorSummary, OperatingPoint, RocSettings};
use crate::stats::{self, Interval, bootstrap::members};
use serde::{Deserialize, Serialize};

/// Significance level of the verdicts.
pub const ALPHA: f64 = 0.05;

/// The risk sweeps and the detectors they are compared with.
pub const RISK: [&str; 2] = ["risk_thr1", "risk_pr1"];
/// Detectors the risk sweeps are compared with.
pub const OTHERS: [&str; 3] = ["ttc", "thw", "tm"];

/// Simultaneous (sup-t) cluster-bootstrap band of TPR_a(f) − TPR_b(f) over an FPR grid (`delong.bands`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ContainmentBand {
    /// The risk sweep.
    pub a: String,
    /// The detector it should contain (`ttc`).
    pub b: String,
    /// Confidence level of the band (simultaneous over the grid).
    pub level: f64,
    /// The FPR grid 0, step, …, max_fpr.
    pub fpr: Vec<f64>,
    /// TPR_a − TPR_b at each grid FPR (TPR at FPR f = the curve's TPR at its largest FPR ≤ f).
    pub diff: Vec<f64>,
    /// Lower edge diff − c·σ (σ the bootstrap SD at that FPR).
    pub lower: Vec<f64>,
    /// Upper edge diff + c·σ.
    pub upper: Vec<f64>,
    /// The sup-t critical value c (the `level` quantile of max over f of |diff* − diff|/σ); `None` without a band.
    pub critical: Option<f64>,
    /// Bootstrap replicates with both labels present.
    pub replicates_ok: usize,
    /// Whether the lower edge stays ≥ 0 over the whole grid: "a contains b" over FPR ≤ max_fpr.
    pub contains: bool,
    /// Grid FPRs where the lower edge is below 0.
    pub lower_below_zero_at: Vec<f64>,
    /// The result in words.
    pub verdict: String,
}

/// Everything [`analyse`] returns.
pub(crate) struct Analysis {
    pub detectors: Vec<DetectorSummary>,
    pub operating_points: Vec<OperatingPoint>,
    pub comparisons: Vec<DelongComparison>,
    pub bands: Vec<ContainmentBand>,
    pub clusters: usize,
}

/// Positions in the statistic vector: AUC and partial AUC of every curve, TPR and FPR at RL ≥ 1 and RL ≥ 2,
/// the six AUC differences, then the band differences of each risk sweep vs TTC over the grid.
struct Layout {
    curves: usize,
    pairs: Vec<(usize, usize)>,
    band_pairs: Vec<(usize, usize)>,
    grid: Vec<f64>,
    pauc_max_fpr: f64,
}

impl Layout {
    fn auc(&self, k: usize) -> usize {
        k
    }
    fn pauc(&self, k: usize) -> usize {
        self.curves + k
    }
    fn op(&self, j: usize) -> usize {
        2 * self.curves + j
    }
    fn diff(&self, p: usize) -> usize {
        2 * self.curves + 4 + p
    }
    fn band(&self, b: usize, g: usize) -> usize {
        2 * self.curves + 4 + self.pairs.len() + b * self.grid.len() + g
    }
    fn len(&self) -> usize {
        self.band(self.band_pairs.len(), 0)
    }
    /// The statistic for case weights `wd`, `wn` (resample multiplicities).
    fn statistic(&self, curves: &[Curve], ad: &[CaseScore], an: &[CaseScore], wd: &[usize], wn: &[usize]) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        let pts: Vec<Vec<stats::RocPoint>> = curves.iter().map(|c| c.points(wd, wn)).collect();
        for (k, p) in pts.iter().enumerate() {
            out[self.auc(k)] = stats::auc_trapezoid(p);
            out[self.pauc(k)] = stats::partial_auc_trapezoid(p, self.pauc_max_fpr);
        }
        let (td, tn): (usize, usize) = (wd.iter().sum(), wn.iter().sum());
        for j in 0..2 {
            let hit_d: usize = ad.iter().zip(wd).filter(|(a, _)| a.alarms[j].is_some()).map(|(_, w)| w).sum();
            let hit_n: usize = an.iter().zip(wn).filter(|(a, _)| a.alarms[j].is_some()).map(|(_, w)| w).sum();
            out[self.op(2 * j)] = hit_d as f64 / td.max(1) as f64;
            out[self.op(2 * j + 1)] = hit_n as f64 / tn.max(1) as f64;
        }
        for (p, &(a, b)) in self.pairs.iter().enumerate() {
            out[self.diff(p)] = out[self.auc(a)] - out[self.auc(b)];
        }
        for (bi, &(a, b)) in self.band_pairs.iter().enumerate() {
            for (g, &f) in self.grid.iter().enumerate() {
                out[self.band(bi, g)] = tpr_at(&pts[a], f) - tpr_at(&pts[b], f);
            }
        }
        out
    }
}

/// [`stats::tpr_at_fpr`] on a curve's points in alarm-growing order (FPR and TPR non-decreasing along it), by
/// binary search: the TPR of the last point with FPR ≤ f, 0 before the first.
fn tpr_at(points: &[stats::RocPoint], f: f64) -> f64 {
    let k = points.partition_point(|p| p.fpr <= f + 1e-12);
    if k == 0 { 0.0 } else { points[k - 1].tpr }
}

/// The FPR grid 0, step, 2·step, … up to `max` (rounded to 1e-9).
fn grid(max: f64, step: f64) -> Vec<f64> {
    let n = (max / step + 1e-9).floor() as usize;
    (0..=n).map(|i| ((i as f64 * step) * 1e9).round() / 1e9).collect()
}

/// Case weights from a resample of case indices (dangerous 0..nd, normal nd..).
fn weights(idx: &[usize], nd: usize, nn: usize) -> (Vec<usize>, Vec<usize>) {
    let (mut wd, mut wn) = (vec![0usize; nd], vec![0usize; nn]);
    for &i in idx {
        if i < nd { wd[i] += 1 } else { wn[i - nd] += 1 }
    }
    (wd, wn)
}

/// Tests on `curves` of dangerous cases (scores `ad`, clusters `cd`) and normal cases (`an`, `cn`).
pub(crate) fn analyse(
    curves: &[Curve],
    ad: &[CaseScore],
    an: &[CaseScore],
    cd: &[usize],
    cn: &[usize],
    settings: &RocSettings,
) -> Analysis {
    let pos = |name: &str| curves.iter().position(|c| c.name == name);
    let pairs: Vec<(usize, usize)> =
        RISK.iter().flat_map(|a| OTHERS.iter().filter_map(move |b| Some((pos(a)?, pos(b)?)))).collect();
    let band_pairs: Vec<(usize, usize)> = RISK.iter().filter_map(|a| Some((pos(a)?, pos("ttc")?))).collect();
    let layout = Layout {
        curves: curves.len(),
        pairs,
        band_pairs,
        grid: grid(settings.band_max_fpr, settings.band_step),
        pauc_max_fpr: settings.partial_auc_max_fpr,
    };
    let (nd, nn) = (ad.len(), an.len());
    let est = layout.statistic(curves, ad, an, &vec![1; nd], &vec![1; nn]);
    let k = cd.iter().chain(cn).max().map_or(0, |&c| c + 1);
    let cluster_of: Vec<usize> = cd.iter().chain(cn).copied().collect();
    let groups: Vec<Vec<usize>> = members(&cluster_of, k).into_iter().filter(|m| !m.is_empty()).collect();
    let reps = stats::clustered_replicates(&groups, &settings.bootstrap, |idx| {
        let (wd, wn) = weights(idx, nd, nn);
        (wd.iter().any(|&w| w > 0) && wn.iter().any(|&w| w > 0)).then(|| layout.statistic(curves, ad, an, &wd, &wn))
    });
    let ci = stats::bootstrap::intervals(&reps, &est, &settings.bootstrap);
    let detectors = curves
        .iter()
        .enumerate()
        .map(|(k, c)| DetectorSummary {
            detector: c.name.to_string(),
            description: c.description.clone(),
            thresholds: c.thresholds.len(),
            auc: est[layout.auc(k)],
            auc_ci: ci[layout.auc(k)],
            partial_auc: est[layout.pauc(k)],
            partial_auc_ci: ci[layout.pauc(k)],
        })
        .collect();
    let operating_points = operating_points(ad, an, &est, &ci, &layout);
    let comparisons = layout
        .pairs
        .iter()
        .enumerate()
        .filter_map(|(p, &(a, b))| compare(&curves[a], &curves[b], cd, cn, ci[layout.diff(p)]))
        .collect();
    let bands = layout
        .band_pairs
        .iter()
        .enumerate()
        .map(|(bi, &(a, b))| {
            let idx: Vec<usize> = (0..layout.grid.len()).map(|g| layout.band(bi, g)).collect();
            band(curves[a].name, curves[b].name, &layout.grid, &idx, &est, &reps, settings.bootstrap.level)
        })
        .collect();
    Analysis { detectors, operating_points, comparisons, bands, clusters: groups.len() }
}

/// RL ≥ 1 and RL ≥ 2 of the calibrated algorithm with their CIs and lead times.
fn operating_points(
    ad: &[CaseScore],
    an: &[CaseScore],
    est: &[f64],
    ci: &[Option<Interval>],
    layout: &Layout,
) -> Vec<OperatingPoint> {
    (0..2)
        .map(|j| {
            let tp = ad.iter().filter(|a| a.alarms[j].is_some()).count();
            let fp = an.iter().filter(|a| a.alarms[j].is_some()).count();
            OperatingPoint {
                name: format!("rl>={}", j + 1),
                tp,
                fn_: ad.len() - tp,
                fp,
                tn: an.len() - fp,
                tpr: est[layout.op(2 * j)],
                fpr: est[layout.op(2 * j + 1)],
                tpr_ci: ci[layout.op(2 * j)],
                fpr_ci: ci[layout.op(2 * j + 1)],
                lead_time: super::LeadTime::default(),
            }
        })
        .collect()
}

/// The plain and the clustered DeLong test of curve a against curve b, with the bootstrap CI of the difference.
fn compare(a: &Curve, b: &Curve, cd: &[usize], cn: &[usize], boot: Option<Interval>) -> Option<DelongComparison> {
    let ((ap, an), (bp, bn)) = (a.scores(), b.scores());
    // Scores are finite integers and both curves cover the same cases, so these cannot fail; an error would only
    // drop the comparison.
    let t = delong::delong_paired(&ap, &an, &bp, &bn, 0.95).ok()?;
    let c = delong::delong_clustered(&ap, &an, &bp, &bn, cd, cn, 0.95).ok()?;
    Some(DelongComparison {
        a: a.name.into(),
        b: b.name.into(),
        auc_a: t.auc_a,
        auc_b: t.auc_b,
        diff: t.diff,
        se: t.se,
        z: t.z,
        p: t.p,
        ci95: t.ci,
        m: t.m,
        n: t.n,
        status: t.status,
        verdict: delong::clustered_verdict(a.name, b.name, &c, ALPHA),
        clustered: c,
        bootstrap_ci95: boot,
    })
}

/// The sup-t band from the replicate values at positions `idx` of the statistic.
fn band(
    a: &str,
    b: &str,
    grid: &[f64],
    idx: &[usize],
    est: &[f64],
    reps: &[Option<Vec<f64>>],
    level: f64,
) -> ContainmentBand {
    let diff: Vec<f64> = idx.iter().map(|&i| est[i]).collect();
    let ok: Vec<Vec<f64>> = reps.iter().flatten().map(|r| idx.iter().map(|&i| r[i]).collect()).collect();
    let mut out = ContainmentBand {
        a: a.into(),
        b: b.into(),
        level,
        fpr: grid.to_vec(),
        diff: diff.clone(),
        lower: diff.clone(),
        upper: diff.clone(),
        critical: None,
        replicates_ok: ok.len(),
        contains: false,
        lower_below_zero_at: Vec::new(),
        verdict: String::new(),
    };
    let max_fpr = grid.last().copied().unwrap_or(0.0);
    if ok.len() * 2 < reps.len() || ok.len() < 2 {
        out.verdict = format!("no band: only {} of {} bootstrap replicates had both labels", ok.len(), reps.len());
        return out;
    }
    let sd: Vec<f64> = (0..grid.len())
        .map(|g| {
            let m = ok.iter().map(|r| r[g]).sum::<f64>() / ok.len() as f64;
            (ok.iter().map(|r| (r[g] - m).powi(2)).sum::<f64>() / (ok.len() - 1) as f64).sqrt()
        })
        .collect();
    let mut t: Vec<f64> = ok
        .iter()
        .map(|r| (0..grid.len()).filter(|&g| sd[g] > 1e-12).map(|g| (r[g] - diff[g]).abs() / sd[g]).fold(0.0, f64::max))
        .collect();
    t.sort_by(f64::total_cmp);
    let c = stats::quantile_sorted(&t, level).unwrap_or(f64::INFINITY);
    out.critical = Some(c);
    for g in 0..grid.len() {
        out.lower[g] = diff[g] - c * sd[g];
        out.upper[g] = diff[g] + c * sd[g];
    }
    out.lower_below_zero_at = grid.iter().zip(&out.lower).filter(|(_, l)| **l < 0.0).map(|(f, _)| *f).collect();
    out.contains = out.lower_below_zero_at.is_empty();
    let pct = level * 100.0;
    out.verdict = if out.contains {
        format!(
            "{a} contains {b} over FPR <= {max_fpr}: the {pct} % simultaneous band of TPR_{a} - TPR_{b} stays >= 0 \
             (smallest lower edge {:.3})",
            out.lower.iter().copied().fold(f64::INFINITY, f64::min)
        )
    } else {
        let (lo, hi) = (out.lower_below_zero_at[0], out.lower_below_zero_at[out.lower_below_zero_at.len() - 1]);
        format!(
            "containment of {b} by {a} over FPR <= {max_fpr} not shown: the {pct} % simultaneous band's lower edge \
             is below 0 at {} of {} grid FPRs (between {lo} and {hi})",
            out.lower_below_zero_at.len(),
            grid.len()
        )
    };
    out
}

/// The paper's claim "the risk algorithm beats TTC" in words, from the clustered tests against `ttc`.
pub(crate) fn risk_vs_ttc(comparisons: &[DelongComparison]) -> String {
    let vs_ttc: Vec<&DelongComparison> = comparisons.iter().filter(|c| c.b == "ttc").collect();
    let sig =
        |c: &&DelongComparison| c.clustered.status == DelongStatus::Ok && c.clustered.p.is_some_and(|p| p < ALPHA);
    let beats = |c: &&DelongComparison| sig(c) && c.diff > 0.0;
    let lower = |c: &&DelongComparison| sig(c) && c.diff < 0.0;
    let detail = vs_ttc.iter().map(|c| c.verdict.clone()).collect::<Vec<_>>().join("; ");
    if vs_ttc.is_empty() {
        "no comparison with TTC".to_string()
    } else if vs_ttc.iter().all(beats) {
        format!("supported: every risk sweep has a significantly higher AUC than TTC at 5 % ({detail})")
    } else if vs_ttc.iter().any(beats) {
        format!("partly supported: only some risk sweeps have a significantly higher AUC than TTC at 5 % ({detail})")
    } else if vs_ttc.iter().any(lower) {
        format!("contradicted: a risk sweep has a significantly lower AUC than TTC at 5 % ({detail})")
    } else {
        format!("not supported: no significant AUC difference from TTC at 5 % ({detail})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stats::RocPoint;

    #[test]
    fn binary_search_tpr_equals_the_definition() {
        let pts: Vec<RocPoint> = [(0.0, 0.1), (0.0, 0.3), (0.1, 0.3), (0.25, 0.6), (0.25, 0.7), (0.6, 0.9), (1.0, 1.0)]
            .iter()
            .map(|&(fpr, tpr)| RocPoint { fpr, tpr })
            .collect();
        for f in grid(1.0, 0.01) {
            assert_eq!(tpr_at(&pts, f), stats::tpr_at_fpr(&pts, f), "f = {f}");
        }
        assert_eq!(tpr_at(&pts[2..], 0.05), 0.0);
    }
}
