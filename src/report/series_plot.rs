//! Fig. 9–12 style time series of one dangerous car-following event: host and relative speed, TM with the
//! eq. 6 thresholds, 1/TTC with the eq. 5 thresholds max(ittc_p(v), thr_i) (which move with speed), and a strip
//! of the combined risk level RL (eq. 7). Time is relative to the driver's braking onset (dashed line), so
//! "the algorithm warned x s before the driver braked" is read off directly.
//!
//! [`ExampleSeries::from_event`] derives everything from an event's aligned series and a calibration through
//! `takeover::risk` (the one implementation of eqs. 5–7); [`pick_examples`] chooses the paper's mix of cases.

use super::plots::{DrawResult, FONT, Figure, Glyph, Marker, chart, glyph, legend, mesh, padded_range, palette, tick};
use crate::events::{EventSeries, Label};
use plotters::coord::Shift;
use plotters::prelude::*;
use takeover::Calibration;
use takeover::risk::{RiskAssessor, obvious_thresholds, potential_thresholds};

/// Seconds of history shown before the onset (the paper's Fig. 11–12 show PR1 > 10 s before braking).
pub const HISTORY_S: f64 = 25.0;
/// Seconds shown after the onset.
pub const AFTER_S: f64 = 5.0;

/// One example event ready to draw. All vectors have the length of `t`; NaN where the lead was not seen.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExampleSeries {
    /// Panel title, e.g. `trip_0003 · event 7`.
    pub title: String,
    /// Time relative to the braking onset (or to the event start without onset), s.
    pub t: Vec<f64>,
    /// Host speed v_h, m/s.
    pub v_host: Vec<f64>,
    /// Relative speed v_r = v_t − v_h, m/s.
    pub v_rel: Vec<f64>,
    /// TM (eq. 3), s.
    pub tm: Vec<f64>,
    /// 1/TTC, s⁻¹.
    pub ittc: Vec<f64>,
    /// eq. 5 thresholds OR1..OR3 at each sample's speed, s⁻¹.
    pub or_thresholds: Vec<[f64; 3]>,
    /// eq. 6 thresholds PR1..PR3 at each sample's speed, s.
    pub pr_thresholds: Vec<[f64; 3]>,
    /// Risk level 0–3 (eq. 7).
    pub rl: Vec<u8>,
    /// Whether `t = 0` is the driver's braking onset.
    pub has_onset: bool,
}

impl ExampleSeries {
    /// Builds the figure data of one event, cut to [onset − HISTORY_S, onset + AFTER_S].
    pub fn from_event(series: &EventSeries, onset_t: Option<f64>, cal: &Calibration, title: &str) -> Self {
        let assessor = RiskAssessor::new(cal);
        let t0 = onset_t.or_else(|| series.t.first().copied()).unwrap_or(0.0);
        let mut out = ExampleSeries { title: title.to_string(), has_onset: onset_t.is_some(), ..Default::default() };
        let n = series.t.len();
        let get = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        for i in 0..n {
            let t = series.t[i] - t0;
            if !(-HISTORY_S..=AFTER_S).contains(&t) {
                continue;
            }
            let (vh, vt, gap) = (get(&series.v_host, i), get(&series.v_target, i), get(&series.gap, i));
            let seen = vt.is_finite() && gap.is_finite() && gap > 0.0;
            out.t.push(t);
            out.v_host.push(vh);
            out.v_rel.push(if seen { vt - vh } else { f64::NAN });
            out.tm.push(if seen { get(&series.tm, i) } else { f64::NAN });
            out.ittc.push(if seen { get(&series.ittc, i) } else { f64::NAN });
            let v = if vh.is_finite() { vh } else { 0.0 };
            out.or_thresholds.push(obvious_thresholds(v, &cal.obvious_risk));
            out.pr_thresholds.push(potential_thresholds(v, &cal.potential_risk));
            out.rl.push(if seen && vh.is_finite() {
                assessor.assess(takeover::Lead::Gap(gap), vh, vt).rl.index() as u8
            } else {
                0
            });
        }
        out
    }

    /// Time of the first sample at RL ≥ 1 (relative time), if any.
    pub fn first_warning(&self) -> Option<f64> {
        self.t.iter().zip(&self.rl).find(|(_, r)| **r >= 1).map(|(t, _)| *t)
    }
}

