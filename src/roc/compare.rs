//! What is tested on a set of curves: AUCs and partial AUCs with cluster-bootstrap CIs, the calibrated
//! operating points, paired DeLong tests (plain and cluster-robust) with a cluster-bootstrap CI of each AUC
//! difference, and the containment band of TPR_risk − TPR_ttc (docs/statistics.md).
//!
//! One cluster bootstrap serves all of it: the clusters (`[roc] cluster_by`) are resampled with replacement,
//! every case of a drawn cluster enters with its labels (so the numbers of dangerous and normal cases vary), and
//! every statistic is recomputed from the case multiplicities. A replicate without a dangerous or without a
//! normal case is dropped.

use super::curves::{CaseScore, Curve};
use super::delong;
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
    /// The FPR grid 0, step, … up to the common support of a and b (at most `band_max_fpr`): nothing beyond
    /// either curve's last point enters the band.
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
    /// The primary comparison (module docs).
    pub primary: PrimaryComparison,
    /// pAUC over the common support of each risk sweep and each threshold detector.
    pub support_tests: Vec<SupportTest>,
    /// The claim in words, from the primary comparison and the support tests against TTC.
    pub claim: String,
}

/// Smallest FPR width a curve's support must have for an area over it (mean TPR over [0, fpr_max]) to be
/// reported and tested: below it the curve is an operating point or two (docs/statistics.md "Support").
pub const MIN_SUPPORT_FPR: f64 = 0.05;
/// FPR the primary comparison matches when the calibrated algorithm's FPR is 0 (TPR at FPR 0 rests on the single
/// most extreme negative): the lowest of the fixed FPRs.
pub const PRIMARY_FPR_FLOOR: f64 = 0.01;
/// Fixed FPRs at which every curve's TPR is read, where inside its support.
pub const FIXED_FPRS: [f64; 3] = [0.01, 0.05, 0.1];
/// Fewest clusters with which a significance verdict is printed (the primary comparison, the support tests, the
/// personalisation test; `run`'s folds): below it the result reads "not testable: I clusters". From the null
/// simulations `roc::compare::tests::primary_null_levels` and `roc::delong::tests::few_cluster_levels`
/// (docs/statistics.md "Few clusters"). The one constant lives in [`crate::stats`] so that `calibrate` (below
/// `roc`) uses it too.
pub use crate::stats::MIN_CLUSTERS;

/// Where a curve ends: its most lenient threshold (`support` of every detector in `roc_summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Support {
    /// FPR at the curve's most lenient threshold: nothing is known of the curve beyond it.
    pub fpr_max: f64,
    /// TPR there.
    pub tpr_at_fpr_max: f64,
}

/// TPR of a curve at a fixed FPR (`tpr_at_fpr` of every detector).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TprAt {
    /// The FPR.
    pub fpr: f64,
    /// TPR at the curve's largest FPR ≤ `fpr`; `None` beyond the curve's support.
    pub tpr: Option<f64>,
    /// Cluster-bootstrap CI.
    pub ci: Option<Interval>,
}

/// One row of the primary comparison: a threshold detector re-matched to the calibrated algorithm's FPR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PrimaryRow {
    /// `ttc`, `thw` or `tm`.
    pub detector: String,
    /// Its threshold at the matched FPR on the full sample (the most lenient with FPR ≤ the matched FPR); `None`
    /// when even its strictest threshold has a larger FPR.
    pub threshold: Option<f64>,
    /// Its FPR there.
    pub fpr: f64,
    /// Its TPR there.
    pub tpr: f64,
    /// Cluster-bootstrap CI of its TPR (threshold re-matched in every replicate).
    pub tpr_ci: Option<Interval>,
    /// TPR of the algorithm − TPR of this detector.
    pub diff: f64,
    /// Paired cluster-bootstrap percentile CI of `diff`.
    pub diff_ci: Option<Interval>,
    /// Bootstrap standard error of `diff`, inflated by √(I/(I−1)).
    pub se: Option<f64>,
    /// Two-sided p of H₀: equal TPR, diff/se against Student's t with I − 1 df; `None` when not testable.
    pub p: Option<f64>,
    /// Lead times of this detector's alarms on the dangerous cases it detects at that threshold.
    pub lead_time: super::LeadTime,
    /// The result in words.
    pub verdict: String,
}

/// The primary comparison (`roc_summary.json` key `primary`): TPR of each threshold detector at the FPR of the
/// calibrated algorithm's operating point RL ≥ 1.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PrimaryComparison {
    /// How it is computed.
    pub definition: String,
    /// FPR of the calibrated algorithm at RL ≥ 1.
    pub algorithm_fpr: f64,
    /// Its TPR.
    pub algorithm_tpr: f64,
    /// Cluster-bootstrap CI of its TPR.
    pub algorithm_tpr_ci: Option<Interval>,
    /// The FPR matched: `algorithm_fpr`, or [`PRIMARY_FPR_FLOOR`] when that is 0.
    pub matched_fpr: f64,
    /// Whether the floor was used.
    pub floor_used: bool,
    /// Largest FPR up to which a comparator's thresholds are used (the risk algorithm's support).
    pub comparator_fpr_cap: f64,
    /// Clusters of the test.
    pub clusters: usize,
    /// Whether the clusters suffice for a significance verdict ([`MIN_CLUSTERS`]).
    pub testable: bool,
    /// `ttc`, `thw`, `tm`.
    pub rows: Vec<PrimaryRow>,
    /// The comparison with TTC and the best single measure, in words.
    pub verdict: String,
}

