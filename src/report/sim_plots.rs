//! Figures of `ndrisk simulate` in the style of the paper's section 5:
//!
//! - Fig. 18 / Fig. 21: the weight factors κ₁ (driver) and κ₂ (system) over time, with the risk level below;
//! - Fig. 19 (lane change): lateral displacement with the driver's desired path, yaw angle, and the front-wheel
//!   angles of the driver, the system and their sum;
//! - Fig. 22 (cut-in): speed with the target's speed, accelerations of both players and their sum, and the gap.
//!
//! Each figure shows the run with the paper's scripted κ (solid) and the run with κ from the online risk
//! (dashed). Figures are plain data ([`PanelFigure`]) drawn by [`super::plots::render`] (SVG + PNG, atomic).

use super::plots::{
    DrawResult, FONT, Figure, FigureFiles, PlotError, chart, legend, legend_dashed, legend_line, mesh, padded_range,
    palette, render,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use takeover::sim::{Sample, Trace};

/// One curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (online run) or solid (scripted run).
    pub dashed: bool,
    /// (t, value) points.
    pub points: Vec<(f64, f64)>,
}

/// One panel (shared time axis).
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel caption.
    pub caption: String,
    /// y-axis description with unit.
    pub y_desc: String,
    /// Curves.
    pub curves: Vec<Curve>,
}

