//! The figure of `ndrisk alarms`: RL ≥ 1, 2 and 3 alarms per hour of car following in each speed band, one bar
//! group per band and one bar per calibration and level (the bands without exposure are left empty), drawn through
//! [`super::plots::render`] (SVG + PNG).

use super::plots::{DrawResult, FONT, Figure, chart, legend, legend_line, no_data, palette};
use crate::alarms::AlarmsSummary;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Alarm rates by speed band.
#[derive(Debug, Clone, PartialEq)]
pub struct AlarmRates {
    /// Band labels (e.g. `10–20 m/s`).
    pub bands: Vec<String>,
    /// One row per (calibration, level): its label and the rate per hour in each band (None without exposure).
    pub series: Vec<(String, Vec<Option<f64>>)>,
}

impl AlarmRates {
    /// From the summary: every calibration's RL ≥ 1, 2, 3 rates per band.
    pub fn of(s: &AlarmsSummary) -> Self {
        let bands = s
            .band_edges_mps
            .iter()
            .enumerate()
            .map(|(i, lo)| match s.band_edges_mps.get(i + 1) {
                Some(hi) => format!("{lo:.0}–{hi:.0} m/s"),
                None => format!("≥ {lo:.0} m/s"),
            })
            .collect();
        let mut series = Vec::new();
        for c in &s.calibrations {
            for k in 0..3 {
                series
                    .push((format!("{} RL≥{}", c.calibration, k + 1), c.bands.iter().map(|b| b.per_hour[k]).collect()));
            }
        }
        Self { bands, series }
    }
}

impl Figure for AlarmRates {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let nb = self.bands.len().max(1);
        let ymax = self.series.iter().flat_map(|(_, v)| v.iter().flatten()).copied().fold(0.0_f64, f64::max).max(1.0);
        let x = (-0.5, nb as f64 - 0.5);
        let mut c = chart(root, "alarms per hour of car following, by ego speed band", x, (0.0, ymax * 1.15))?;
        let band = |v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 {
                self.bands.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        c.configure_mesh()
            .x_desc("ego speed at the alarm's start")
            .y_desc("alarms per hour")
            .axis_desc_style((FONT, 19).into_font().color(&palette::INK))
            .label_style((FONT, 15).into_font().color(&palette::INK))
            .bold_line_style(palette::GRID.stroke_width(1))
            .light_line_style(palette::GRID.mix(0.4).stroke_width(1))
            .axis_style(palette::GREY.stroke_width(1))
            .disable_x_mesh()
            .x_labels(nb)
            .y_labels(8)
            .x_label_formatter(&band)
            .draw()?;
        let colors = [palette::BLUE, palette::ORANGE, palette::RED, palette::GREEN, palette::PURPLE, palette::GREY];
        let k = self.series.len().max(1) as f64;
        for (si, (name, rates)) in self.series.iter().enumerate() {
            let color = colors[si % colors.len()];
            let bars = rates.iter().enumerate().filter_map(|(b, r)| r.map(|r| (b, r))).map(|(b, r)| {
                let x0 = b as f64 - 0.45 + 0.9 * si as f64 / k;
                Rectangle::new([(x0, 0.0), (x0 + 0.9 / k * 0.9, r)], color.filled())
            });
            c.draw_series(bars)?.label(name.clone()).legend(legend_line(color, 8));
        }
        if self.series.iter().all(|(_, v)| v.iter().all(Option::is_none)) {
            no_data(&mut c, x, (0.0, ymax * 1.15))?;
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

/// Draws `out/alarms_rates.svg|png`.
pub fn draw_alarm_figure(s: &AlarmsSummary, out: &Path) -> anyhow::Result<()> {
    super::plots::render(&AlarmRates::of(s), &out.join("alarms_rates"), (1000, 600))?;
    Ok(())
}