/// A risk sweep against a threshold detector over the FPR range both curves cover (`support_tests`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SupportTest {
    /// The risk sweep.
    pub a: String,
    /// The threshold detector.
    pub b: String,
    /// min(fpr_max of a, fpr_max of b): the common support [0, s].
    pub support_fpr: f64,
    /// Whether `support_fpr` ≥ [`MIN_SUPPORT_FPR`]: else only operating points are compared.
    pub evaluable: bool,
    /// Mean TPR of a over [0, s] (the step-function pAUC divided by s).
    pub mean_tpr_a: Option<f64>,
    /// Mean TPR of b over [0, s].
    pub mean_tpr_b: Option<f64>,
    /// mean_tpr_a − mean_tpr_b.
    pub diff: Option<f64>,
    /// Paired cluster-bootstrap percentile CI of `diff`.
    pub diff_ci: Option<Interval>,
    /// Two-sided p (bootstrap se, t with I − 1 df); `None` when not evaluable or not testable.
    pub p: Option<f64>,
    /// The result in words.
    pub verdict: String,
}

/// [`stats::tpr_at_fpr`] on a curve's points in alarm-growing order (FPR and TPR non-decreasing along it), by
/// binary search: the TPR of the last point with FPR ≤ f, 0 before the first.
pub(crate) fn tpr_at(points: &[stats::RocPoint], f: f64) -> f64 {
    let k = points.partition_point(|p| p.fpr <= f + 1e-12);
    if k == 0 { 0.0 } else { points[k - 1].tpr }
}

/// Number of leading points (alarm-growing order) of a curve whose FPR ≤ f.
pub(crate) fn cap(points: &[stats::RocPoint], f: f64) -> usize {
    points.partition_point(|p| p.fpr <= f + 1e-12)
}

/// The FPR grid 0, step, 2·step, … up to `max` (rounded to 1e-9).
fn grid(max: f64, step: f64) -> Vec<f64> {
    let n = (max / step + 1e-9).floor() as usize;
    (0..=n).map(|i| ((i as f64 * step) * 1e9).round() / 1e9).collect()
}

/// Case weights from a resample of case indices (dangerous 0..nd, normal nd..).
pub(crate) fn weights(idx: &[usize], nd: usize, nn: usize) -> (Vec<usize>, Vec<usize>) {
    let (mut wd, mut wn) = (vec![0usize; nd], vec![0usize; nn]);
    for &i in idx {
        if i < nd { wd[i] += 1 } else { wn[i - nd] += 1 }
    }
    (wd, wn)
}

/// ∫₀ˢ TPR(f) df of a curve as a step function (TPR at the last point with FPR ≤ f, 0 before the first point),
/// `points` in alarm-growing order, none used beyond s: the area over the support, no chord.
pub(crate) fn step_pauc(points: &[stats::RocPoint], s: f64) -> f64 {
    let mut area = 0.0;
    for (i, p) in points.iter().enumerate() {
        if p.fpr >= s {
            break;
        }
        let next = points.get(i + 1).map_or(s, |q| q.fpr.min(s));
        area += p.tpr * (next - p.fpr).max(0.0);
    }
    area
}

/// Mean TPR of curves `a` and `b` over the common support [0, s] and their difference: the step area of each
/// (its first `caps` points, those of the full sample with FPR ≤ s) divided by s; NaN when s = 0. The statistic
/// of every support test (here and the personalisation's).
pub(crate) fn support_means(a: &[stats::RocPoint], b: &[stats::RocPoint], s: f64, caps: (usize, usize)) -> [f64; 3] {
    if s <= 0.0 {
        return [f64::NAN; 3];
    }
    let (ma, mb) = (step_pauc(&a[..caps.0.min(a.len())], s) / s, step_pauc(&b[..caps.1.min(b.len())], s) / s);
    [ma, mb, ma - mb]
}

/// The primary comparison's statistic for one set of case weights: algorithm TPR and FPR at RL ≥ 1 (hits
/// `hit_d`, `hit_n`), then for each comparator (its points truncated to its cap) its TPR at the matched FPR and
/// the difference. Shared by [`analyse`] and the null simulation.
pub(crate) fn primary_statistic(
    hit_d: &[bool],
    hit_n: &[bool],
    comparators: &[(&Curve, usize)],
    wd: &[usize],
    wn: &[usize],
) -> Vec<f64> {
    let (td, tn): (usize, usize) = (wd.iter().sum(), wn.iter().sum());
    let sum = |h: &[bool], w: &[usize]| h.iter().zip(w).filter(|(h, _)| **h).map(|(_, w)| w).sum::<usize>();
    let tpr = sum(hit_d, wd) as f64 / td.max(1) as f64;
    let fpr = sum(hit_n, wn) as f64 / tn.max(1) as f64;
    let matched = if fpr > 0.0 { fpr } else { PRIMARY_FPR_FLOOR };
    let mut out = vec![tpr, fpr];
    for (c, k) in comparators {
        let pts = c.points(wd, wn);
        let t = tpr_at(&pts[..(*k).min(pts.len())], matched);
        out.push(t);
        out.push(tpr - t);
    }
    out
}