/// Picks up to `k` example dangerous car-following events with an onset, in the paper's spirit: half with the
/// largest closing speed at the start of the shown window (Fig. 9–10), half with the smallest (stable
/// following, Fig. 11–12). Ties break on (trip, event_id); the result is deterministic.
/// `events` are (series, label, onset_t) triples.
pub fn pick_examples<'a>(events: &[(&'a EventSeries, Label, Option<f64>)], k: usize) -> Vec<(&'a EventSeries, f64)> {
    let mut cands: Vec<(&EventSeries, f64, f64)> = events
        .iter()
        .filter(|(_, l, o)| *l == Label::Dangerous && o.is_some_and(f64::is_finite))
        .filter_map(|(s, _, o)| {
            let onset = (*o)?;
            let closing =
                s.t.iter()
                    .enumerate()
                    .find(|(_, t)| **t >= onset - HISTORY_S)
                    .and_then(|(i, _)| Some(s.v_host.get(i)? - s.v_target.get(i)?))
                    .filter(|c| c.is_finite())?;
            Some((*s, onset, closing))
        })
        .collect();
    cands.sort_by(|a, b| b.2.total_cmp(&a.2).then_with(|| (&a.0.trip, a.0.event_id).cmp(&(&b.0.trip, b.0.event_id))));
    let mut out: Vec<(&EventSeries, f64)> = Vec::new();
    let (mut hi, mut lo) = (0usize, cands.len());
    while out.len() < k && hi < lo {
        if out.len() % 2 == 0 {
            out.push((cands[hi].0, cands[hi].1));
            hi += 1;
        } else {
            lo -= 1;
            out.push((cands[lo].0, cands[lo].1));
        }
    }
    out
}

