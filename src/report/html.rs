//! One self-contained `report.html`: inline CSS, figures as inline SVG (or PNG as base64 data URIs), no scripts
//! and no external requests, so it opens offline and in a sandboxed browser.
//!
//! Sections, in pipeline order: run summary (trips, skipped trips with reasons, events by kind and label),
//! Table 1 (OLS of 1/TTC and TM at braking onset on speed: n, slope, intercept, SE, t, p, R², Durbin–Watson),
//! thresholds with bootstrap CIs, the calibration TOML, Fig. 6–7, ROC (Fig. 13) with AUC, the DeLong tests of
//! the AUC differences and operating points, cut-ins (Fig. 16), example time series (Fig. 9–12), and simulation / replay sections when present. Absent
//! stages are listed with their reason in the summary and their sections are left out.
//!
//! [`render`] is pure (data in, string out) and deterministic: no clock, no environment.

use std::fmt::Write as _;
use takeover::calibration::{Fit, Fits};

/// A figure for the page.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption under the figure.
    pub caption: String,
    /// The image.
    pub content: FigureContent,
}

/// Image data of a [`Figure`].
#[derive(Debug, Clone, PartialEq)]
pub enum FigureContent {
    /// An SVG document, inlined.
    Svg(String),
    /// PNG bytes, inlined as a base64 data URI.
    Png(Vec<u8>),
}

/// A plain table (cells are text and get escaped).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Caption above the table.
    pub caption: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// A free-form section (simulation, replay, …): paragraphs, tables, figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// Heading.
    pub title: String,
    /// Paragraphs of text.
    pub paragraphs: Vec<String>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Figures.
    pub figures: Vec<Figure>,
}

/// What happened to one pipeline stage.
#[derive(Debug, Clone, PartialEq)]
pub enum StageStatus {
    /// Ran; the note says what it produced.
    Done(String),
    /// Not run, with the reason.
    Skipped(String),
    /// Failed, with the error.
    Failed(String),
}

/// Events of one kind and label.
#[derive(Debug, Clone, PartialEq)]
pub struct EventCount {
    /// `car_following` or `cut_in`.
    pub kind: String,
    /// `dangerous`, `normal`, `ambiguous`.
    pub label: String,
    /// Number of events.
    pub n: usize,
}

/// The run summary at the top of the page.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunSummary {
    /// What the run read (folder, dataset).
    pub input: String,
    /// Tool and version.
    pub tool: String,
    /// Trips read successfully.
    pub trips_ok: usize,
    /// Trips skipped: (trip or file, reason).
    pub skipped: Vec<(String, String)>,
    /// Events by kind and label.
    pub events: Vec<EventCount>,
    /// Braking onsets inside events.
    pub onsets: usize,
    /// Each stage: (name, status).
    pub stages: Vec<(String, StageStatus)>,
    /// Settings that differ from the defaults, `table.key = value` (shown in the header; empty: all defaults).
    pub settings: Vec<String>,
}

/// A threshold with its bootstrap confidence interval.
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdRow {
    /// Dotted TOML key, e.g. `obvious_risk.intercept_p50`.
    pub name: String,
    /// What it means.
    pub meaning: String,
    /// Calibrated value.
    pub value: f64,
    /// 95 % percentile-bootstrap interval, when computed.
    pub ci: Option<(f64, f64)>,
    /// Unit.
    pub unit: String,
}

/// Calibration results.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CalibrationSection {
    /// Table 1.
    pub fits: Option<Fits>,
    /// Thresholds with CIs.
    pub thresholds: Vec<ThresholdRow>,
    /// Bootstrap description (replicates, seed).
    pub bootstrap_note: String,
    /// The calibration TOML as written.
    pub toml: String,
    /// Fig. 6 and Fig. 7.
    pub figures: Vec<Figure>,
}

/// AUC of one detector.
#[derive(Debug, Clone, PartialEq)]
pub struct AucRow {
    /// Detector name.
    pub detector: String,
    /// Area under the ROC curve.
    pub auc: f64,
    /// 95 % bootstrap interval.
    pub ci: Option<(f64, f64)>,
}

/// An operating point of the calibrated algorithm.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingRow {
    /// E.g. `RL ≥ 1`.
    pub name: String,
    /// True-positive rate.
    pub tpr: f64,
    /// False-positive rate.
    pub fpr: f64,
    /// Median warning lead time before the driver's onset, s.
    pub lead_time_median_s: Option<f64>,
}