/// Bootstrap standard error (SD of the finite replicate values, × √(I/(I−1)) for I clusters) and the two-sided p
/// of est/se against t with I − 1 df; no p below [`MIN_CLUSTERS`] or without spread.
pub(crate) fn boot_test(est: f64, reps: &[f64], clusters: usize) -> (Option<f64>, Option<f64>) {
    let v: Vec<f64> = reps.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 2 || clusters < 2 {
        return (None, None);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    let se = (var * clusters as f64 / (clusters as f64 - 1.0)).sqrt();
    if se <= 1e-12 {
        return (Some(se), None);
    }
    let p = (clusters >= MIN_CLUSTERS).then(|| delong::t_p(est / se, clusters));
    (Some(se), p)
}

/// A p in words.
fn p_words(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

/// The supports of the curves from their full-sample points.
pub(crate) fn supports(full: &[Vec<stats::RocPoint>]) -> Vec<Support> {
    full.iter()
        .map(|p| p.last().map_or(Support::default(), |l| Support { fpr_max: l.fpr, tpr_at_fpr_max: l.tpr }))
        .collect()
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
    let (nd, nn) = (ad.len(), an.len());
    let full: Vec<Vec<stats::RocPoint>> = curves.iter().map(|c| c.points(&vec![1; nd], &vec![1; nn])).collect();
    let supports = supports(&full);
    let risk: Vec<usize> = RISK.iter().filter_map(|a| pos(a)).collect();
    let others: Vec<usize> = OTHERS.iter().filter_map(|b| pos(b)).collect();
    let pairs: Vec<(usize, usize)> = risk.iter().flat_map(|&a| others.iter().map(move |&b| (a, b))).collect();
    // Primary comparison: the algorithm's full-sample FPR, the matched FPR and the comparators' caps.
    let hit = |v: &[CaseScore]| v.iter().map(|a| a.alarms[0].is_some()).collect::<Vec<bool>>();
    let (hd, hn) = (hit(ad), hit(an));
    let alg_fpr = hn.iter().filter(|h| **h).count() as f64 / nn.max(1) as f64;
    let matched = if alg_fpr > 0.0 { alg_fpr } else { PRIMARY_FPR_FLOOR };
    let primary_cap = risk.iter().map(|&a| supports[a].fpr_max).fold(matched, f64::max);
    let primary_comp: Vec<(&Curve, usize)> = others.iter().map(|&b| (&curves[b], cap(&full[b], primary_cap))).collect();
    // Support tests: the common support of each pair and both curves' caps there.
    let support_pairs: Vec<(usize, usize, f64, usize, usize)> = pairs
        .iter()
        .map(|&(a, b)| {
            let s = supports[a].fpr_max.min(supports[b].fpr_max);
            (a, b, s, cap(&full[a], s), cap(&full[b], s))
        })
        .collect();
    // Bands: each risk sweep against TTC on the grid up to the common support.
    let band_pairs: Vec<(usize, usize, Vec<f64>, usize, usize)> = risk
        .iter()
        .filter_map(|&a| {
            let b = pos("ttc")?;
            let s = supports[a].fpr_max.min(supports[b].fpr_max).min(settings.band_max_fpr);
            let g = if s >= settings.band_step { grid(s, settings.band_step) } else { Vec::new() };
            Some((a, b, g, cap(&full[a], s), cap(&full[b], s)))
        })
        .collect();
    let pauc_max = settings.partial_auc_max_fpr;
    // The statistic vector: per curve AUC, pAUC and TPR at the fixed FPRs; RL ≥ 1/2 TPR and FPR; the primary
    // comparison; the full-range AUC differences; the support tests; the bands.
    let n_curve = 2 + FIXED_FPRS.len();
    let o_op = curves.len() * n_curve;
    let o_primary = o_op + 4;
    let o_diff = o_primary + 2 + 2 * primary_comp.len();
    let o_support = o_diff + pairs.len();
    let o_band = o_support + 3 * support_pairs.len();
    let statistic = |wd: &[usize], wn: &[usize]| -> Vec<f64> {
        let pts: Vec<Vec<stats::RocPoint>> = curves.iter().map(|c| c.points(wd, wn)).collect();
        let mut out = Vec::with_capacity(o_band);
        for p in &pts {
            out.push(stats::auc_trapezoid(p));
            out.push(stats::partial_auc_trapezoid(p, pauc_max));
            out.extend(FIXED_FPRS.iter().map(|&f| tpr_at(p, f)));
        }
        let (td, tn): (usize, usize) = (wd.iter().sum(), wn.iter().sum());
        for j in 0..2 {
            let hit_d: usize = ad.iter().zip(wd).filter(|(a, _)| a.alarms[j].is_some()).map(|(_, w)| w).sum();
            let hit_n: usize = an.iter().zip(wn).filter(|(a, _)| a.alarms[j].is_some()).map(|(_, w)| w).sum();
            out.push(hit_d as f64 / td.max(1) as f64);
            out.push(hit_n as f64 / tn.max(1) as f64);
        }
        out.extend(primary_statistic(&hd, &hn, &primary_comp, wd, wn));
        for &(a, b) in &pairs {
            out.push(out[a * n_curve] - out[b * n_curve]);
        }
        for &(a, b, s, ka, kb) in &support_pairs {
            out.extend(support_means(&pts[a], &pts[b], s, (ka, kb)));
        }
        for (a, b, g, ka, kb) in &band_pairs {
            for &f in g {
                out.push(tpr_at(&pts[*a][..*ka], f) - tpr_at(&pts[*b][..*kb], f));
            }
        }
        out
    };
    let est = statistic(&vec![1; nd], &vec![1; nn]);
    let k = cd.iter().chain(cn).max().map_or(0, |&c| c + 1);
    let cluster_of: Vec<usize> = cd.iter().chain(cn).copied().collect();
    let groups: Vec<Vec<usize>> = members(&cluster_of, k).into_iter().filter(|m| !m.is_empty()).collect();
    let clusters = groups.len();
    let reps = stats::clustered_replicates(&groups, &settings.bootstrap, |idx| {
        let (wd, wn) = weights(idx, nd, nn);
        (wd.iter().any(|&w| w > 0) && wn.iter().any(|&w| w > 0)).then(|| statistic(&wd, &wn))
    });
    let ci = stats::bootstrap::intervals(&reps, &est, &settings.bootstrap);
    let rep_values = |i: usize| -> Vec<f64> { reps.iter().flatten().map(|r| r[i]).collect() };
    let detectors = detector_summaries(curves, &supports, &full, (&est, &ci), n_curve);
    let operating_points = operating_points(ad, an, &est[o_op..o_op + 4], &ci[o_op..o_op + 4]);
    let comparisons = pairs
        .iter()
        .enumerate()
        .filter_map(|(p, &(a, b))| {
            compare(&curves[a], &curves[b], cd, cn, ci[o_diff + p], (supports[a].fpr_max, supports[b].fpr_max))
        })
        .collect();
    let support_tests: Vec<SupportTest> = support_pairs
        .iter()
        .enumerate()
        .map(|(i, &(a, b, s, _, _))| {
            let o = o_support + 3 * i;
            support_test(curves[a].name, curves[b].name, s, &est[o..o + 3], ci[o + 2], &rep_values(o + 2), clusters)
        })
        .collect();
    let mut off = o_band;
    let bands = band_pairs
        .iter()
        .map(|(a, b, g, _, _)| {
            let idx: Vec<usize> = (off..off + g.len()).collect();
            off += g.len();
            band(curves[*a].name, curves[*b].name, g, &idx, &est, &reps, (settings.bootstrap.level, clusters))
        })
        .collect();
    let primary_reps: Vec<Vec<f64>> = reps.iter().flatten().map(|r| r[o_primary..o_diff].to_vec()).collect();
    let primary = primary_summary(
        &primary_comp,
        (&est[o_primary..o_diff], &ci[o_primary..o_diff], &primary_reps),
        (alg_fpr, matched, primary_cap),
        clusters,
    );
    let fpr_end = risk.iter().map(|&a| supports[a].fpr_max).fold(0.0, f64::max);
    let claim = claim(&primary, &support_tests, clusters, fpr_end);
    Analysis { detectors, operating_points, comparisons, bands, clusters, primary, support_tests, claim }
}

/// The per-detector summaries from the statistic vector (`n_curve` entries per curve: AUC, pAUC, TPR at the fixed
/// FPRs).
fn detector_summaries(
    curves: &[Curve],
    supports: &[Support],
    full: &[Vec<stats::RocPoint>],
    (est, ci): (&[f64], &[Option<Interval>]),
    n_curve: usize,
) -> Vec<DetectorSummary> {
    curves
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let sup = supports[k];
            let o = k * n_curve;
            DetectorSummary {
                detector: c.name.to_string(),
                description: c.description.clone(),
                thresholds: c.thresholds.len(),
                support: sup,
                tpr_at_fpr: FIXED_FPRS
                    .iter()
                    .enumerate()
                    .map(|(j, &f)| {
                        let inside = f <= sup.fpr_max + 1e-12;
                        TprAt {
                            fpr: f,
                            tpr: inside.then(|| est[o + 2 + j]),
                            ci: if inside { ci[o + 2 + j] } else { None },
                        }
                    })
                    .collect(),
                support_mean_tpr: (sup.fpr_max >= MIN_SUPPORT_FPR)
                    .then(|| step_pauc(&full[k], sup.fpr_max) / sup.fpr_max),
                auc: est[o],
                auc_ci: ci[o],
                auc_chord: (1.0 - sup.fpr_max) * (1.0 + sup.tpr_at_fpr_max) / 2.0,
                partial_auc: est[o + 1],
                partial_auc_ci: ci[o + 1],
            }
        })
        .collect()
}