/// A figure of stacked panels over time.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelFigure {
    /// Title line.
    pub title: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Figure for PanelFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let (head, rest) = root.split_vertically(40);
        head.draw(&Text::new(self.title.clone(), (16, 10), (FONT, 22).into_font().color(&palette::INK)))?;
        let n = self.panels.len().max(1);
        let areas = rest.split_evenly((n, 1));
        let t_end = self
            .panels
            .iter()
            .flat_map(|p| p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0)))
            .fold(1.0_f64, f64::max);
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            let y = padded_range(panel.curves.iter().flat_map(|c| c.points.iter().map(|q| q.1)), 0.08, (0.0, 1.0));
            let mut c = chart(area, &panel.caption, (0.0, t_end), y)?;
            mesh(&mut c, "t (s)", &panel.y_desc)?;
            for curve in &panel.curves {
                let pts = curve.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite());
                if curve.dashed {
                    c.draw_series(DashedLineSeries::new(pts, 8, 5, curve.color.stroke_width(2)))?
                        .label(curve.label.clone())
                        .legend(legend_dashed(curve.color, 2));
                } else {
                    c.draw_series(LineSeries::new(pts, curve.color.stroke_width(2)))?
                        .label(curve.label.clone())
                        .legend(legend_line(curve.color, 2));
                }
            }
            legend(&mut c, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

fn curve(label: &str, color: RGBColor, dashed: bool, tr: &Trace, f: impl Fn(&Sample) -> f64) -> Curve {
    Curve { label: label.into(), color, dashed, points: tr.samples.iter().map(|s| (s.t, f(s))).collect() }
}

/// Fig. 18 / 21 style: κ₁, κ₂ and RL of the scripted and the online run.
pub fn kappa_figure(title: &str, scripted: &Trace, online: &Trace) -> PanelFigure {
    PanelFigure {
        title: title.into(),
        panels: vec![
            Panel {
                caption: "weight factors".into(),
                y_desc: "κ (–)".into(),
                curves: vec![
                    curve("κ1 driver, scripted", palette::BLUE, false, scripted, |s| s.kappa1),
                    curve("κ2 system, scripted", palette::RED, false, scripted, |s| s.kappa2),
                    curve("κ1 driver, online risk", palette::BLUE, true, online, |s| s.kappa1),
                    curve("κ2 system, online risk", palette::RED, true, online, |s| s.kappa2),
                ],
            },
            Panel {
                caption: "risk level assessed online".into(),
                y_desc: "RL (0–3)".into(),
                curves: vec![curve("RL", palette::GREY, false, online, |s| s.rl.index() as f64)],
            },
        ],
    }
}

/// Fig. 19 style (lane change).
pub fn lane_change_figure(title: &str, scripted: &Trace, online: &Trace) -> PanelFigure {
    PanelFigure {
        title: title.into(),
        panels: vec![
            Panel {
                caption: "lateral displacement".into(),
                y_desc: "d_y (m)".into(),
                curves: vec![
                    curve("driver's desired path", palette::GREY, true, scripted, |s| s.driver_target),
                    curve("vehicle, scripted κ", palette::BLUE, false, scripted, |s| s.dy),
                    curve("vehicle, online risk", palette::GREEN, true, online, |s| s.dy),
                ],
            },
            Panel {
                caption: "yaw angle".into(),
                y_desc: "ψ (rad)".into(),
                curves: vec![
                    curve("scripted κ", palette::BLUE, false, scripted, |s| s.psi),
                    curve("online risk", palette::GREEN, true, online, |s| s.psi),
                ],
            },
            Panel {
                caption: "front-wheel angle (scripted κ)".into(),
                y_desc: "δ (rad)".into(),
                curves: vec![
                    curve("driver δ_D", palette::ORANGE, false, scripted, |s| s.delta_d),
                    curve("system δ_A", palette::RED, false, scripted, |s| s.delta_a),
                    curve("applied δ_D + δ_A", palette::INK, false, scripted, |s| s.delta),
                    curve("applied, online risk", palette::GREEN, true, online, |s| s.delta),
                ],
            },
        ],
    }
}

/// Fig. 22 style (cut-in).
pub fn cut_in_figure(title: &str, scripted: &Trace, online: &Trace) -> PanelFigure {
    PanelFigure {
        title: title.into(),
        panels: vec![
            Panel {
                caption: "speed".into(),
                y_desc: "v (m/s)".into(),
                curves: vec![
                    curve("target vehicle", palette::GREY, true, scripted, |s| s.v_other),
                    curve("host, scripted κ", palette::BLUE, false, scripted, |s| s.v),
                    curve("host, online risk", palette::GREEN, true, online, |s| s.v),
                ],
            },
            Panel {
                caption: "acceleration (scripted κ)".into(),
                y_desc: "a (m/s²)".into(),
                curves: vec![
                    curve("driver u_D", palette::ORANGE, false, scripted, |s| s.accel_d),
                    curve("system u_A", palette::RED, false, scripted, |s| s.accel_a),
                    curve("applied u_D + u_A", palette::INK, false, scripted, |s| s.accel),
                    curve("applied, online risk", palette::GREEN, true, online, |s| s.accel),
                ],
            },
            Panel {
                caption: "gap".into(),
                y_desc: "gap (m)".into(),
                curves: vec![
                    curve("scripted κ", palette::BLUE, false, scripted, |s| s.gap),
                    curve("online risk", palette::GREEN, true, online, |s| s.gap),
                ],
            },
        ],
    }
}

/// Size of the result figures (three panels).
pub const RESULT_SIZE: (u32, u32) = (1000, 1000);
/// Size of the κ figures.
pub const KAPPA_SIZE: (u32, u32) = (1000, 700);

/// [`write_scenario_figures`] in the shape [`crate::replay::simulate::simulate`] calls it
/// ([`crate::replay::simulate::DrawScenario`]).
pub fn draw_scenario(dir: &Path, name: &str, lateral: bool, scripted: &Trace, online: &Trace) -> anyhow::Result<()> {
    write_scenario_figures(dir, name, lateral, scripted, online)?;
    Ok(())
}

/// Writes `DIR/kappa.{svg,png}` and `DIR/results.{svg,png}` for one scenario.
pub fn write_scenario_figures(
    dir: &Path,
    name: &str,
    lateral: bool,
    scripted: &Trace,
    online: &Trace,
) -> Result<Vec<FigureFiles>, PlotError> {
    let (fig_k, fig_r) = if lateral { ("Fig. 18", "Fig. 19") } else { ("Fig. 21", "Fig. 22") };
    let k = kappa_figure(&format!("{name}: weight factors ({fig_k} style)"), scripted, online);
    let r = if lateral {
        lane_change_figure(&format!("{name}: simulation results ({fig_r} style)"), scripted, online)
    } else {
        cut_in_figure(&format!("{name}: simulation results ({fig_r} style)"), scripted, online)
    };
    Ok(vec![render(&k, &dir.join("kappa"), KAPPA_SIZE)?, render(&r, &dir.join("results"), RESULT_SIZE)?])
}

#[cfg(test)]
mod tests {
    use super::*;
    use takeover::Calibration;
    use takeover::sim::{KappaMode, Scenario, SimSettings, run};

    #[test]
    fn writes_svg_and_png_with_labels() {
        let cal = Calibration::paper();
        let sc = Scenario::paper("cut-in-2").unwrap();
        let s = SimSettings::default();
        let a = run(&sc, KappaMode::Scripted, &cal, &s).unwrap();
        let b = run(&sc, KappaMode::Online, &cal, &s).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let files = write_scenario_figures(dir.path(), "cut-in-2", false, &a, &b).unwrap();
        assert_eq!(files.len(), 2);
        for f in &files {
            assert!(f.png_path.exists() && f.svg_path.exists());
        }
        assert!(files[1].svg.contains("v (m/s)") && files[1].svg.contains("system u_A"));
        assert!(files[0].svg.contains("κ2 system, scripted"));
    }
}