/// Splits a series into finite runs (NaN breaks the line) and clamps ±∞ / off-scale values to `y`.
fn runs(t: &[f64], v: &[f64], y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![];
    let mut cur = vec![];
    for (a, b) in t.iter().zip(v) {
        if a.is_nan() || b.is_nan() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        } else {
            cur.push((*a, b.clamp(y.0, y.1)));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Draws one (possibly broken) line; only the first run carries the legend entry.
fn draw_line<'a, DB: DrawingBackend + 'a>(
    c: &mut super::plots::Chart2d<'a, DB>,
    t: &[f64],
    v: &[f64],
    y: (f64, f64),
    color: RGBColor,
    dashed: bool,
    label: &str,
) -> DrawResult {
    let style = color.stroke_width(if dashed { 2 } else { 3 });
    let mut first = true;
    let rs = runs(t, v, y);
    for run in rs {
        let anno = if dashed {
            c.draw_series(DashedLineSeries::new(run, 7, 5, style))?
        } else {
            c.draw_series(LineSeries::new(run, style))?
        };
        if first {
            let g = if dashed { Glyph::Dashed(24) } else { Glyph::Line(24) };
            anno.label(label).legend(glyph(g, style));
            first = false;
        }
    }
    Ok(())
}

/// Vertical markers: the onset and the first RL ≥ 1.
fn markers<'a, DB: DrawingBackend + 'a>(
    c: &mut super::plots::Chart2d<'a, DB>,
    s: &ExampleSeries,
    y: (f64, f64),
) -> DrawResult {
    if s.has_onset {
        c.draw_series(DashedLineSeries::new([(0.0, y.0), (0.0, y.1)], 6, 4, palette::INK.stroke_width(2)))?;
    }
    if let Some(w) = s.first_warning() {
        c.draw_series(DashedLineSeries::new([(w, y.0), (w, y.1)], 3, 3, palette::PURPLE.stroke_width(2)))?;
    }
    Ok(())
}

/// RL colours: none, level 1, 2, 3.
const RL_COLORS: [RGBColor; 4] = [RGBColor(240, 240, 240), RGBColor(240, 228, 66), palette::ORANGE, palette::RED];

impl Figure for ExampleSeries {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let x = padded_range(self.t.iter().copied(), 0.0, (-HISTORY_S, AFTER_S));
        let (h, _) = root.dim_in_pixel();
        let head = 72u32.min(h / 8);
        let (title, rest) = root.split_vertically(head);
        let mut sub = format!("{} — v, TM and 1/TTC", self.title);
        if let Some(w) = self.first_warning().filter(|_| self.has_onset) {
            sub.push_str(&format!("; RL ≥ 1 first at {w:+.1} s relative to braking onset"));
        }
        title.draw_text(&sub, &(FONT, 22).into_font().color(&palette::INK), (16, 12))?;
        let ph = rest.dim_in_pixel().1;
        let strip = (ph / 9).max(60);
        let panel = (ph - strip) / 3;
        let (p1, r) = rest.split_vertically(panel);
        let (p2, r) = r.split_vertically(panel);
        let (p3, p4) = r.split_vertically(panel);
        let xd = "time relative to the driver's braking onset (s)";

        // Speeds.
        let y = padded_range(self.v_host.iter().chain(&self.v_rel).copied().chain([0.0]), 0.08, (-5.0, 30.0));
        let mut c = chart(&p1, "", x, y)?;
        mesh(&mut c, "", "speed (m/s)")?;
        draw_line(&mut c, &self.t, &self.v_host, y, palette::BLUE, false, "v_h host speed")?;
        draw_line(&mut c, &self.t, &self.v_rel, y, palette::ORANGE, false, "v_r relative speed (target − host)")?;
        markers(&mut c, self, y)?;
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;

        // TM with eq. 6 thresholds.
        let pr: [Vec<f64>; 3] = std::array::from_fn(|k| self.pr_thresholds.iter().map(|a| a[k]).collect());
        let pr1 = pr[0].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pr3 = pr[2].iter().copied().fold(f64::INFINITY, f64::min);
        let (pr1, pr3) = if pr1.is_finite() { (pr1, pr3) } else { (1.4, 0.0) };
        let y = padded_range(self.tm.iter().copied().chain([pr1 + 1.5, pr3 - 0.5]), 0.05, (-1.0, 3.0));
        let y = (y.0.max(pr3 - 3.0), y.1.min(pr1 + 4.0));
        let mut c = chart(&p2, "", x, y)?;
        mesh(&mut c, "", "TM (s)")?;
        draw_line(&mut c, &self.t, &self.tm, y, palette::BLUE, false, "TM (eq. 3)")?;
        for (k, (name, color)) in
            [("PR1", palette::GREEN), ("PR2", palette::ORANGE), ("PR3", palette::RED)].iter().enumerate()
        {
            draw_line(&mut c, &self.t, &pr[k], y, *color, true, &format!("{name} threshold (eq. 6)"))?;
        }
        markers(&mut c, self, y)?;
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;

        // 1/TTC with eq. 5 thresholds.
        let or: [Vec<f64>; 3] = std::array::from_fn(|k| self.or_thresholds.iter().map(|a| a[k]).collect());
        let or3 = or[2].iter().copied().fold(0.0f64, f64::max);
        let y = padded_range(self.ittc.iter().copied().chain([-0.1, or3 * 1.1]), 0.05, (-0.5, 2.0));
        let y = (y.0.max(-1.0), y.1.min(or3 * 2.5).max(0.5));
        let mut c = chart(&p3, "", x, y)?;
        mesh(&mut c, "", "1/TTC (1/s)")?;
        draw_line(&mut c, &self.t, &self.ittc, y, palette::BLUE, false, "1/TTC")?;
        for (k, (name, color)) in
            [("OR1", palette::GREEN), ("OR2", palette::ORANGE), ("OR3", palette::RED)].iter().enumerate()
        {
            draw_line(&mut c, &self.t, &or[k], y, *color, true, &format!("{name} threshold max(ittc_p, thr) (eq. 5)"))?;
        }
        markers(&mut c, self, y)?;
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;

        // RL strip.
        let mut c = ChartBuilder::on(&p4)
            .margin_left(16)
            .margin_right(16)
            .margin_bottom(4)
            .x_label_area_size(50)
            .y_label_area_size(72)
            .build_cartesian_2d(x.0..x.1, 0.0..1.0)?;
        c.configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_labels(10)
            .x_desc(xd)
            .x_label_formatter(&tick)
            .y_desc("RL")
            .axis_desc_style((FONT, 19).into_font().color(&palette::INK))
            .label_style((FONT, 15).into_font().color(&palette::INK))
            .bold_line_style(palette::GRID.stroke_width(1))
            .light_line_style(TRANSPARENT)
            .draw()?;
        let rects = self
            .t
            .windows(2)
            .zip(&self.rl)
            .map(|(w, r)| Rectangle::new([(w[0], 0.0), (w[1], 1.0)], RL_COLORS[usize::from((*r).min(3))].filled()));
        c.draw_series(rects)?;
        if self.has_onset {
            c.draw_series(DashedLineSeries::new([(0.0, 0.0), (0.0, 1.0)], 6, 4, palette::INK.stroke_width(2)))?;
        }
        if let Some(w) = self.first_warning() {
            c.draw_series(DashedLineSeries::new([(w, 0.0), (w, 1.0)], 3, 3, palette::PURPLE.stroke_width(2)))?;
        }
        // Key, on the second title line.
        let font = (FONT, 15).into_font().color(&palette::INK);
        let ky = 52;
        let mut kx = 16;
        for (k, color) in RL_COLORS.iter().enumerate() {
            title.draw(&Rectangle::new([(kx, ky - 7), (kx + 18, ky + 7)], color.filled()))?;
            title.draw(&Rectangle::new([(kx, ky - 7), (kx + 18, ky + 7)], palette::GREY.stroke_width(1)))?;
            title.draw_text(&format!("RL{k}"), &font, (kx + 24, ky - 8))?;
            kx += 76;
        }
        let keys = [
            (Glyph::Dashed(28), palette::INK.stroke_width(2), "driver's braking onset"),
            (Glyph::Dashed(28), palette::PURPLE.stroke_width(2), "first RL ≥ 1 (algorithm warns)"),
        ];
        for (g, style, text) in keys {
            kx += 10;
            title.draw(&Marker { at: (kx, ky), glyph: g, style })?;
            title.draw_text(text, &font, (kx + 36, ky - 8))?;
            kx += 36 + 9 * text.chars().count() as i32;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::report::plots::render;

    fn series(trip: &str, id: u32, closing: f64) -> EventSeries {
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.1).collect();
        let v_host: Vec<f64> = t.iter().map(|t| 15.0 - if *t > 20.0 { 2.0 * (t - 20.0) } else { 0.0 }).collect();
        let v_target: Vec<f64> = t.iter().map(|t| 15.0 - closing * (1.0 - t / 30.0)).collect();
        let gap: Vec<f64> = t.iter().map(|t| 30.0 - t * 0.8).collect();
        let k = Calibration::paper().kinematics;
        let ittc = gap.iter().zip(&v_host).zip(&v_target).map(|((g, h), v)| takeover::risk::inverse_ttc(*g, *h, *v));
        let tm = gap.iter().zip(&v_host).zip(&v_target).map(|((g, h), v)| takeover::risk::time_margin(*g, *h, *v, &k));
        let mut s = EventSeries { trip: trip.into(), event_id: id, ..Default::default() };
        s.ittc = ittc.collect();
        s.tm = tm.collect();
        s.thw = vec![f64::NAN; t.len()];
        s.a_host = vec![0.0; t.len()];
        s.dy = vec![0.0; t.len()];
        s.gap = gap;
        s.v_host = v_host;
        s.v_target = v_target;
        s.t = t;
        s.gap[50] = f64::NAN;
        s
    }

    #[test]
    fn example_series_uses_takeover_risk_levels_and_draws() {
        let s = series("trip_a", 1, 5.0);
        let cal = Calibration::paper();
        let ex = ExampleSeries::from_event(&s, Some(20.0), &cal, "trip_a · event 1");
        assert_eq!(ex.t.len(), ex.rl.len());
        assert!(ex.t[0] >= -HISTORY_S - 1e-9 && *ex.t.last().unwrap() <= AFTER_S + 1e-9);
        assert!(ex.v_rel[50].is_nan(), "sample with a missing gap must not invent a relative speed");
        // RL is takeover's eq. 7 on the same sample.
        let i = 100;
        let a = RiskAssessor::new(&cal).assess(takeover::Lead::from_gap(s.gap[i]), s.v_host[i], s.v_target[i]);
        let j = ex.t.iter().position(|t| (t - (s.t[i] - 20.0)).abs() < 1e-9).unwrap();
        assert_eq!(ex.rl[j] as usize, a.rl.index());
        let dir = tempfile::tempdir().unwrap();
        let f = render(&ex, &dir.path().join("fig09"), (1000, 900)).unwrap();
        assert!(f.svg.contains("braking onset") && f.png_path.exists());
    }

    #[test]
    fn pick_examples_mixes_high_and_low_closing_speed() {
        let ss: Vec<EventSeries> = (0..6).map(|i| series("t", i, i as f64)).collect();
        let evs: Vec<_> = ss.iter().map(|s| (s, Label::Dangerous, Some(20.0))).collect();
        let picked = pick_examples(&evs, 4);
        let ids: Vec<u32> = picked.iter().map(|(s, _)| s.event_id).collect();
        // Closing speed at the window start grows with the id: two largest and two smallest.
        assert_eq!(ids, vec![5, 0, 4, 1]);
    }
}