/// One support test from its estimates `e` (mean TPR a, mean TPR b, difference), the CI of the difference and
/// its replicate values.
pub(crate) fn support_test(
    a: &str,
    b: &str,
    s: f64,
    e: &[f64],
    diff_ci: Option<Interval>,
    reps: &[f64],
    clusters: usize,
) -> SupportTest {
    let evaluable = s >= MIN_SUPPORT_FPR;
    let (_, p) = if evaluable { boot_test(e[2], reps, clusters) } else { (None, None) };
    let what = format!("mean TPR over FPR <= {s:.3}: {a} {:.3} vs {b} {:.3}", e[0], e[1]);
    let verdict = match p {
        _ if !evaluable => {
            format!(
                "{a} vs {b}: common support FPR <= {s:.3} is narrower than {MIN_SUPPORT_FPR}: operating points only"
            )
        }
        None if clusters < MIN_CLUSTERS => {
            format!("{what}; not testable: {}", crate::format::plural(clusters, "cluster"))
        }
        None => format!("{what}; no test (no bootstrap spread)"),
        Some(p) if p < ALPHA => format!(
            "{a} {} than {b} over FPR <= {s:.3} ({what}, clustered {})",
            if e[2] > 0.0 { "better" } else { "worse" },
            p_words(p)
        ),
        Some(p) => format!("no significant difference between {a} and {b} ({what}, clustered {})", p_words(p)),
    };
    SupportTest {
        a: a.into(),
        b: b.into(),
        support_fpr: s,
        evaluable,
        mean_tpr_a: evaluable.then_some(e[0]),
        mean_tpr_b: evaluable.then_some(e[1]),
        diff: evaluable.then_some(e[2]),
        diff_ci: if evaluable { diff_ci } else { None },
        p,
        verdict,
    }
}

