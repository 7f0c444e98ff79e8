//! Report sections of `ndrisk run` built from the typed results of the stages (calibration report, ROC summary,
//! simulate and replay summaries); only the figures of simulate and replay are taken from their folders.

use super::figures::Figures;
use crate::calibrate::CalibrationReport;
use crate::replay::simulate::Summary as SimSummary;
use crate::replay::stage::SummaryFile as ReplaySummaryFile;
use crate::report::html::{
    AucRow, CalibrationSection, DelongRow, Figure, FigureContent, OperatingRow, RocSection, Section, Table,
    ThresholdRow, num,
};
use crate::roc::RocSummary;
use crate::roc::cut_in::SECTIONS;
use crate::stats::Interval;
use serde_json::Value;
use std::path::Path;
use takeover::sim::Metrics;

fn ci(i: &Option<Interval>) -> Option<(f64, f64)> {
    i.as_ref().map(|i| (i.lo, i.hi))
}

/// Table 1, thresholds with CIs, Fig. 6–7 and the TOML.
pub fn calibration(r: &CalibrationReport, toml: &str, figs: &Figures) -> CalibrationSection {
    let o = &r.calibration.obvious_risk;
    let p = &r.calibration.potential_risk;
    let c = &r.confidence;
    let row = |name: &str, meaning: &str, value: f64, i: &Option<Interval>, unit: &str| ThresholdRow {
        name: name.into(),
        meaning: meaning.into(),
        value,
        ci: ci(i),
        unit: unit.into(),
    };
    let mut thresholds = vec![
        row(
            "fit.ittc.slope",
            "slope of 1/TTC at onset on speed (eq. 4)",
            r.fit_ittc.slope,
            &c.ittc_slope,
            "(1/s)/(m/s)",
        ),
        row(
            "obvious_risk.intercept_p5",
            "c5: 5 % of drivers had braked (eq. 4)",
            o.intercept_p5,
            &c.intercept_p5,
            "1/s",
        ),
        row("obvious_risk.intercept_p50", "c50: 50 % had braked (eq. 4)", o.intercept_p50, &c.intercept_p50, "1/s"),
        row("obvious_risk.intercept_p95", "c95: 95 % had braked (eq. 4)", o.intercept_p95, &c.intercept_p95, "1/s"),
        row("fit.tm.slope", "slope of TM at onset on speed", r.fit_tm.slope, &c.tm_slope, "s/(m/s)"),
        row("potential_risk.tm_pr1", "PR1: TM at which 5 % had braked (eq. 6)", p.tm_pr1, &c.tm_pr1, "s"),
        row("potential_risk.tm_pr2", "PR2: 50 % had braked (eq. 6)", p.tm_pr2, &c.tm_pr2, "s"),
        row("potential_risk.tm_pr3", "PR3: 95 % had braked (eq. 6)", p.tm_pr3, &c.tm_pr3, "s"),
    ];
    for (k, v) in [("floor_or1", o.floor_or1), ("floor_or2", o.floor_or2), ("floor_or3", o.floor_or3)] {
        thresholds.push(row(&format!("obvious_risk.{k}"), "eq. 5 floor (setting, not estimated)", v, &None, "1/s"));
    }
    CalibrationSection {
        fits: r.calibration.fit,
        thresholds,
        bootstrap_note: format!(
            "Percentile bootstrap over onsets: {} replicates, level {}, seed {}; speed-dependence decisions of the full \
             sample held fixed. 1/TTC speed dependent: {}; TM speed dependent: {}. {} onsets used of {} dangerous \
             car-following events.",
            r.bootstrap.replicates,
            r.bootstrap.level,
            r.bootstrap.seed,
            o.speed_dependent,
            p.speed_dependent,
            r.counts.used,
            r.counts.dangerous_car_following
        ),
        toml: toml.to_string(),
        figures: [&figs.fig06, &figs.fig07].into_iter().flatten().cloned().collect(),
    }
}

/// A number or a dash.
fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".into(), |x| num(x, digits))
}

