//! Figures of `ndrisk replay`:
//!
//! - [`EventReplayFigure`]: one replayed event, system off vs on — gap (with the recorded gap), ego speed (with
//!   the recorded ego speed and the lead's speed), the privilege κ₂ of the system and the risk level RL.
//!   Time is relative to the replay start; the driver's recorded onset is the dashed line.
//! - [`ReductionHistogram`]: impact-speed reduction Δv = v_imp,off − v_imp,on over the events where the driver
//!   alone collides, one bar group per driver variant.
//!
//! Both draw plain data through [`super::plots::render`] (SVG + PNG, atomic writes);
//! [`draw_replay_figures`] draws them for a replay's worst events.

use super::plots::{
    DrawResult, FONT, Figure, chart, legend, legend_dashed, legend_line, mesh, no_data, padded_range, palette,
};
use crate::events::EventTables;
use crate::replay::sim::TraceSample;
use crate::replay::{self, ReplaySettings, System, Variant, summary};
use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One event replayed with the system off and on.
#[derive(Debug, Clone, PartialEq)]
pub struct EventReplayFigure {
    /// Title, e.g. `trip_0003 · event 7 · distracted`.
    pub title: String,
    /// Replay start (trip time), s; the x axis is t − t0.
    pub t0: f64,
    /// Driver's recorded onset (trip time), s.
    pub onset_t: Option<f64>,
    /// System-off run.
    pub off: Vec<TraceSample>,
    /// System-on run.
    pub on: Vec<TraceSample>,
}

fn series<'a>(
    tr: &'a [TraceSample],
    t0: f64,
    f: impl Fn(&TraceSample) -> f64 + 'a,
) -> impl Iterator<Item = (f64, f64)> + 'a {
    tr.iter().map(move |s| (s.t - t0, f(s))).filter(|p| p.1.is_finite())
}

impl Figure for EventReplayFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let t_end = self.off.iter().chain(&self.on).map(|s| s.t - self.t0).fold(0.0_f64, f64::max).max(1.0);
        let x = (0.0, t_end);
        let (head, rest) = root.split_vertically(40);
        head.draw(&Text::new(self.title.clone(), (16, 10), (FONT, 22).into_font().color(&palette::INK)))?;
        let h = rest.dim_in_pixel().1 as i32;
        let (p1, r) = rest.split_vertically(h * 36 / 100);
        let (p2, p3) = r.split_vertically(h * 36 / 100);
        let onset = self.onset_t.map(|o| o - self.t0);
        let both = || self.off.iter().chain(&self.on);

        // Gap.
        let y = padded_range(both().flat_map(|s| [s.gap, s.gap_rec]).chain([0.0]), 0.08, (0.0, 50.0));
        let mut c = chart(&p1, "gap", x, y)?;
        mesh(&mut c, "t − t0 (s)", "gap (m)")?;
        c.draw_series(LineSeries::new(series(&self.off, self.t0, |s| s.gap_rec), palette::GREY.stroke_width(1)))?
            .label("recorded")
            .legend(legend_line(palette::GREY, 1));
        c.draw_series(LineSeries::new(series(&self.off, self.t0, |s| s.gap), palette::RED.stroke_width(2)))?
            .label("system off")
            .legend(legend_line(palette::RED, 2));
        c.draw_series(LineSeries::new(series(&self.on, self.t0, |s| s.gap), palette::BLUE.stroke_width(2)))?
            .label("system on")
            .legend(legend_line(palette::BLUE, 2));
        c.draw_series(LineSeries::new([(x.0, 0.0), (x.1, 0.0)], palette::INK.stroke_width(1)))?;
        if let Some(o) = onset {
            c.draw_series(DashedLineSeries::new([(o, y.0), (o, y.1)], 6, 4, palette::INK.stroke_width(1)))?
                .label("driver's recorded onset")
                .legend(legend_dashed(palette::INK, 1));
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;

        // Speeds.
        let y = padded_range(both().flat_map(|s| [s.v_host, s.v_rec, s.v_target]).chain([0.0]), 0.08, (0.0, 30.0));
        let mut c = chart(&p2, "speed", x, y)?;
        mesh(&mut c, "t − t0 (s)", "speed (m/s)")?;
        c.draw_series(LineSeries::new(series(&self.off, self.t0, |s| s.v_target), palette::GREEN.stroke_width(2)))?
            .label("lead")
            .legend(legend_line(palette::GREEN, 2));
        c.draw_series(LineSeries::new(series(&self.off, self.t0, |s| s.v_rec), palette::GREY.stroke_width(1)))?
            .label("ego recorded")
            .legend(legend_line(palette::GREY, 1));
        c.draw_series(LineSeries::new(series(&self.off, self.t0, |s| s.v_host), palette::RED.stroke_width(2)))?
            .label("ego, system off")
            .legend(legend_line(palette::RED, 2));
        c.draw_series(LineSeries::new(series(&self.on, self.t0, |s| s.v_host), palette::BLUE.stroke_width(2)))?
            .label("ego, system on")
            .legend(legend_line(palette::BLUE, 2));
        legend(&mut c, SeriesLabelPosition::UpperRight)?;

        // κ₂ / Λ and RL / 3 of the system-on run.
        let lam = self.on.iter().map(|s| s.kappa1 + s.kappa2).fold(0.0_f64, f64::max);
        let lam = if lam > 0.0 { lam } else { 1.0 };
        let mut c = chart(&p3, "privilege and risk (system on)", x, (0.0, 1.05))?;
        mesh(&mut c, "t − t0 (s)", "κ₂/Λ, RL/3")?;
        if self.on.is_empty() {
            no_data(&mut c, x, (0.0, 1.05))?;
        }
        c.draw_series(LineSeries::new(
            series(&self.on, self.t0, |s| f64::from(s.rl) / 3.0),
            palette::ORANGE.stroke_width(2),
        ))?
        .label("RL / 3")
        .legend(legend_line(palette::ORANGE, 2));
        c.draw_series(LineSeries::new(series(&self.on, self.t0, |s| s.kappa2 / lam), palette::PURPLE.stroke_width(2)))?
            .label("κ₂ / Λ")
            .legend(legend_line(palette::PURPLE, 2));
        if let Some(o) = onset {
            c.draw_series(DashedLineSeries::new([(o, 0.0), (o, 1.05)], 6, 4, palette::INK.stroke_width(1)))?;
        }
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    }
}