/// The primary comparison from its slice of the statistic (estimates, CIs, replicates).
fn primary_summary(
    comp: &[(&Curve, usize)],
    (est, ci, reps): (&[f64], &[Option<Interval>], &[Vec<f64>]),
    (alg_fpr, matched, fpr_cap): (f64, f64, f64),
    clusters: usize,
) -> PrimaryComparison {
    let testable = clusters >= MIN_CLUSTERS;
    let rows: Vec<PrimaryRow> = comp
        .iter()
        .enumerate()
        .map(|(i, (c, k))| {
            let (ot, od) = (2 + 2 * i, 3 + 2 * i);
            let pts = c.points(&vec![1; c.first_d.len()], &vec![1; c.first_n.len()]);
            let j = cap(&pts[..(*k).min(pts.len())], matched);
            let (threshold, fpr) = if j == 0 { (None, 0.0) } else { (Some(c.thresholds[j - 1]), pts[j - 1].fpr) };
            let vals: Vec<f64> = reps.iter().map(|r| r[od]).collect();
            let (se, p) = boot_test(est[od], &vals, clusters);
            let what = format!("TPR {:.3} vs {} {:.3} at FPR {:.3}", est[0], c.name, est[ot], matched);
            let verdict = match p {
                _ if !testable => format!("{what}; not testable: {}", crate::format::plural(clusters, "cluster")),
                None => format!("{what}; no test (no bootstrap spread)"),
                Some(p) if p < ALPHA => format!(
                    "RL >= 1 {} than {} ({what}, clustered {})",
                    if est[od] > 0.0 { "better" } else { "worse" },
                    c.name,
                    p_words(p)
                ),
                Some(p) => format!("no significant difference from {} ({what}, clustered {})", c.name, p_words(p)),
            };
            PrimaryRow {
                detector: c.name.into(),
                threshold,
                fpr,
                tpr: est[ot],
                tpr_ci: ci[ot],
                diff: est[od],
                diff_ci: ci[od],
                se,
                p,
                lead_time: super::LeadTime::default(),
                verdict,
            }
        })
        .collect();
    let best = rows.iter().max_by(|a, b| a.tpr.total_cmp(&b.tpr));
    let vs_ttc = rows.iter().find(|r| r.detector == "ttc").map_or("no TTC".to_string(), |r| r.verdict.clone());
    let best_words = match best {
        Some(b) if b.tpr > est[0] => format!(
            "; the best single measure at this FPR, {}, beats the combination (TPR {:.3} vs {:.3}, {})",
            b.detector,
            b.tpr,
            est[0],
            match b.p {
                Some(p) if p < ALPHA => format!("clustered {}", p_words(p)),
                Some(p) => format!("not significant: clustered {}", p_words(p)),
                None => "untested".into(),
            }
        ),
        Some(b) => format!("; the best single measure at this FPR is {} (TPR {:.3})", b.detector, b.tpr),
        None => String::new(),
    };
    PrimaryComparison {
        definition: format!(
            "TPR of ttc, thw and tm at the FPR of the calibrated algorithm's operating point RL >= 1 (the floor \
             {PRIMARY_FPR_FLOOR} where that FPR is 0): each detector's most lenient threshold with FPR <= that FPR, \
             re-matched in every cluster-bootstrap replicate to that replicate's RL >= 1 FPR, among the thresholds \
             whose FPR on the full sample is <= comparator_fpr_cap (the risk algorithm's support); diff = TPR of \
             RL >= 1 - TPR of the detector, paired percentile CI, two-sided p from the bootstrap se x sqrt(I/(I-1)) \
             against t with I - 1 df, no p below {MIN_CLUSTERS} clusters"
        ),
        algorithm_fpr: alg_fpr,
        algorithm_tpr: est[0],
        algorithm_tpr_ci: ci[0],
        matched_fpr: matched,
        floor_used: alg_fpr <= 0.0,
        comparator_fpr_cap: fpr_cap,
        clusters,
        testable,
        verdict: format!("{vs_ttc}{best_words}"),
        rows,
    }
}