/// A paired DeLong test of two detectors' AUCs.
#[derive(Debug, Clone, PartialEq)]
pub struct DelongRow {
    /// Detector a (risk sweep).
    pub a: String,
    /// Detector b.
    pub b: String,
    /// AUC of a.
    pub auc_a: f64,
    /// AUC of b.
    pub auc_b: f64,
    /// AUC a − AUC b.
    pub diff: f64,
    /// 95 % CI of the difference.
    pub ci: Option<(f64, f64)>,
    /// z statistic.
    pub z: Option<f64>,
    /// Two-sided p (plain DeLong, cases independent).
    pub p: Option<f64>,
    /// Two-sided p of the cluster-robust test (Obuchowski 1997).
    pub p_clustered: Option<f64>,
    /// Plain-words result (clustered test).
    pub verdict: String,
}

/// ROC results.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RocSection {
    /// Dangerous car-following events used.
    pub n_dangerous: usize,
    /// Normal car-following events used.
    pub n_normal: usize,
    /// Fig. 13.
    pub figure: Option<Figure>,
    /// AUC table.
    pub auc: Vec<AucRow>,
    /// Operating points.
    pub operating: Vec<OperatingRow>,
    /// DeLong tests of the AUC differences.
    pub delong: Vec<DelongRow>,
    /// Whether the data support "the risk algorithm beats TTC", in words.
    pub delong_claim: String,
    /// Alarm window of every case, s.
    pub alarm_window_s: f64,
    /// Cases left out of the main ROC for short exposure.
    pub short_exposure: usize,
    /// The verdict on the paper's claim (clustered; out of sample when folds were used).
    pub verdict: String,
    /// Minimum warning lead: every scored window ends this long before the onset, s.
    pub min_lead_s: f64,
    /// The bootstrap that gave the CIs and p values, in words (e.g. "cluster bootstrap, 2000 resamples of 12
    /// recordings").
    pub bootstrap: String,
    /// What the verdict's numbers are (`out of sample`, `in sample`, `external calibration`).
    pub evidence: String,
    /// Tables shown right after the verdict, the headline (out of sample wherever folds ran) first, each captioned
    /// with what its numbers are: the primary comparison, the support tests, where each curve ends.
    pub tables: Vec<Table>,
}

/// Everything the page shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Page title.
    pub title: String,
    /// Run summary.
    pub summary: RunSummary,
    /// Calibration, when the stage ran.
    pub calibration: Option<CalibrationSection>,
    /// ROC, when the stage ran.
    pub roc: Option<RocSection>,
    /// Cut-in statistics (Fig. 16 and a table), when there were cut-ins.
    pub cut_in: Option<Section>,
    /// Per-driver model, thresholds and the personalisation ROC (`by = "driver"`).
    pub drivers: Option<Section>,
    /// Example time series (Fig. 9–12).
    pub examples: Vec<Figure>,
    /// Simulation of the paper's scenarios, when present.
    pub simulation: Option<Section>,
    /// Replay of recorded events, when present.
    pub replay: Option<Section>,
    /// Everyday driving: alarm rates over the car following and the ordinary braking onsets, when present.
    pub everyday: Option<Section>,
}

/// Escapes text for HTML element content and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A number for a table cell: `digits` decimals, `—` for NaN, `∞` for infinities.
pub fn num(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "—".into()
    } else if v.is_infinite() {
        if v > 0.0 { "∞".into() } else { "−∞".into() }
    } else {
        let s = format!("{v:.digits$}");
        if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() { s[1..].to_string() } else { s }
    }
}

/// A p value: `< 0.001` below 0.001, else three decimals.
pub fn pval(p: f64) -> String {
    if p.is_finite() && p < 0.001 { "< 0.001".into() } else { num(p, 3) }
}

/// `[lo, hi]` or `—`.
pub fn interval(ci: Option<(f64, f64)>, digits: usize) -> String {
    ci.map_or_else(|| "—".into(), |(a, b)| format!("[{}, {}]", num(a, digits), num(b, digits)))
}