/// Histogram of impact-speed reductions, one bar group per variant.
#[derive(Debug, Clone, PartialEq)]
pub struct ReductionHistogram {
    /// (variant name, Δv per event that collided without the system, m/s).
    pub groups: Vec<(String, Vec<f64>)>,
    /// Bin width, m/s.
    pub bin_mps: f64,
}

impl ReductionHistogram {
    /// Bin edges from 0 (reductions are ≥ 0 except for events the system made worse, clamped into the first bin
    /// only if they are within one bin; more negative values get their own bins).
    fn bins(&self) -> (f64, usize) {
        let w = if self.bin_mps.is_finite() && self.bin_mps > 0.0 { self.bin_mps } else { 1.0 };
        let all = self.groups.iter().flat_map(|g| g.1.iter().copied()).filter(|v| v.is_finite());
        let (lo, hi) = all.fold((0.0_f64, w), |(a, b), v| (a.min(v), b.max(v)));
        let lo = (lo / w).floor() * w;
        let n = (((hi - lo) / w).floor() as usize + 1).clamp(1, 200);
        (lo, n)
    }
}

impl Figure for ReductionHistogram {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let w = if self.bin_mps.is_finite() && self.bin_mps > 0.0 { self.bin_mps } else { 1.0 };
        let (lo, n) = self.bins();
        let mut counts = vec![vec![0usize; n]; self.groups.len()];
        for (gi, (_, vals)) in self.groups.iter().enumerate() {
            for &v in vals.iter().filter(|v| v.is_finite()) {
                let b = (((v - lo) / w).floor().max(0.0) as usize).min(n - 1);
                counts[gi][b] += 1;
            }
        }
        let ymax = counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f64;
        let x = (lo, lo + n as f64 * w);
        let mut c = chart(
            root,
            "impact-speed reduction by the system (events where the driver alone collides)",
            x,
            (0.0, ymax * 1.15),
        )?;
        mesh(&mut c, "Δv = v_impact,off − v_impact,on (m/s)", "events")?;
        let colors = [palette::BLUE, palette::ORANGE, palette::RED, palette::GREEN];
        let k = self.groups.len().max(1) as f64;
        for (gi, (name, vals)) in self.groups.iter().enumerate() {
            let color = colors[gi % colors.len()];
            let bars = counts[gi].iter().enumerate().filter(|(_, c)| **c > 0).map(|(b, &cnt)| {
                let x0 = lo + b as f64 * w + w * gi as f64 / k;
                Rectangle::new([(x0, 0.0), (x0 + w / k * 0.9, cnt as f64)], color.filled())
            });
            c.draw_series(bars)?.label(format!("{name} (n = {})", vals.len())).legend(legend_line(color, 8));
        }
        if self.groups.iter().all(|g| g.1.is_empty()) {
            no_data(&mut c, x, (0.0, ymax * 1.15))?;
        }
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    }
}