/// The paper's claim "the risk algorithm beats TTC" in words, from the primary comparison and the support tests
/// against TTC: supported (every test better), mixed (one better, another worse), partly supported (some better,
/// none worse), contradicted (some worse, none better), not supported (none significant), or not testable.
pub(crate) fn claim(primary: &PrimaryComparison, support: &[SupportTest], clusters: usize, fpr_end: f64) -> String {
    let beyond = format!("not evaluable beyond FPR {fpr_end:.3}");
    if clusters < MIN_CLUSTERS {
        return format!(
            "not testable: {} (a significance verdict needs at least {MIN_CLUSTERS}); primary comparison: {}; \
             {beyond}",
            crate::format::plural(clusters, "cluster"),
            primary.verdict
        );
    }
    let mut tests: Vec<(String, f64, Option<f64>)> = Vec::new();
    if let Some(r) = primary.rows.iter().find(|r| r.detector == "ttc") {
        tests.push((format!("primary comparison: {}", r.verdict), r.diff, r.p));
    }
    for t in support.iter().filter(|t| t.b == "ttc" && t.evaluable) {
        tests.push((t.verdict.clone(), t.diff.unwrap_or(0.0), t.p));
    }
    let better = tests.iter().filter(|t| t.2.is_some_and(|p| p < ALPHA) && t.1 > 0.0).count();
    let worse = tests.iter().filter(|t| t.2.is_some_and(|p| p < ALPHA) && t.1 < 0.0).count();
    let word = if tests.is_empty() {
        "not testable: no comparison with TTC"
    } else if better == tests.len() {
        "supported"
    } else if better > 0 && worse > 0 {
        "mixed"
    } else if better > 0 {
        "partly supported"
    } else if worse > 0 {
        "contradicted"
    } else {
        "not supported"
    };
    let detail = tests.iter().map(|t| t.0.clone()).collect::<Vec<_>>().join("; ");
    let best = primary
        .verdict
        .split_once("; the best single measure")
        .map_or(String::new(), |(_, r)| format!("; the best single measure{r}"));
    format!("{word} over the support ({detail}){best}; {beyond}")
}

/// RL ≥ 1 and RL ≥ 2 of the calibrated algorithm with their CIs (`est`, `ci`: TPR, FPR of RL ≥ 1, then RL ≥ 2).
fn operating_points(ad: &[CaseScore], an: &[CaseScore], est: &[f64], ci: &[Option<Interval>]) -> Vec<OperatingPoint> {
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
                tpr: est[2 * j],
                fpr: est[2 * j + 1],
                tpr_ci: ci[2 * j],
                fpr_ci: ci[2 * j + 1],
                lead_time: super::LeadTime::default(),
            }
        })
        .collect()
}