/// Standard base64 (RFC 4648) for data URIs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let idx = [(n >> 18) & 63, (n >> 12) & 63, (n >> 6) & 63, n & 63];
        for (i, k) in idx.iter().enumerate() {
            if i <= chunk.len() {
                out.push(char::from(A[*k as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Makes an SVG document inlinable and scalable: drops an XML prolog and adds a `viewBox` from the
/// `width`/`height` attributes when missing, so CSS can size it.
pub fn inline_svg(svg: &str) -> String {
    let body = match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => return String::new(),
    };
    let head_end = body.find('>').unwrap_or(body.len());
    let head = &body[..head_end];
    if head.contains("viewBox") {
        return body.to_string();
    }
    let attr = |name: &str| {
        let key = format!("{name}=\"");
        let i = head.find(&key)? + key.len();
        let j = head[i..].find('"')? + i;
        head[i..j].trim_end_matches("px").parse::<f64>().ok()
    };
    match (attr("width"), attr("height")) {
        (Some(w), Some(h)) => format!("<svg viewBox=\"0 0 {w} {h}\"{}", &body[4..]),
        _ => body.to_string(),
    }
}

const CSS: &str = r#"
:root { --ink:#1e1e1e; --muted:#666; --line:#ddd; --accent:#0072b2; --warn:#d55e00; --bg:#fafafa; }
* { box-sizing: border-box; }
body { margin:0; font:15px/1.5 "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; color:var(--ink); background:#fff; }
header { padding:24px 40px 16px; border-bottom:3px solid var(--accent); background:var(--bg); }
header h1 { margin:0 0 4px; font-size:26px; }
header p { margin:0; color:var(--muted); }
nav { padding:8px 40px; border-bottom:1px solid var(--line); font-size:14px; }
nav a { color:var(--accent); text-decoration:none; margin-right:18px; }
main { padding:8px 40px 40px; max-width:1200px; }
section { margin-top:28px; }
h2 { font-size:21px; border-bottom:1px solid var(--line); padding-bottom:4px; }
h3 { font-size:17px; margin-bottom:6px; }
table { border-collapse:collapse; margin:8px 0 16px; font-size:14px; }
caption { text-align:left; font-weight:bold; padding:4px 0; }
th, td { border:1px solid var(--line); padding:4px 10px; text-align:right; }
th { background:var(--bg); }
td:first-child, th:first-child { text-align:left; }
tr.paper td { color:var(--muted); font-style:italic; }
.ok { color:#009e73; } .skip { color:var(--muted); } .fail { color:var(--warn); font-weight:bold; }
figure { margin:16px 0 24px; }
figure svg, figure img { width:100%; max-width:1000px; height:auto; border:1px solid var(--line); }
figcaption { color:var(--muted); font-size:14px; margin-top:4px; max-width:1000px; }
pre { background:var(--bg); border:1px solid var(--line); padding:12px; overflow-x:auto; font-size:13px; }
.note { color:var(--muted); font-size:14px; }
"#;

fn table(out: &mut String, t: &Table) {
    out.push_str("<table>");
    if !t.caption.is_empty() {
        let _ = write!(out, "<caption>{}</caption>", esc(&t.caption));
    }
    out.push_str("<thead><tr>");
    for h in &t.header {
        let _ = write!(out, "<th>{}</th>", esc(h));
    }
    out.push_str("</tr></thead><tbody>\n");
    for r in &t.rows {
        out.push_str("<tr>");
        for c in r {
            let _ = write!(out, "<td>{}</td>", esc(c));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table>\n");
}

fn figure(out: &mut String, f: &Figure) {
    out.push_str("<figure>");
    match &f.content {
        FigureContent::Svg(svg) => out.push_str(&inline_svg(svg)),
        FigureContent::Png(bytes) => {
            let _ = write!(out, "<img alt=\"{}\" src=\"data:image/png;base64,{}\">", esc(&f.caption), base64(bytes));
        }
    }
    let _ = writeln!(out, "<figcaption>{}</figcaption></figure>", esc(&f.caption));
}

fn section(out: &mut String, id: &str, s: &Section) {
    let _ = writeln!(out, "<section id=\"{id}\"><h2>{}</h2>", esc(&s.title));
    for p in &s.paragraphs {
        let _ = writeln!(out, "<p>{}</p>", esc(p));
    }
    for t in &s.tables {
        table(out, t);
    }
    for f in &s.figures {
        figure(out, f);
    }
    out.push_str("</section>\n");
}

fn summary(out: &mut String, s: &RunSummary) {
    out.push_str("<section id=\"summary\"><h2>Run summary</h2>\n");
    let mut facts = Table { header: vec!["item".into(), "value".into()], ..Default::default() };
    facts.rows.push(vec!["input".into(), s.input.clone()]);
    facts.rows.push(vec!["tool".into(), s.tool.clone()]);
    facts.rows.push(vec!["trips read".into(), s.trips_ok.to_string()]);
    facts.rows.push(vec!["trips skipped".into(), s.skipped.len().to_string()]);
    facts.rows.push(vec!["events".into(), s.events.iter().map(|e| e.n).sum::<usize>().to_string()]);
    facts.rows.push(vec!["braking onsets in events".into(), s.onsets.to_string()]);
    table(out, &facts);

    out.push_str(
        "<h3>Pipeline stages</h3><table><thead><tr><th>stage</th><th>status</th><th>detail</th></tr></thead><tbody>\n",
    );
    for (name, st) in &s.stages {
        let (class, word, detail) = match st {
            StageStatus::Done(d) => ("ok", "done", d),
            StageStatus::Skipped(d) => ("skip", "skipped", d),
            StageStatus::Failed(d) => ("fail", "failed", d),
        };
        let _ =
            writeln!(out, "<tr><td>{}</td><td class=\"{class}\">{word}</td><td>{}</td></tr>", esc(name), esc(detail));
    }
    out.push_str("</tbody></table>\n");

    let kinds = ["car_following", "cut_in"];
    let labels = ["dangerous", "normal", "ambiguous"];
    let count = |k: &str, l: &str| s.events.iter().filter(|e| e.kind == k && e.label == l).map(|e| e.n).sum::<usize>();
    let mut t = Table { caption: "Events by kind and label".into(), ..Default::default() };
    t.header = std::iter::once("kind".to_string())
        .chain(labels.iter().map(|l| l.to_string()))
        .chain(["total".into()])
        .collect();
    for k in kinds {
        let cells: Vec<usize> = labels.iter().map(|l| count(k, l)).collect();
        let total: usize = cells.iter().sum();
        t.rows.push(
            std::iter::once(k.to_string())
                .chain(cells.iter().map(|c| c.to_string()))
                .chain([total.to_string()])
                .collect(),
        );
    }
    table(out, &t);

    if !s.skipped.is_empty() {
        let mut sk = Table {
            caption: "Skipped trips".into(),
            header: vec!["trip".into(), "reason".into()],
            ..Default::default()
        };
        sk.rows = s.skipped.iter().map(|(a, b)| vec![a.clone(), b.clone()]).collect();
        table(out, &sk);
    }
    out.push_str("</section>\n");
}

fn fit_row(name: &str, f: &Fit) -> Vec<String> {
    vec![
        name.into(),
        f.n.to_string(),
        num(f.slope, 4),
        num(f.intercept, 3),
        num(f.se_slope, 4),
        format!("t({}) = {}", f.n.saturating_sub(2), num(f.t, 3)),
        pval(f.p),
        num(f.r2, 3),
        num(f.durbin_watson, 3),
        if f.p < 0.05 { "yes".into() } else { "no".into() },
    ]
}

fn calibration(out: &mut String, c: &CalibrationSection) {
    out.push_str("<section id=\"calibration\"><h2>Calibration</h2>\n");
    if let Some(fits) = &c.fits {
        let mut t = Table {
            caption: "Table 1 — OLS of the measure at braking onset (dangerous car-following) on host speed".into(),
            header: [
                "measure",
                "n",
                "slope",
                "intercept",
                "SE(slope)",
                "t",
                "p (two-sided)",
                "R²",
                "Durbin–Watson",
                "speed dependent (p < 0.05)",
            ]
            .map(String::from)
            .to_vec(),
            ..Default::default()
        };
        t.rows.push(fit_row("1/TTC (1/s)", &fits.ittc));
        t.rows.push(fit_row("TM (s)", &fits.tm));
        table(out, &t);
        out.push_str("<p class=\"note\">Paper, Table 1 (n = 75): 1/TTC t(73) = −3.850, p &lt; 0.001, DW 2.022; TM t(73) = −1.193, p = 0.237, DW 1.867. Slopes in (1/s)/(m/s) and s/(m/s).</p>\n");
    }
    if !c.thresholds.is_empty() {
        let mut t = Table {
            caption: "Thresholds with 95 % percentile-bootstrap confidence intervals".into(),
            header: ["key", "meaning", "value", "95 % CI", "unit"].map(String::from).to_vec(),
            ..Default::default()
        };
        t.rows = c
            .thresholds
            .iter()
            .map(|r| vec![r.name.clone(), r.meaning.clone(), num(r.value, 3), interval(r.ci, 3), r.unit.clone()])
            .collect();
        table(out, &t);
        if !c.bootstrap_note.is_empty() {
            let _ = writeln!(out, "<p class=\"note\">{}</p>", esc(&c.bootstrap_note));
        }
    }
    for f in &c.figures {
        figure(out, f);
    }
    if !c.toml.is_empty() {
        let _ = writeln!(out, "<h3>calibration.toml</h3><pre>{}</pre>", esc(&c.toml));
    }
    out.push_str("</section>\n");
}

fn roc(out: &mut String, r: &RocSection) {
    out.push_str("<section id=\"roc\"><h2>ROC — TTC, THW, TM and the risk algorithm</h2>\n");
    let _ = writeln!(
        out,
        "<p>{} dangerous vs {} normal car-following cases, each scored over the same {} s: the {} s alarm window before the driver's braking onset (or a {} s stretch at a random offset inside a calm-following window without onset, the main ROC's negatives; the other strata of negatives are in the strata table) less its last {} s, so an alarm counts only when it leaves the driver at least that long; {} cases with less exposure are left out (listed in roc_summary.json).</p>",
        r.n_dangerous,
        r.n_normal,
        num(r.alarm_window_s - r.min_lead_s, 2),
        num(r.alarm_window_s, 0),
        num(r.alarm_window_s, 0),
        num(r.min_lead_s, 2),
        r.short_exposure
    );
    if !r.verdict.is_empty() {
        let _ = writeln!(out, "<p><strong>Verdict ({}):</strong> {}</p>", esc(&r.evidence), esc(&r.verdict));
    }
    if !r.bootstrap.is_empty() {
        let _ = writeln!(out, "<p>CIs and p values: {}.</p>", esc(&r.bootstrap));
    }
    for t in &r.tables {
        table(out, t);
    }
    if let Some(f) = &r.figure {
        figure(out, f);
    }
    if !r.auc.is_empty() {
        let mut t = Table {
            caption: "Full-range area under the ROC curve (in sample; descriptive only: it closes each curve with a chord from where it ends to (1, 1), and no verdict uses it)".into(),
            header: ["detector", "AUC", "95 % CI"].map(String::from).to_vec(),
            ..Default::default()
        };
        t.rows = r.auc.iter().map(|a| vec![a.detector.clone(), num(a.auc, 3), interval(a.ci, 3)]).collect();
        table(out, &t);
    }
    if !r.delong.is_empty() {
        let mut t = Table {
            caption: "DeLong test of the paired full-range AUC difference (in sample; descriptive only, chords included: not used by the verdict); clustered 95 % CI and p = cluster-robust (Obuchowski 1997), z = plain".into(),
            header: ["a", "b", "AUC a", "AUC b", "a − b", "clustered 95 % CI", "z", "plain p", "clustered p", "result"]
                .map(String::from)
                .to_vec(),
            ..Default::default()
        };
        let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".into(), f);
        t.rows = r
            .delong
            .iter()
            .map(|d| {
                vec![
                    d.a.clone(),
                    d.b.clone(),
                    num(d.auc_a, 3),
                    num(d.auc_b, 3),
                    num(d.diff, 3),
                    interval(d.ci, 3),
                    opt(d.z, &|z| num(z, 2)),
                    opt(d.p, &pval),
                    opt(d.p_clustered, &pval),
                    d.verdict.clone(),
                ]
            })
            .collect();
        table(out, &t);
        if !r.delong_claim.is_empty() {
            let _ = writeln!(
                out,
                "<p>The paper's claim that the risk algorithm beats TTC, in sample: {}</p>",
                esc(&r.delong_claim)
            );
        }
    }
    if !r.operating.is_empty() {
        let mut t = Table {
            caption: "Operating points of the calibrated algorithm (marked + in the figure)".into(),
            header: ["alarm", "TPR", "FPR", "median warning lead before onset (s)"].map(String::from).to_vec(),
            ..Default::default()
        };
        t.rows = r
            .operating
            .iter()
            .map(|o| {
                vec![
                    o.name.clone(),
                    num(o.tpr, 3),
                    num(o.fpr, 3),
                    o.lead_time_median_s.map_or("—".into(), |v| num(v, 2)),
                ]
            })
            .collect();
        table(out, &t);
    }
    out.push_str("</section>\n");
}

/// Renders the whole page.
pub fn render(r: &Report) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n",
        esc(&r.title)
    );
    let settings = if r.summary.settings.is_empty() {
        "settings: all defaults".to_string()
    } else {
        format!("settings that differ from the defaults: {}", r.summary.settings.join("; "))
    };
    let _ = writeln!(
        out,
        "<header><h1>{}</h1><p>{} · {}</p><p class=\"settings\">{}</p></header>",
        esc(&r.title),
        esc(&r.summary.tool),
        esc(&r.summary.input),
        esc(&settings)
    );
    let mut nav = vec![("summary", "Summary")];
    if r.calibration.is_some() {
        nav.push(("calibration", "Calibration"));
    }
    if r.roc.is_some() {
        nav.push(("roc", "ROC"));
    }
    if r.cut_in.is_some() {
        nav.push(("cut-in", "Cut-ins"));
    }
    if r.drivers.is_some() {
        nav.push(("drivers", "Drivers"));
    }
    if !r.examples.is_empty() {
        nav.push(("examples", "Example events"));
    }
    if r.simulation.is_some() {
        nav.push(("simulation", "Simulation"));
    }
    if r.replay.is_some() {
        nav.push(("replay", "Replay"));
    }
    if r.everyday.is_some() {
        nav.push(("everyday", "Everyday driving"));
    }
    out.push_str("<nav>");
    for (id, name) in nav {
        let _ = write!(out, "<a href=\"#{id}\">{name}</a>");
    }
    out.push_str("</nav>\n<main>\n");
    summary(&mut out, &r.summary);
    if let Some(c) = &r.calibration {
        calibration(&mut out, c);
    }
    if let Some(x) = &r.roc {
        roc(&mut out, x);
    }
    if let Some(s) = &r.cut_in {
        section(&mut out, "cut-in", s);
    }
    if let Some(s) = &r.drivers {
        section(&mut out, "drivers", s);
    }
    if !r.examples.is_empty() {
        out.push_str("<section id=\"examples\"><h2>Example dangerous car-following events (Fig. 9–12 style)</h2>\n");
        for f in &r.examples {
            figure(&mut out, f);
        }
        out.push_str("</section>\n");
    }
    if let Some(s) = &r.simulation {
        section(&mut out, "simulation", s);
    }
    if let Some(s) = &r.replay {
        section(&mut out, "replay", s);
    }
    if let Some(s) = &r.everyday {
        section(&mut out, "everyday", s);
    }
    out.push_str("</main>\n</body>\n</html>\n");
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn fit(n: u64, slope: f64, t: f64, p: f64) -> Fit {
        Fit { n, slope, intercept: 1.18, se_slope: 0.0186, t, p, r2: 0.169, durbin_watson: 2.022 }
    }

    fn small_report() -> Report {
        Report {
            title: "ndrisk report".into(),
            summary: RunSummary {
                input: "fixtures/logs".into(),
                tool: "ndrisk 0.1.0".into(),
                trips_ok: 3,
                skipped: vec![("trip_bad".into(), "ego.csv row 4: t not increasing (3.2 after 3.3)".into())],
                events: vec![
                    EventCount { kind: "car_following".into(), label: "dangerous".into(), n: 5 },
                    EventCount { kind: "car_following".into(), label: "normal".into(), n: 9 },
                    EventCount { kind: "cut_in".into(), label: "normal".into(), n: 2 },
                ],
                onsets: 7,
                stages: vec![
                    ("extract".into(), StageStatus::Done("16 events".into())),
                    ("simulate".into(), StageStatus::Skipped("not available in this build".into())),
                    ("replay".into(), StageStatus::Failed("<boom> & co".into())),
                ],
                settings: vec!["events.dangerous_decel_g = 0.18".into()],
            },
            calibration: Some(CalibrationSection {
                fits: Some(Fits { ittc: fit(75, -0.0717, -3.85, 0.00025), tm: fit(75, -0.01, -1.193, 0.237) }),
                thresholds: vec![ThresholdRow {
                    name: "potential_risk.tm_pr1".into(),
                    meaning: "PR1: TM at which 5 % of drivers braked".into(),
                    value: 1.4,
                    ci: Some((1.21, 1.62)),
                    unit: "s".into(),
                }],
                bootstrap_note: "2000 replicates, seed 7".into(),
                toml: "schema_version = 1\n[obvious_risk]\nslope = -0.0717\n".into(),
                figures: vec![Figure {
                    caption: "Fig. 6".into(),
                    content: FigureContent::Svg(
                        "<svg width=\"10\" height=\"5\" xmlns=\"http://www.w3.org/2000/svg\"></svg>".into(),
                    ),
                }],
            }),
            roc: Some(RocSection {
                n_dangerous: 5,
                n_normal: 9,
                figure: Some(Figure { caption: "Fig. 13".into(), content: FigureContent::Png(vec![137, 80, 78, 71]) }),
                auc: vec![AucRow { detector: "TTC".into(), auc: 0.8123, ci: Some((0.7, 0.9)) }],
                operating: vec![OperatingRow {
                    name: "RL ≥ 1".into(),
                    tpr: 0.8,
                    fpr: 0.111,
                    lead_time_median_s: Some(1.25),
                }],
                delong: vec![DelongRow {
                    a: "risk_thr1".into(),
                    b: "ttc".into(),
                    auc_a: 0.91,
                    auc_b: 0.8123,
                    diff: 0.0977,
                    ci: Some((0.031, 0.164)),
                    z: Some(2.88),
                    p: Some(0.004),
                    p_clustered: Some(0.02),
                    verdict: "risk_thr1 AUC higher than ttc (AUC 0.910 vs 0.812), clustered p = 0.020, 4 clusters"
                        .into(),
                }],
                delong_claim: "supported: every risk sweep has a significantly higher AUC than TTC at 5 %".into(),
                alarm_window_s: 15.0,
                short_exposure: 2,
                verdict: "in sample, clustered by recording (4 clusters): AUC vs TTC supported".into(),
                min_lead_s: 1.25,
                bootstrap: "cluster bootstrap, 2000 resamples of 4 recordings".into(),
                evidence: "in sample".into(),
                tables: vec![Table {
                    caption: "Primary comparison (in sample)".into(),
                    header: vec!["detector".into(), "TPR".into()],
                    rows: vec![vec!["ttc".into(), "0.700".into()]],
                }],
            }),
            cut_in: None,
            drivers: None,
            examples: vec![],
            simulation: None,
            replay: Some(Section { title: "Replay".into(), paragraphs: vec!["a < b".into()], ..Default::default() }),
            everyday: None,
        }
    }

    #[test]
    fn report_skeleton_and_tables_snapshot() {
        insta::assert_snapshot!(render(&small_report()));
    }

    #[test]
    fn absent_sections_are_left_out_cleanly() {
        let r = Report { title: "t".into(), ..Default::default() };
        let html = render(&r);
        assert!(html.contains("id=\"summary\""));
        for id in ["calibration", "roc", "cut-in", "examples", "simulation", "replay"] {
            assert!(!html.contains(&format!("id=\"{id}\"")), "{id} should be absent");
        }
    }

    #[test]
    fn no_external_requests() {
        let html = render(&small_report());
        for bad in ["http://", "https://", "<script", "<link", "@import"] {
            // The only URL allowed is the SVG namespace identifier, which is not fetched.
            let hits = html.matches(bad).count();
            let allowed = if bad == "http://" { html.matches("http://www.w3.org/2000/svg").count() } else { 0 };
            assert_eq!(hits, allowed, "{bad}");
        }
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        // RFC 4648 section 10 test vectors.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn inline_svg_adds_viewbox_and_drops_prolog() {
        let s = inline_svg("<?xml version=\"1.0\"?>\n<svg width=\"1000\" height=\"640\" xmlns=\"x\"><g/></svg>");
        assert!(s.starts_with("<svg viewBox=\"0 0 1000 640\" width=\"1000\""), "{s}");
    }

    #[test]
    fn numbers_format_without_negative_zero_or_nan() {
        assert_eq!(num(-0.0001, 2), "0.00");
        assert_eq!(num(f64::NAN, 2), "—");
        assert_eq!(num(f64::INFINITY, 2), "∞");
        assert_eq!(pval(0.0002), "< 0.001");
    }
}