/// Draws the replay figures into `out`: `replay_event_<n>.svg|png` (the worst events by impact speed of the
/// driver alone, for the most demanding variant replayed, replayed again to trace them; `tables` and `cal` must be
/// the ones replayed) and `replay_impact_reduction.svg|png`.
pub fn draw_replay_figures(
    r: &crate::replay::stage::Replayed,
    out: &Path,
    tables: &EventTables,
    cal: &takeover::Calibration,
) -> anyhow::Result<()> {
    let settings = &r.file.settings;
    let factory = replay::system::factory(cal, settings)
        .with_context(|| format!("cannot build the takeover controller from {}", r.file.calibration))?;
    draw_figures(out, tables, &r.result, &r.file.summary, &r.variants, cal, settings, &factory)
}

#[allow(clippy::too_many_arguments)]
fn draw_figures(
    out: &Path,
    tables: &EventTables,
    result: &replay::ReplayResult,
    summ: &summary::ReplaySummary,
    variants: &[Variant],
    cal: &takeover::Calibration,
    settings: &ReplaySettings,
    factory: &replay::SystemFactory<'_>,
) -> anyhow::Result<()> {
    // Worst events: the most demanding variant asked for (distracted > late > as-recorded), by impact speed of
    // the driver alone, then by smallest gap; ties by (trip, event).
    let Some(&variant) = variants.iter().max() else { return Ok(()) };
    let mut offs: Vec<&replay::ReplayRow> =
        result.rows.iter().filter(|r| r.variant == variant && r.system == System::Off).collect();
    offs.sort_by(|a, b| {
        let ia = a.outcome.impact_speed.unwrap_or(f64::NEG_INFINITY);
        let ib = b.outcome.impact_speed.unwrap_or(f64::NEG_INFINITY);
        ib.total_cmp(&ia)
            .then(a.outcome.min_gap.total_cmp(&b.outcome.min_gap))
            .then((a.trip.as_str(), a.event_id).cmp(&(b.trip.as_str(), b.event_id)))
    });
    for (i, r) in offs.iter().take(settings.plot_worst_events).enumerate() {
        let Some((scene, off, on)) = replay::trace_event(tables, &r.trip, r.event_id, variant, cal, settings, factory)?
        else {
            continue;
        };
        let fig = EventReplayFigure {
            title: format!("{} · event {} · {} · {}", r.trip, r.event_id, r.label.as_str(), variant),
            t0: scene.t0(),
            onset_t: scene.onset_t,
            off,
            on,
        };
        super::plots::render(&fig, &out.join(format!("replay_event_{}", i + 1)), (1000, 900))?;
    }
    let groups = variants
        .iter()
        .map(|v| (v.to_string(), summ.reductions.get(v).map(|x| x.iter().map(|r| r.2).collect()).unwrap_or_default()))
        .collect();
    super::plots::render(
        &ReductionHistogram { groups, bin_mps: 1.0 },
        &out.join("replay_impact_reduction"),
        (1000, 600),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plots::render;

    fn sample(t: f64, gap: f64) -> TraceSample {
        TraceSample {
            t,
            gap,
            gap_rec: gap,
            v_host: 10.0,
            v_rec: 10.0,
            v_target: 8.0,
            accel: 0.0,
            u_d: 0.0,
            u_a: 0.0,
            kappa1: 0.1,
            kappa2: 0.0,
            rl: 1,
        }
    }

    #[test]
    fn figures_render_to_svg_and_png() {
        let dir = tempfile::tempdir().unwrap();
        let fig = EventReplayFigure {
            title: "t · event 1 · distracted".into(),
            t0: 10.0,
            onset_t: Some(12.0),
            off: (0..100).map(|i| sample(10.0 + i as f64 * 0.05, 20.0 - i as f64 * 0.2)).collect(),
            on: (0..100).map(|i| sample(10.0 + i as f64 * 0.05, 20.0 - i as f64 * 0.1)).collect(),
        };
        let f = render(&fig, &dir.path().join("ev"), (900, 900)).unwrap();
        assert!(f.svg.contains("system on") && f.png_path.exists());
        let h = ReductionHistogram {
            groups: vec![("distracted".into(), vec![1.0, 2.5, 9.0]), ("late".into(), vec![])],
            bin_mps: 2.0,
        };
        let f = render(&h, &dir.path().join("hist"), (800, 500)).unwrap();
        assert!(f.svg.contains("distracted (n = 3)"));
        // Empty input still draws a labelled chart.
        let e = ReductionHistogram { groups: vec![], bin_mps: 2.0 };
        assert!(render(&e, &dir.path().join("empty"), (800, 500)).is_ok());
    }
}