/// An interval as `[lo, hi]` or a dash.
fn iv(i: &Option<Interval>) -> String {
    i.as_ref().map_or_else(|| "—".into(), |i| format!("[{}, {}]", num(i.lo, 3), num(i.hi, 3)))
}

/// A p value as the report prints it.
fn pv(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 0.001 => "< 0.001".into(),
        Some(p) => num(p, 3),
        None => "not testable".into(),
    }
}

/// The primary comparison and the support tests of one analysis, captioned with what their numbers are.
fn evidence_tables(d: &crate::roc::DelongSummary) -> Vec<Table> {
    let p = &d.primary;
    let label = &d.evidence;
    let floor = if p.floor_used { " (the floor: RL ≥ 1 has FPR 0)" } else { "" };
    let mut primary = Table {
        caption: format!(
            "Primary comparison ({label}, clustered over {}): TPR of each detector at FPR {}{floor}, the \
             FPR of the calibrated algorithm RL ≥ 1 (TPR {} {}); thresholds re-matched in every bootstrap \
             replicate; lead = onset − first alarm on the detected cases",
            crate::format::plural(p.clusters, "cluster"),
            num(p.matched_fpr, 3),
            num(p.algorithm_tpr, 3),
            iv(&p.algorithm_tpr_ci)
        ),
        header: [
            "detector",
            "threshold (s)",
            "FPR",
            "TPR",
            "TPR 95 % CI",
            "RL ≥ 1 − detector",
            "clustered 95 % CI",
            "clustered p",
            "median lead (s)",
            "on at window start",
            "TPR lead ≥ 1 s",
            "TPR lead ≥ 2 s",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    };
    primary.rows = p
        .rows
        .iter()
        .map(|r| {
            vec![
                r.detector.clone(),
                opt(r.threshold, 3),
                num(r.fpr, 3),
                num(r.tpr, 3),
                iv(&r.tpr_ci),
                num(r.diff, 3),
                iv(&r.diff_ci),
                pv(r.p),
                opt(r.lead_time.median, 2),
                r.lead_time.at_window_start.to_string(),
                opt(r.lead_time.tpr_lead_1s, 3),
                opt(r.lead_time.tpr_lead_2s, 3),
            ]
        })
        .collect();
    let mut support = Table {
        caption: format!(
            "Risk sweeps against each detector over the FPR range both curves cover ({label}; mean TPR = area over \
             [0, s] / s, step function, no chord; no area below a support of 0.05)"
        ),
        header: [
            "a",
            "b",
            "common support FPR ≤",
            "mean TPR a",
            "mean TPR b",
            "a − b",
            "clustered 95 % CI",
            "clustered p",
            "result",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    };
    support.rows = d
        .support_tests
        .iter()
        .map(|t| {
            vec![
                t.a.clone(),
                t.b.clone(),
                num(t.support_fpr, 3),
                opt(t.mean_tpr_a, 3),
                opt(t.mean_tpr_b, 3),
                opt(t.diff, 3),
                iv(&t.diff_ci),
                if t.evaluable { pv(t.p) } else { "—".into() },
                t.verdict.clone(),
            ]
        })
        .collect();
    vec![primary, support]
}

/// Where each curve ends, its TPR at the fixed FPRs inside its support and its full-range AUC with the chord's
/// share.
fn support_table(detectors: &[crate::roc::DetectorSummary], label: &str) -> Table {
    let mut t = Table {
        caption: format!(
            "Where each curve ends ({label}): nothing is read beyond fpr_max; TPR at fixed FPRs inside the support \
             (— beyond it); full-range AUC with the part of it that is the chord from the end to (1, 1)"
        ),
        header: [
            "detector",
            "fpr_max",
            "TPR there",
            "TPR @ 0.01",
            "TPR @ 0.05",
            "TPR @ 0.1",
            "mean TPR over support",
            "full AUC",
            "of which chord",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    };
    t.rows = detectors
        .iter()
        .map(|d| {
            let mut r = vec![d.detector.clone(), num(d.support.fpr_max, 3), num(d.support.tpr_at_fpr_max, 3)];
            r.extend(d.tpr_at_fpr.iter().map(|x| opt(x.tpr, 3)));
            r.extend([opt(d.support_mean_tpr, 3), num(d.auc, 3), num(d.auc_chord, 3)]);
            r
        })
        .collect();
    t
}

/// The ROC per negative stratum: counts, the primary comparison in each stratum and the claim's word.
fn strata_table(st: &crate::roc::StrataSummary) -> Table {
    let mut t = Table {
        caption: format!(
            "Negatives in strata (docs/statistics.md \"Negatives in strata\"): the same dangerous cases against each \
             kind of non-dangerous case; the primary comparison at the calibrated algorithm's RL ≥ 1 FPR in that \
             stratum (calm following = the main ROC; moderate braking = {}–{} g; calm-following offsets seeded \
             with {}). {}",
            num(st.moderate_band_g[0], 2),
            num(st.moderate_band_g[1], 2),
            st.offset_seed,
            st.verdict
        ),
        header: [
            "stratum",
            "negatives",
            "left out (short)",
            "clusters",
            "numbers",
            "matched FPR",
            "TPR RL ≥ 1",
            "TPR ttc",
            "TPR thw",
            "TPR tm",
            "RL ≥ 1 − ttc",
            "clustered 95 % CI",
            "clustered p",
            "claim",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    };
    t.rows = st
        .strata
        .iter()
        .map(|x| {
            let mut r = vec![
                x.stratum.name().to_string(),
                x.negatives.to_string(),
                x.negatives_short_exposure.to_string(),
                x.clusters.to_string(),
                x.evidence.clone(),
            ];
            match &x.primary {
                Some(p) => {
                    let row = |d: &str| p.rows.iter().find(|r| r.detector == d);
                    r.extend([num(p.matched_fpr, 3), num(p.algorithm_tpr, 3)]);
                    r.extend(["ttc", "thw", "tm"].map(|d| row(d).map_or("—".into(), |r| num(r.tpr, 3))));
                    let ttc = row("ttc");
                    r.extend([
                        ttc.map_or("—".into(), |r| num(r.diff, 3)),
                        ttc.map_or("—".into(), |r| iv(&r.diff_ci)),
                        ttc.map_or("—".into(), |r| pv(r.p)),
                    ]);
                }
                None => r.extend(std::iter::repeat_n("—".to_string(), 8)),
            }
            r.push(crate::roc::claim_word(&x.verdict).to_string());
            r
        })
        .collect();
    t
}

/// Fig. 13, the primary comparison and support tests (out of sample first where folds ran), AUC and operating
/// points.
pub fn roc(s: &RocSummary, figs: &Figures) -> RocSection {
    let (head, head_dets, head_ops) = match &s.out_of_sample {
        Some(o) => (&o.delong, &o.detectors, &o.operating_points),
        None => (&s.delong, &s.detectors, &s.operating_points),
    };
    let mut tables = evidence_tables(head);
    tables.push(support_table(head_dets, &head.evidence));
    tables.push(strata_table(&s.strata));
    if s.out_of_sample.is_some() {
        tables.extend(evidence_tables(&s.delong));
        tables.push(support_table(&s.detectors, &s.delong.evidence));
    }
    RocSection {
        n_dangerous: s.counts.dangerous,
        n_normal: s.counts.normal,
        figure: figs.fig13.clone(),
        auc: s
            .detectors
            .iter()
            .map(|d| AucRow {
                detector: format!("{} — {}", d.detector, d.description), auc: d.auc, ci: ci(&d.auc_ci)
            })
            .collect(),
        operating: head_ops
            .iter()
            .map(|o| OperatingRow {
                name: format!("{} (TP {} FN {} FP {} TN {}; {})", o.name, o.tp, o.fn_, o.fp, o.tn, head.evidence),
                tpr: o.tpr,
                fpr: o.fpr,
                lead_time_median_s: o.lead_time.median,
            })
            .collect(),
        delong: s
            .delong
            .comparisons
            .iter()
            .map(|c| DelongRow {
                a: c.a.clone(),
                b: c.b.clone(),
                auc_a: c.auc_a,
                auc_b: c.auc_b,
                diff: c.diff,
                ci: c.clustered.ci.map(|[lo, hi]| (lo, hi)),
                z: c.z,
                p: c.p,
                p_clustered: c.clustered.p,
                verdict: c.verdict.clone(),
            })
            .collect(),
        delong_claim: s.delong.risk_vs_ttc.clone(),
        alarm_window_s: s.exposure.alarm_window_s,
        short_exposure: s.exposure.short_cases.len(),
        verdict: s.verdict.clone(),
        min_lead_s: s.min_lead_s,
        bootstrap: format!(
            "cluster bootstrap, {} resamples of the {} ({}s; seed {}), percentile {} % intervals; p from \
             the bootstrap standard error against t with clusters − 1 df, none below {} clusters",
            s.bootstrap.replicates,
            crate::format::plural(head.clusters, "cluster"),
            head.cluster_by.name(),
            s.bootstrap.seed,
            num(s.bootstrap.level * 100.0, 0),
            crate::roc::MIN_CLUSTERS
        ),
        evidence: head.evidence.clone(),
        tables,
    }
}

/// Fig. 16 and its counts, when there were cut-ins.
pub fn cut_in(c: &crate::roc::cut_in::CutInStats, figs: &Figures) -> Option<Section> {
    if c.normal.events + c.dangerous.events + c.ambiguous.events == 0 {
        return None;
    }
    let mut t = Table {
        caption: "Cut-ins by lateral section of the target at the driver's braking onset".into(),
        header: ["label", "events"]
            .into_iter()
            .map(String::from)
            .chain(SECTIONS.iter().map(|s| s.to_string()))
            .chain(["no onset/section".into(), "share at or past the lane line".into()])
            .collect(),
        ..Default::default()
    };
    for (name, g) in [("normal", &c.normal), ("dangerous", &c.dangerous), ("ambiguous", &c.ambiguous)] {
        let mut r = vec![name.to_string(), g.events.to_string()];
        r.extend(g.by_section.iter().map(|k| k.to_string()));
        r.push(g.no_section.to_string());
        r.push(g.share_at_or_past_lane_line.map_or("—".into(), |x| format!("{} %", num(100.0 * x, 1))));
        t.rows.push(r);
    }
    Some(Section {
        title: "Cut-ins (section 3.3)".into(),
        paragraphs: vec![
            "The paper finds that most drivers start braking once the cutting-in target reaches the lane line, so \
             risk assessment of a cut-in starts at the crossing."
                .into(),
        ],
        tables: vec![t],
        figures: figs.fig16.iter().cloned().collect(),
    })
}

/// A JSON scalar as a table cell.
fn cell(v: &Value) -> String {
    match v {
        Value::Null => "—".into(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(f)) => num(f, 3),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        Value::Bool(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// A number as a table cell: three decimals, `—` where JSON would hold null (not finite).
fn real(x: f64) -> String {
    if x.is_finite() { num(x, 3) } else { "—".into() }
}

/// SVG figures in `dir` whose file name starts with `prefix`, sorted by name.
fn svg_figures(dir: &Path, prefix: &str, caption: impl Fn(&str) -> String) -> Vec<Figure> {
    let Ok(rd) = std::fs::read_dir(dir) else { return vec![] };
    let mut names: Vec<String> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(prefix) && n.ends_with(".svg"))
        .collect();
    names.sort();
    names
        .into_iter()
        .filter_map(|n| {
            let svg = std::fs::read_to_string(dir.join(&n)).ok()?;
            Some(Figure { caption: caption(n.trim_end_matches(".svg")), content: FigureContent::Svg(svg) })
        })
        .collect()
}

/// Headers of the metrics shown per simulated scenario and run (fields of `takeover::sim::Metrics`, in
/// [`metric_cells`]).
const SIM_METRICS: [&str; 8] = [
    "first RL ≥ 1 (s)",
    "max RL",
    "final dy (m)",
    "max |dy| (m)",
    "max |δ| (rad)",
    "min gap (m)",
    "peak decel (m/s²)",
    "final speed (m/s)",
];

/// The [`SIM_METRICS`] cells of one run. A car that came from behind and passed has a negative gap, which is no
/// collision: the gap cell says so.
fn metric_cells(m: &Metrics) -> [String; 8] {
    [
        m.t_first_risk.map_or_else(|| "—".into(), real),
        format!("L{}", m.max_rl),
        real(m.final_dy),
        real(m.max_abs_dy),
        real(m.max_abs_delta),
        match m.other_passed_t {
            Some(t) => format!("rear car passed at t = {} s", num(t, 2)),
            None => real(m.min_gap),
        },
        real(m.peak_decel),
        real(m.final_speed),
    ]
}

/// The paper's section 5 scenarios from the simulate stage's summary (figures from `dir`, its folder).
pub fn simulation(summary: &SimSummary, dir: &Path) -> Section {
    let mut t = Table {
        caption: "Closed-loop scenarios (paper section 5): scripted κ as in the paper vs κ from the online risk".into(),
        header: ["scenario", "κ"].into_iter().chain(SIM_METRICS).map(String::from).collect(),
        ..Default::default()
    };
    let mut figures = Vec::new();
    for sc in &summary.scenarios {
        let name = &sc.scenario;
        for (mode, m) in [("scripted", &sc.scripted), ("online", &sc.online)] {
            let mut r = vec![name.clone(), mode.to_string()];
            r.extend(metric_cells(m));
            t.rows.push(r);
        }
        let sub = dir.join(name);
        figures.extend(svg_figures(&sub, "", |f| format!("Scenario {name}: {f}")));
    }
    let paragraphs = summary.cut_in_braking.iter().cloned().collect();
    Section { title: "Simulation of the paper's scenarios".into(), paragraphs, tables: vec![t], figures }
}

/// Flattens the scalar leaves of a JSON object into (dotted key, value) pairs, skipping `skip` keys.
fn leaves<'a>(prefix: &str, v: &'a Value, skip: &[&str], out: &mut Vec<(String, &'a Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if skip.contains(&k.as_str()) {
                    continue;
                }
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                leaves(&key, x, skip, out);
            }
        }
        Value::Array(_) => {}
        _ => out.push((prefix.to_string(), v)),
    }
}

/// Replay of recorded events from the replay stage's summary (figures from `dir`, its folder). The table has
/// every scalar of the dangerous and normal groups of each variant (rows = metrics, columns = variants).
pub fn replay(file: &ReplaySummaryFile, dir: &Path) -> Section {
    let s = &file.summary;
    let names: Vec<String> = s.variants.iter().map(|x| x.variant.to_string()).collect();
    let mut keys: Vec<String> = Vec::new();
    let mut cols: Vec<Vec<(String, Value)>> = Vec::new();
    for x in &s.variants {
        let v = serde_json::to_value(x).unwrap_or_default();
        let mut l = Vec::new();
        leaves("", &v, &["variant", "all", "ambiguous"], &mut l);
        for (k, _) in &l {
            if !keys.contains(k) {
                keys.push(k.clone());
            }
        }
        cols.push(l.into_iter().map(|(k, v)| (k, v.clone())).collect());
    }
    let mut t = Table {
        caption: "Replay outcomes per driver variant (system off = driver alone, on = with the takeover controller)"
            .into(),
        header: std::iter::once("metric".to_string()).chain(names.iter().cloned()).collect(),
        ..Default::default()
    };
    for k in &keys {
        let mut r = vec![k.clone()];
        r.extend(cols.iter().map(|c| c.iter().find(|(kk, _)| kk == k).map_or_else(|| "—".into(), |(_, v)| cell(v))));
        t.rows.push(r);
    }
    let paragraphs = vec![
        format!(
            "{} events replayed, {} skipped (too short, missing lead data, lead lost, or gap and lead speed disagreeing).",
            s.events_replayed, s.events_skipped
        ),
        format!("`late` driver reaction delay: {} s.", real(file.settings.late_delay_s)),
    ];
    Section {
        title: "Replay of recorded events (counterfactual safety benefit)".into(),
        paragraphs,
        tables: vec![t],
        figures: svg_figures(dir, "replay_", |f| format!("Replay: {f}")),
    }
}
