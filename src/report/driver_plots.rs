//! The per-driver forest plot (`calibrate --by driver`; docs/statistics.md "Per-driver thresholds"): each
//! driver's c_50 of eq. 4 (left) and PR2 threshold of eq. 6 (right) with its parametric-bootstrap interval,
//! drivers sorted by the estimate, the population's value as a dashed line.

use super::plots::{DrawResult, FONT, Figure, chart, palette, tick};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One driver's value with its interval (`lo`, `hi` = the estimate when no interval was computed).
#[derive(Debug, Clone, PartialEq)]
pub struct ForestRow {
    /// Driver id.
    pub driver: String,
    /// Estimate.
    pub value: f64,
    /// Interval.
    pub lo: f64,
    pub hi: f64,
}

/// One panel: a threshold of every driver and the population's.
#[derive(Debug, Clone, PartialEq)]
pub struct ForestPanel {
    /// Panel title.
    pub title: String,
    /// x axis description (with unit).
    pub x_desc: String,
    /// Drivers (drawn sorted by value).
    pub rows: Vec<ForestRow>,
    /// The population's threshold.
    pub population: f64,
}

/// The figure: two panels side by side.
#[derive(Debug, Clone, PartialEq)]
pub struct ForestFigure {
    /// Left and right panel.
    pub panels: [ForestPanel; 2],
}

/// Drivers labelled on the y axis at most (more are drawn, unlabelled).
const MAX_LABELS: usize = 40;

fn draw_panel<DB: DrawingBackend>(p: &ForestPanel, area: &DrawingArea<DB, Shift>) -> DrawResult {
    let mut rows = p.rows.clone();
    rows.sort_by(|a, b| a.value.total_cmp(&b.value).then_with(|| a.driver.cmp(&b.driver)));
    let finite = rows.iter().flat_map(|r| [r.lo, r.hi, r.value]).chain([p.population]).filter(|x| x.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (p.population - 1.0, p.population + 1.0) };
    let pad = 0.06 * (hi - lo);
    let n = rows.len().max(1) as f64;
    let mut c = chart(area, &p.title, (lo - pad, hi + pad), (-0.5, n - 0.5))?;
    let labels: Vec<String> = rows.iter().map(|r| r.driver.clone()).collect();
    let show = rows.len() <= MAX_LABELS;
    c.configure_mesh()
        .disable_y_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(if show { "driver" } else { "drivers (sorted)" })
        .y_labels(if show { rows.len().max(1) } else { 0 })
        .y_label_formatter(&|y: &f64| {
            let i = y.round();
            if show && (y - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_label_formatter(&tick)
        .axis_desc_style((FONT, 17).into_font().color(&palette::INK))
        .label_style((FONT, 13).into_font().color(&palette::INK))
        .bold_line_style(palette::GRID.stroke_width(1))
        .light_line_style(palette::GRID.mix(0.4).stroke_width(1))
        .axis_style(palette::GREY.stroke_width(1))
        .draw()?;
    c.draw_series(DashedLineSeries::new(
        [(p.population, -0.5), (p.population, n - 0.5)],
        8,
        6,
        palette::RED.stroke_width(2),
    ))?
    .label(format!("population {}", tick(&p.population)))
    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], palette::RED.stroke_width(2)));
    c.draw_series(
        rows.iter()
            .enumerate()
            .map(|(i, r)| PathElement::new([(r.lo, i as f64), (r.hi, i as f64)], palette::BLUE.stroke_width(2))),
    )?
    .label("driver: estimate and 95 % interval")
    .legend(|(x, y)| Circle::new((x + 10, y), 4, palette::BLUE.filled()));
    c.draw_series(rows.iter().enumerate().map(|(i, r)| Circle::new((r.value, i as f64), 4, palette::BLUE.filled())))?;
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .margin(10)
        .background_style(WHITE.mix(0.92))
        .border_style(palette::GREY.stroke_width(1))
        .label_font((FONT, 14).into_font().color(&palette::INK))
        .draw()?;
    Ok(())
}

impl Figure for ForestFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let areas = root.split_evenly((1, 2));
        for (p, a) in self.panels.iter().zip(&areas) {
            draw_panel(p, a)?;
        }
        Ok(())
    }
}

/// Height in pixels for `drivers` rows (at least the default figure's).
pub fn height(drivers: usize) -> u32 {
    let rows = u32::try_from(drivers.min(MAX_LABELS)).unwrap_or(40);
    (160 + 18 * rows).max(640)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn forest_plot_draws_every_driver_and_the_population_line() {
        let rows = |k: f64| {
            (0..5)
                .map(|i| ForestRow {
                    driver: format!("d{i:02}"),
                    value: k + 0.1 * f64::from(i),
                    lo: k - 0.2,
                    hi: k + 0.6,
                })
                .collect::<Vec<_>>()
        };
        let fig = ForestFigure {
            panels: [
                ForestPanel { title: "c50".into(), x_desc: "1/TTC (1/s)".into(), rows: rows(1.0), population: 1.18 },
                ForestPanel { title: "PR2".into(), x_desc: "TM (s)".into(), rows: rows(0.5), population: 0.5 },
            ],
        };
        let dir = tempfile::tempdir().unwrap();
        let f = super::super::plots::render(&fig, &dir.path().join("forest"), (1000, height(5))).unwrap();
        for d in ["d00", "d04", "population 1.18", "population 0.5"] {
            assert!(f.svg.contains(d), "{d} missing from the SVG");
        }
        assert!(f.png_path.exists());
    }
}