/// The plain and the clustered DeLong test of curve a against curve b (full-range AUCs: descriptive, each
/// closed by the chord from its last point, at FPR `ends`, to (1, 1)), with the bootstrap CI of the difference.
fn compare(
    a: &Curve,
    b: &Curve,
    cd: &[usize],
    cn: &[usize],
    boot: Option<Interval>,
    ends: (f64, f64),
) -> Option<DelongComparison> {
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
        verdict: format!(
            "descriptive, not used by the verdict: full-range AUC {:.3} vs {:.3}, which closes {} with a chord \
             beyond FPR {:.3} and {} beyond FPR {:.3}",
            t.auc_a, t.auc_b, a.name, ends.0, b.name, ends.1
        ),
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
    (level, clusters): (f64, usize),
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
    if grid.is_empty() {
        out.verdict = format!("no band: the common support of {a} and {b} is narrower than one grid step");
        return out;
    }
    if clusters < MIN_CLUSTERS {
        out.verdict = format!(
            "containment of {b} by {a} over FPR <= {max_fpr} not testable: {} (at least {MIN_CLUSTERS} needed)",
            crate::format::plural(clusters, "cluster")
        );
        return out;
    }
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::roc::curves::score_curve;
    use crate::stats::BootstrapSettings;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use stats::RocPoint;

    /// Standard normal draw (Box–Muller).
    fn gauss(rng: &mut ChaCha8Rng) -> f64 {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Share of `reps` null data sets on which the primary comparison claims a difference at 5 % (p < 0.05), with
    /// and without the [`MIN_CLUSTERS`] rule: `clusters` clusters of `per` dangerous and `per` normal cases; an
    /// operating point "a > 1.81" (FPR 0.1 in the population: a = u + e, u ~ N(0, 1) per cluster, e ~ N(0, 1),
    /// shifted by 1 on dangerous cases) and a comparator b drawn the same way (own cluster effects), "−b ≤ θ"
    /// re-matched to the operating point's FPR by [`primary_statistic`]: equal TPR at equal FPR in the population (H₀). The
    /// cluster bootstrap has `b` replicates; the test is [`boot_test`], as in `analyse`.
    fn primary_null_rate(clusters: usize, per: usize, reps: usize, b: usize, seed: u64) -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cl: Vec<usize> = (0..clusters).flat_map(|c| std::iter::repeat_n(c, per)).collect();
        let groups: Vec<Vec<usize>> =
            stats::bootstrap::members(&cl.iter().chain(&cl).copied().collect::<Vec<usize>>(), clusters);
        let settings = BootstrapSettings { replicates: b, ..Default::default() };
        let (mut claims, mut raw) = (0usize, 0usize);
        for _ in 0..reps {
            let mut draw = |shift: f64| -> (Vec<f64>, Vec<f64>) {
                let u: Vec<f64> = (0..clusters).map(|_| gauss(&mut rng)).collect();
                let d = cl.iter().map(|&c| u[c] + gauss(&mut rng) + shift).collect();
                let n = cl.iter().map(|&c| u[c] + gauss(&mut rng)).collect();
                (d, n)
            };
            let ((ad, an), (bd, bn)) = (draw(1.0), draw(1.0));
            let (hd, hn): (Vec<bool>, Vec<bool>) =
                (ad.iter().map(|&x| x > 1.81).collect(), an.iter().map(|&x| x > 1.81).collect());
            let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<f64>>();
            let curve = score_curve("b", "", &neg(&bd), &neg(&bn));
            let nd = cl.len();
            let comp = [(&curve, curve.thresholds.len() + 1)];
            let est = primary_statistic(&hd, &hn, &comp, &vec![1; nd], &vec![1; nd]);
            let reps_ = stats::clustered_replicates(&groups, &settings, |idx| {
                let (wd, wn) = weights(idx, nd, nd);
                (wd.iter().any(|&w| w > 0) && wn.iter().any(|&w| w > 0))
                    .then(|| primary_statistic(&hd, &hn, &comp, &wd, &wn))
            });
            let vals: Vec<f64> = reps_.iter().flatten().map(|r| r[3]).collect();
            let (se, p) = boot_test(est[3], &vals, clusters);
            claims += usize::from(p.is_some_and(|p| p < ALPHA));
            // Without the minimum: the same t test at any number of clusters.
            let p_raw = se.filter(|&s| s > 1e-12).map(|s| delong::t_p(est[3] / s, clusters));
            raw += usize::from(p_raw.is_some_and(|p| p < ALPHA));
        }
        (claims as f64 / reps as f64, raw as f64 / reps as f64)
    }

    /// The null simulation of the primary comparison, asserted: at 4 and at 10 clusters (10 dangerous and 10
    /// normal cases each) it claims a difference in at most 7 % of 1,000 data sets — at 4 because 4 < MIN_CLUSTERS
    /// makes it say "not testable"; the rate without that rule is printed beside it.
    #[test]
    fn primary_comparison_null_simulation_at_4_and_10_clusters() {
        for (clusters, seed) in [(4usize, 41u64), (10, 101)] {
            let (rate, raw) = primary_null_rate(clusters, 10, 1000, 200, seed);
            eprintln!("primary null, {clusters} clusters: claims {rate:.3} (without the minimum {raw:.3}), 1000 sets");
            assert!(rate <= 0.07, "{clusters} clusters: {rate}");
        }
    }

    /// The measurement MIN_CLUSTERS comes from: the primary comparison's t test without the minimum at 2 … 20
    /// clusters (1,000 sets each, 200 bootstrap replicates):
    /// `cargo test --release --lib -- --ignored primary_null_levels --nocapture`.
    #[test]
    #[ignore = "measurement, about a minute in a debug build"]
    fn primary_null_levels() {
        for clusters in [2usize, 3, 4, 5, 6, 8, 10, 15, 20] {
            for per in [3usize, 10] {
                let (_, raw) = primary_null_rate(clusters, per, 1000, 200, 7 + clusters as u64);
                eprintln!("primary null: {clusters:>2} clusters of {per:>2}+{per:<2}: t(I-1) rejection {raw:.3}");
            }
        }
    }

    /// A synthetic ROC whose risk sweeps end at FPR 0.1 and 0.05: changing TTC's scores only beyond FPR 0.1 (cases
    /// whose TTC minimum is at or above the 11th smallest normal one, moved among values above it) leaves the
    /// primary comparison, every support test, band and the claim unchanged — only the descriptive full-range
    /// AUCs move.
    #[test]
    fn comparisons_are_invariant_to_ttc_beyond_the_risk_support() {
        let (nd, nn, k) = (60usize, 100usize, 20usize);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let cd: Vec<usize> = (0..nd).map(|i| i % 10).collect();
        let cn: Vec<usize> = (0..nn).map(|i| i % 10).collect();
        // Risk sweeps: 10 (thr1) and 5 (pr1) of the normal cases ever fire; 50 of 60 dangerous ones.
        let first = |n: usize, fire: usize, rng: &mut ChaCha8Rng| -> Vec<usize> {
            (0..n).map(|i| if i < fire { rng.random_range(0..k) } else { k }).collect()
        };
        let (t1d, t1n, p1d, p1n) =
            (first(nd, 50, &mut rng), first(nn, 10, &mut rng), first(nd, 40, &mut rng), first(nn, 5, &mut rng));
        let score = |n: usize, shift: f64, rng: &mut ChaCha8Rng| -> Vec<f64> {
            (0..n).map(|_| (gauss(rng) + 3.0 - shift).max(0.05)).collect()
        };
        let (ttc_d, ttc_n) = (score(nd, 1.5, &mut rng), score(nn, 0.0, &mut rng));
        let (thw_d, thw_n, tm_d, tm_n) =
            (score(nd, 1.0, &mut rng), score(nn, 0.0, &mut rng), score(nd, 2.0, &mut rng), score(nn, 0.0, &mut rng));
        let scores = |first_thr1: &[usize], first_pr1: &[usize], minima: Vec<[f64; 3]>| -> Vec<CaseScore> {
            first_thr1
                .iter()
                .zip(first_pr1)
                .zip(minima)
                .map(|((&a, &b), m)| CaseScore {
                    minima: m,
                    thr1: a,
                    pr1: b,
                    monotone: true,
                    alarms: [(a < 8).then_some(1.0), (a < 3).then_some(1.0)],
                })
                .collect()
        };
        let build = |ttc_d: &[f64], ttc_n: &[f64]| {
            let md: Vec<[f64; 3]> = (0..nd).map(|i| [ttc_d[i], thw_d[i], tm_d[i]]).collect();
            let mn: Vec<[f64; 3]> = (0..nn).map(|i| [ttc_n[i], thw_n[i], tm_n[i]]).collect();
            let (sd, sn) = (scores(&t1d, &p1d, md), scores(&t1n, &p1n, mn));
            let grid: Vec<f64> = (0..k).map(|i| i as f64).collect();
            let curves = vec![
                score_curve("ttc", "", ttc_d, ttc_n),
                score_curve("thw", "", &thw_d, &thw_n),
                score_curve("tm", "", &tm_d, &tm_n),
                Curve {
                    name: "risk_thr1",
                    description: String::new(),
                    thresholds: grid.clone(),
                    first_d: t1d.clone(),
                    first_n: t1n.clone(),
                },
                Curve {
                    name: "risk_pr1",
                    description: String::new(),
                    thresholds: grid,
                    first_d: p1d.clone(),
                    first_n: p1n.clone(),
                },
            ];
            let settings = RocSettings {
                bootstrap: BootstrapSettings { replicates: 300, ..Default::default() },
                ..Default::default()
            };
            analyse(&curves, &sd, &sn, &cd, &cn, &settings)
        };
        let a = build(&ttc_d, &ttc_n);
        let end = |x: &Analysis, name: &str| x.detectors.iter().find(|d| d.detector == name).unwrap().support.fpr_max;
        assert_eq!((end(&a, "risk_thr1"), end(&a, "risk_pr1"), end(&a, "ttc")), (0.1, 0.05, 1.0));
        // Beyond FPR 0.1 of TTC: at or above the 11th smallest normal minimum.
        let mut sorted = ttc_n.clone();
        sorted.sort_by(f64::total_cmp);
        let cut = sorted[10];
        let moved = |v: &[f64], rng: &mut ChaCha8Rng| -> Vec<f64> {
            v.iter().map(|&x| if x >= cut { cut + rng.random_range(0.0..5.0) } else { x }).collect()
        };
        let (ttc_d2, ttc_n2) = (moved(&ttc_d, &mut rng), moved(&ttc_n, &mut rng));
        assert!(ttc_d2 != ttc_d && ttc_n2 != ttc_n);
        let b = build(&ttc_d2, &ttc_n2);
        assert_eq!(a.primary, b.primary);
        assert_eq!(a.support_tests.iter().filter(|t| t.b == "ttc").collect::<Vec<_>>().len(), 2);
        assert_eq!(a.support_tests, b.support_tests);
        assert_eq!(a.bands, b.bands);
        assert_eq!(a.claim, b.claim);
        assert!(!a.bands[0].fpr.is_empty() && a.bands[0].fpr.last() == Some(&0.1));
        // The descriptive full-range AUC of TTC does move: it is what the verdict no longer reads.
        let auc = |x: &Analysis| x.detectors.iter().find(|d| d.detector == "ttc").unwrap().auc;
        assert_ne!(auc(&a), auc(&b));
        // risk_pr1's support (0.05) is the minimum width: it has an area; narrower would be operating points only.
        assert!(a.support_tests.iter().all(|t| t.evaluable == (t.support_fpr >= MIN_SUPPORT_FPR)));
    }

    #[test]
    fn step_pauc_by_hand() {
        let p = |fpr, tpr| RocPoint { fpr, tpr };
        // (0, 0.5) then (0.1, 0.8): 0.5·0.1 + 0.8·0.1 over [0, 0.2].
        assert!((step_pauc(&[p(0.0, 0.5), p(0.1, 0.8)], 0.2) - 0.13).abs() < 1e-15);
        // Points beyond s are not read; TPR is 0 before the first point.
        assert!((step_pauc(&[p(0.05, 1.0), p(0.5, 1.0)], 0.1) - 0.05).abs() < 1e-15);
        assert_eq!(step_pauc(&[], 0.1), 0.0);
    }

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
