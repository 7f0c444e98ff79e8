//! The paper's figures, drawn with plotters into an SVG and a PNG each (same drawing code, two backends).
//!
//! - Fig. 6: 1/TTC at braking onset of dangerous car-following events vs host speed, the OLS line of Table 1 and
//!   the three percentile lines of eq. 4, ittc_p(v) = slope·v + c_p, with the eq. 5 floors thr1..thr3.
//! - Fig. 7: TM (eq. 3) at onset vs host speed with the three eq. 6 thresholds (horizontal unless the
//!   calibration made them speed dependent).
//! - Fig. 13: ROC of TTC, THW, TM and the risk algorithm (RL ≥ 1, eq. 7) swept over thr1 and over PR1; the
//!   calibrated operating points are marked '+', as in the paper.
//! - Fig. 16: lateral section y0..y4 of the cutting-in target at the driver's braking onset, normal vs dangerous.
//!
//! Fig. 9–12 (example time series) are in [`super::series_plot`]. Every function takes plain data and an output
//! *stem* (`DIR/fig06_ittc`): it writes `stem.svg` and `stem.png` atomically and returns the SVG text, so the
//! HTML report can inline it. Non-finite values are skipped, empty inputs give an empty, labelled chart.

use crate::atomic::write_file as write_atomic;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use takeover::calibration::{ObviousRisk, PotentialRisk};

/// Errors while drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed (font, backend).
    #[error("cannot draw figure {figure}: {message}")]
    Draw {
        /// Figure stem.
        figure: String,
        /// Backend message.
        message: String,
    },
    /// Writing the file failed.
    #[error("cannot write figure {path}: {source}")]
    Io {
        /// Output file.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
}

/// A drawing failure inside one figure, before the figure name is attached.
#[derive(Debug)]
pub struct DrawFailure(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawFailure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// Result of drawing on one backend.
pub type DrawResult = Result<(), DrawFailure>;

/// The files of one written figure.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureFiles {
    /// `stem.svg`.
    pub svg_path: PathBuf,
    /// `stem.png`.
    pub png_path: PathBuf,
    /// The SVG document (for inlining in HTML).
    pub svg: String,
}

/// Default figure size in pixels.
pub const FIG_SIZE: (u32, u32) = (1000, 640);

/// Something that draws itself on any plotters backend.
pub trait Figure {
    /// Draw on `root` (already white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// Draws `fig` to `stem.svg` and `stem.png` (atomic writes) and returns the SVG text.
pub fn render<F: Figure>(fig: &F, stem: &Path, size: (u32, u32)) -> Result<FigureFiles, PlotError> {
    let name = stem.display().to_string();
    let draw_err = |e: DrawFailure| PlotError::Draw { figure: name.clone(), message: e.0 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.into()))?;
        fig.draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.into()))?;
    }
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let io = |path: &Path| {
        let p = path.display().to_string();
        move |source| PlotError::Io { path: p, source }
    };
    write_atomic(&svg_path, svg.as_bytes()).map_err(io(&svg_path))?;
    // The bitmap backend picks the encoder from the extension: the temporary file must end in `.png`.
    let tmp = crate::atomic::AtomicFile::with_suffix(&png_path, ".png").map_err(io(&png_path))?;
    {
        let root = BitMapBackend::new(tmp.temp_path(), size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.into()))?;
        fig.draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.into()))?;
    }
    tmp.commit().map_err(io(&png_path))?;
    Ok(FigureFiles { svg_path, png_path, svg })
}

// ---------------------------------------------------------------------------------------------------------
// Shared style
// ---------------------------------------------------------------------------------------------------------

/// Colour-blind-friendly palette (Okabe–Ito), used consistently across figures.
pub mod palette {
    use plotters::style::RGBColor;
    /// Blue: data points, TTC.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Orange: 50th percentile / level 2, THW.
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Green: 5th percentile / level 1, TM.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Vermillion: 95th percentile / level 3, dangerous.
    pub const RED: RGBColor = RGBColor(213, 94, 0);
    /// Purple: risk algorithm swept over thr1.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Sky blue: normal events.
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    /// Dark grey: regression, reference lines.
    pub const GREY: RGBColor = RGBColor(90, 90, 90);
    /// Light grey: grid.
    pub const GRID: RGBColor = RGBColor(225, 225, 225);
    /// Almost black text.
    pub const INK: RGBColor = RGBColor(30, 30, 30);
}

/// Font family of every text.
pub const FONT: &str = "sans-serif";

pub(crate) type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart with a caption, axis label areas and a light grid, on f64 × f64.
pub(crate) fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart2d<'a, DB>, DrawFailure> {
    let mut b = ChartBuilder::on(area);
    if !caption.is_empty() {
        b.caption(caption, (FONT, 24).into_font().color(&palette::INK));
    }
    let c = b.margin(16).x_label_area_size(54).y_label_area_size(72).build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    Ok(c)
}

/// Grid, tick labels and axis descriptions (with units).
pub(crate) fn mesh<DB: DrawingBackend>(c: &mut Chart2d<'_, DB>, x_desc: &str, y_desc: &str) -> DrawResult {
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FONT, 19).into_font().color(&palette::INK))
        .label_style((FONT, 15).into_font().color(&palette::INK))
        .bold_line_style(palette::GRID.stroke_width(1))
        .light_line_style(palette::GRID.mix(0.4).stroke_width(1))
        .axis_style(palette::GREY.stroke_width(1))
        .max_light_lines(4)
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    Ok(())
}

/// Tick label: at most two decimals, trailing zeros dropped (`5`, `0.33`, `-0.5`).
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.2}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" { "0".into() } else { s }
}

/// The legend box.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(c: &mut Chart2d<'a, DB>, pos: SeriesLabelPosition) -> DrawResult {
    c.configure_series_labels()
        .position(pos)
        .margin(12)
        .background_style(WHITE.mix(0.92))
        .border_style(palette::GREY.stroke_width(1))
        .label_font((FONT, 15).into_font().color(&palette::INK))
        .draw()?;
    Ok(())
}

/// Shapes drawn in pixel space around one anchor point (legend glyphs and the '+' marker).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Glyph {
    /// A horizontal line of this length, starting at the anchor.
    Line(i32),
    /// A dashed horizontal line of this length, starting at the anchor.
    Dashed(i32),
    /// A '+' of this half-size centred on the anchor (the paper's marker for the risk algorithm).
    Plus(i32),
    /// A filled box of this half-height, starting at the anchor.
    Box(i32),
    /// A hollow circle of this radius centred on the anchor + radius.
    Circle(i32),
}

/// A [`Glyph`] at a coordinate: an element that works on every backend (no `DB` in its type).
#[derive(Debug, Clone, Copy)]
pub struct Marker<C> {
    /// Anchor (data coordinate, or pixels for legends).
    pub at: C,
    /// Shape.
    pub glyph: Glyph,
    /// Colour and width.
    pub style: ShapeStyle,
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a Marker<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> std::iter::Once<&'a C> {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Marker<C> {
    fn draw<I: Iterator<Item = (i32, i32)>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), plotters_backend::DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else { return Ok(()) };
        let st = &self.style;
        match self.glyph {
            Glyph::Line(len) => backend.draw_line((x, y), (x + len, y), st)?,
            Glyph::Dashed(len) => {
                let mut a = 0;
                while a < len {
                    backend.draw_line((x + a, y), (x + (a + 6).min(len), y), st)?;
                    a += 10;
                }
            }
            Glyph::Plus(s) => {
                backend.draw_line((x - s, y), (x + s, y), st)?;
                backend.draw_line((x, y - s), (x, y + s), st)?;
            }
            Glyph::Box(h) => backend.draw_rect((x, y - h), (x + 2 * h + 6, y + h), st, true)?,
            Glyph::Circle(r) => backend.draw_circle((x, y), r as u32, st, false)?,
        }
        Ok(())
    }
}

/// A legend-glyph closure for `.legend(...)`.
pub(crate) fn glyph(g: Glyph, style: ShapeStyle) -> impl Fn((i32, i32)) -> Marker<(i32, i32)> {
    move |(x, y)| {
        let at = match g {
            Glyph::Plus(s) | Glyph::Circle(s) => (x + 12 - s / 2, y),
            _ => (x, y),
        };
        Marker { at, glyph: g, style }
    }
}

/// Legend glyph: a short solid line.
pub(crate) fn legend_line(color: RGBColor, width: u32) -> impl Fn((i32, i32)) -> Marker<(i32, i32)> {
    glyph(Glyph::Line(24), color.stroke_width(width))
}

/// Legend glyph: a short dashed line.
pub(crate) fn legend_dashed(color: RGBColor, width: u32) -> impl Fn((i32, i32)) -> Marker<(i32, i32)> {
    glyph(Glyph::Dashed(24), color.stroke_width(width))
}

/// A '+' marker of half-size `s` pixels at `at`.
pub(crate) fn plus(at: (f64, f64), s: i32, style: ShapeStyle) -> Marker<(f64, f64)> {
    Marker { at, glyph: Glyph::Plus(s), style }
}

/// `[lo, hi]` of the finite values with a relative pad; `fallback` when there are none; never empty.
pub(crate) fn padded_range(values: impl IntoIterator<Item = f64>, pad: f64, fallback: (f64, f64)) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return fallback;
    }
    let span = (hi - lo).max(1e-9);
    let (lo, hi) = (lo - pad * span, hi + pad * span);
    if hi - lo < 1e-6 { (lo - 0.5, hi + 0.5) } else { (lo, hi) }
}

/// Draws "no data" in the middle of a chart.
pub(crate) fn no_data<DB: DrawingBackend>(c: &mut Chart2d<'_, DB>, x: (f64, f64), y: (f64, f64)) -> DrawResult {
    let style = (FONT, 22).into_font().color(&palette::GREY);
    c.draw_series(std::iter::once(Text::new("no data", ((x.0 + x.1) / 2.0, (y.0 + y.1) / 2.0), style)))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// Fig. 6 and Fig. 7 — measures at braking onset vs speed
// ---------------------------------------------------------------------------------------------------------

/// One dangerous car-following onset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetPoint {
    /// Host speed at onset, m/s.
    pub v: f64,
    /// 1/TTC at onset, s⁻¹.
    pub ittc: f64,
    /// TM at onset, s.
    pub tm: f64,
}

/// An OLS line of Table 1 (for drawing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Slope.
    pub slope: f64,
    /// Intercept.
    pub intercept: f64,
    /// Two-sided p of the slope.
    pub p: f64,
}

/// Fig. 6 input.
#[derive(Debug, Clone, PartialEq)]
pub struct IttcFigure {
    /// Dangerous car-following onsets.
    pub onsets: Vec<OnsetPoint>,
    /// The OLS fit of 1/TTC on speed.
    pub fit: Option<LineFit>,
    /// Calibrated eq. 4 lines and eq. 5 floors.
    pub obvious: ObviousRisk,
}

/// Fig. 7 input.
#[derive(Debug, Clone, PartialEq)]
pub struct TmFigure {
    /// Dangerous car-following onsets.
    pub onsets: Vec<OnsetPoint>,
    /// The OLS fit of TM on speed.
    pub fit: Option<LineFit>,
    /// Calibrated eq. 6 thresholds.
    pub potential: PotentialRisk,
}

/// Samples `f` over `[x0, x1]` for a straight or kinked line.
fn sample_line(x: (f64, f64), f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    const N: usize = 200;
    (0..=N).map(|i| x.0 + (x.1 - x.0) * i as f64 / N as f64).map(|v| (v, f(v))).collect()
}

/// Keeps the points of a densely sampled line that lie inside `y` (off-scale parts are not drawn).
fn clip_y(points: Vec<(f64, f64)>, y: (f64, f64)) -> Vec<(f64, f64)> {
    points.into_iter().filter(|(_, b)| b.is_finite() && *b >= y.0 && *b <= y.1).collect()
}

fn speed_range(onsets: &[OnsetPoint]) -> (f64, f64) {
    let hi = onsets.iter().map(|o| o.v).filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    (0.0, if hi > 0.0 { (hi * 1.08).ceil() } else { 30.0 })
}

fn p_text(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

impl Figure for IttcFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let o = &self.obvious;
        let x = speed_range(&self.onsets);
        let line = |c: f64| move |v: f64| if o.speed_dependent { o.slope * v + c } else { c };
        let y = padded_range(
            self.onsets.iter().map(|p| p.ittc).chain([0.0, o.floor_or3 * 1.1, line(o.intercept_p95)(x.0)]),
            0.06,
            (-0.5, 2.0),
        );
        let y = (y.0, y.1.min(line(o.intercept_p95)(x.0).max(o.floor_or3) * 1.6).max(y.0 + 0.5));
        let mut c = chart(root, "Fig. 6 — 1/TTC at braking onset vs host speed (dangerous car-following)", x, y)?;
        mesh(&mut c, "host speed v_h at onset (m/s)", "1/TTC at onset (1/s)")?;
        let finite: Vec<_> =
            self.onsets.iter().filter(|p| p.v.is_finite() && p.ittc.is_finite() && p.ittc <= y.1).collect();
        c.draw_series(finite.iter().map(|p| Circle::new((p.v, p.ittc), 4, palette::BLUE.stroke_width(2))))?
            .label(format!("braking onsets (n = {})", self.onsets.len()))
            .legend(glyph(Glyph::Circle(4), palette::BLUE.stroke_width(2)));
        let lines = [
            ("95th pct (eq. 4)", o.intercept_p95, o.floor_or3, "thr3", palette::RED),
            ("50th pct (eq. 4)", o.intercept_p50, o.floor_or2, "thr2", palette::ORANGE),
            ("5th pct (eq. 4)", o.intercept_p5, o.floor_or1, "thr1", palette::GREEN),
        ];
        for (name, c_p, floor, thr, color) in lines {
            let f = line(c_p);
            let label = if o.speed_dependent {
                format!("{name}: {:.4}·v + {c_p:.2}", o.slope)
            } else {
                format!("{name}: {c_p:.2} (not speed dependent)")
            };
            c.draw_series(LineSeries::new(clip_y(sample_line(x, f), y), color.stroke_width(3)))?
                .label(label)
                .legend(legend_line(color, 3));
            c.draw_series(DashedLineSeries::new([(x.0, floor), (x.1, floor)], 8, 6, color.stroke_width(2)))?
                .label(format!("{thr} = {floor:.2} 1/s (eq. 5 floor)"))
                .legend(legend_dashed(color, 2));
        }
        if let Some(fit) = self.fit.filter(|f| f.slope.is_finite() && f.intercept.is_finite()) {
            let f = |v: f64| fit.slope * v + fit.intercept;
            c.draw_series(LineSeries::new(clip_y(sample_line(x, f), y), palette::INK.stroke_width(2)))?
                .label(format!("OLS: {:.4}·v + {:.3} ({})", fit.slope, fit.intercept, p_text(fit.p)))
                .legend(legend_line(palette::INK, 2));
        }
        if finite.is_empty() {
            no_data(&mut c, x, y)?;
        }
        legend(&mut c, SeriesLabelPosition::LowerLeft)?;
        Ok(())
    }
}

impl Figure for TmFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let p = &self.potential;
        let x = speed_range(&self.onsets);
        let y = padded_range(
            self.onsets.iter().map(|o| o.tm).chain([p.tm_pr1, p.tm_pr3, p.tm_pr1 + 1.0, p.tm_pr3 - 0.5]),
            0.06,
            (-1.0, 3.0),
        );
        let mut c =
            chart(root, "Fig. 7 — time margin TM at braking onset vs host speed (dangerous car-following)", x, y)?;
        mesh(&mut c, "host speed v_h at onset (m/s)", "TM at onset (s), eq. 3")?;
        let finite: Vec<_> = self.onsets.iter().filter(|o| o.v.is_finite() && o.tm.is_finite()).collect();
        c.draw_series(finite.iter().map(|o| Circle::new((o.v, o.tm), 4, palette::BLUE.stroke_width(2))))?
            .label(format!("braking onsets (n = {})", self.onsets.len()))
            .legend(glyph(Glyph::Circle(4), palette::BLUE.stroke_width(2)));
        let levels = [
            ("PR1", p.tm_pr1, "5 % braked", palette::GREEN),
            ("PR2", p.tm_pr2, "50 % braked", palette::ORANGE),
            ("PR3", p.tm_pr3, "95 % braked", palette::RED),
        ];
        for (name, th, what, color) in levels {
            let f = |v: f64| if p.speed_dependent { th + p.slope * v } else { th };
            let label = if p.speed_dependent {
                format!("{name}: TM ≤ {th:.2} + {:.4}·v s ({what})", p.slope)
            } else {
                format!("{name}: TM ≤ {th:.2} s ({what}, eq. 6)")
            };
            c.draw_series(LineSeries::new(clip_y(sample_line(x, f), y), color.stroke_width(3)))?
                .label(label)
                .legend(legend_line(color, 3));
        }
        if let Some(fit) = self.fit.filter(|f| f.slope.is_finite() && f.intercept.is_finite()) {
            let f = |v: f64| fit.slope * v + fit.intercept;
            c.draw_series(DashedLineSeries::new(clip_y(sample_line(x, f), y), 8, 6, palette::INK.stroke_width(2)))?
                .label(format!("OLS: {:.4}·v + {:.3} ({})", fit.slope, fit.intercept, p_text(fit.p)))
                .legend(legend_dashed(palette::INK, 2));
        }
        if finite.is_empty() {
            no_data(&mut c, x, y)?;
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------------------
// Fig. 13 — ROC
// ---------------------------------------------------------------------------------------------------------

/// How a ROC curve is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurveStyle {
    /// A line (threshold detectors TTC, THW, TM).
    Line,
    /// '+' markers joined by a thin line (the risk algorithm's sweeps).
    Plus,
}

/// One ROC curve: (fpr, tpr) points over a threshold sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RocCurve {
    /// Legend name, e.g. `TTC` or `RL≥1 over thr1`.
    pub detector: String,
    /// Area under the curve (shown in the legend).
    pub auc: Option<f64>,
    /// (false-positive rate, true-positive rate), any order.
    pub points: Vec<(f64, f64)>,
    /// Line or markers.
    pub style: CurveStyle,
}

/// A marked operating point (the calibrated algorithm at RL ≥ 1, RL ≥ 2).
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// Legend name.
    pub label: String,
    /// False-positive rate.
    pub fpr: f64,
    /// True-positive rate.
    pub tpr: f64,
}

/// Fig. 13 input.
#[derive(Debug, Clone, PartialEq)]
pub struct RocFigure {
    /// Curves.
    pub curves: Vec<RocCurve>,
    /// Calibrated operating points.
    pub operating_points: Vec<OperatingPoint>,
    /// Dangerous / normal event counts (subtitle).
    pub n_dangerous: usize,
    /// Normal events.
    pub n_normal: usize,
}

const CURVE_COLORS: [RGBColor; 6] =
    [palette::BLUE, palette::ORANGE, palette::GREEN, palette::PURPLE, palette::RED, palette::SKY];

impl Figure for RocFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let (x, y) = ((0.0, 1.0), (0.0, 1.02));
        let caption =
            format!("Fig. 13 — ROC on {} dangerous vs {} normal car-following events", self.n_dangerous, self.n_normal);
        let mut c = chart(root, &caption, x, y)?;
        mesh(&mut c, "false-positive rate (normal events alarmed)", "true-positive rate (dangerous events detected)")?;
        c.draw_series(DashedLineSeries::new([(0.0, 0.0), (1.0, 1.0)], 4, 6, palette::GREY.mix(0.7).stroke_width(1)))?
            .label("chance")
            .legend(legend_dashed(palette::GREY, 1));
        for (i, curve) in self.curves.iter().enumerate() {
            let color = CURVE_COLORS[i % CURVE_COLORS.len()];
            let mut pts: Vec<(f64, f64)> =
                curve.points.iter().copied().filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            let label = match curve.auc {
                Some(a) if a.is_finite() => format!("{} (AUC {a:.3})", curve.detector),
                _ => curve.detector.clone(),
            };
            match curve.style {
                CurveStyle::Line => {
                    c.draw_series(LineSeries::new(pts, color.stroke_width(3)))?
                        .label(label)
                        .legend(legend_line(color, 3));
                }
                CurveStyle::Plus => {
                    c.draw_series(LineSeries::new(pts.clone(), color.mix(0.6).stroke_width(1)))?;
                    c.draw_series(pts.into_iter().map(|p| plus(p, 5, color.stroke_width(2))))?
                        .label(label)
                        .legend(glyph(Glyph::Plus(6), color.stroke_width(2)));
                }
            }
        }
        for op in self.operating_points.iter().filter(|o| o.fpr.is_finite() && o.tpr.is_finite()) {
            c.draw_series(std::iter::once(plus((op.fpr, op.tpr), 11, palette::INK.stroke_width(4))))?
                .label(format!("{}: TPR {:.2}, FPR {:.2}", op.label, op.tpr, op.fpr))
                .legend(glyph(Glyph::Plus(8), palette::INK.stroke_width(3)));
            let text = (FONT, 15).into_font().color(&palette::INK);
            c.draw_series(std::iter::once(
                EmptyElement::at((op.fpr, op.tpr)) + Text::new(op.label.clone(), (12, 6), text),
            ))?;
        }
        if self.curves.is_empty() {
            no_data(&mut c, x, y)?;
        }
        legend(&mut c, SeriesLabelPosition::LowerRight)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------------------
// Fig. 16 — cut-in lateral section at onset
// ---------------------------------------------------------------------------------------------------------

/// Fig. 16 input: cut-ins with a braking onset per section y0..y4 (y2 = lane line, y3/y4 inside the ego lane).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CutInFigure {
    /// Normal cut-ins per section.
    pub normal: [u64; 5],
    /// Dangerous cut-ins per section.
    pub dangerous: [u64; 5],
}

/// What each section means (docs/events.md §5).
pub const SECTION_NAMES: [&str; 5] =
    ["y0 (adjacent lane)", "y1 (outer quarter)", "y2 (lane line)", "y3 (inner quarter)", "y4 (ego lane)"];

impl Figure for CutInFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let share = |counts: &[u64; 5]| {
            let n: u64 = counts.iter().sum();
            counts.map(|k| if n == 0 { 0.0 } else { 100.0 * k as f64 / n as f64 })
        };
        let (sn, sd) = (share(&self.normal), share(&self.dangerous));
        let top = sn.iter().chain(&sd).fold(0.0f64, |a, &b| a.max(b));
        let y_hi = if top > 0.0 { (top * 1.18 / 10.0).ceil() * 10.0 } else { 100.0 };
        let mut c = ChartBuilder::on(root)
            .caption(
                "Fig. 16 — lateral section of the cutting-in target at braking onset",
                (FONT, 24).into_font().color(&palette::INK),
            )
            .margin(16)
            .x_label_area_size(54)
            .y_label_area_size(72)
            .build_cartesian_2d(0.0..5.0, 0.0..y_hi)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_desc("section of the target at the driver's braking onset (quarter lane widths)")
            .y_desc("share of cut-ins in the group (%)")
            .x_labels(11)
            .x_label_formatter(&section_label)
            .y_label_formatter(&tick)
            .max_light_lines(2)
            .axis_desc_style((FONT, 19).into_font().color(&palette::INK))
            .label_style((FONT, 15).into_font().color(&palette::INK))
            .bold_line_style(palette::GRID.stroke_width(1))
            .light_line_style(palette::GRID.mix(0.4).stroke_width(1))
            .axis_style(palette::GREY.stroke_width(1))
            .draw()?;
        // The lane line (y2 is the section on the line), drawn under the bars.
        c.draw_series(DashedLineSeries::new([(2.5, 0.0), (2.5, y_hi)], 8, 6, palette::GREY.stroke_width(2)))?
            .label("lane line")
            .legend(legend_dashed(palette::GREY, 2));
        let n = |k: &[u64; 5]| k.iter().sum::<u64>();
        let groups = [
            (format!("normal (n = {})", n(&self.normal)), sn, self.normal, 0.12, palette::SKY),
            (format!("dangerous (n = {})", n(&self.dangerous)), sd, self.dangerous, 0.5, palette::RED),
        ];
        let text = (FONT, 14).into_font().color(&palette::INK).pos(text_anchor_bottom());
        for (label, shares, counts, off, color) in groups {
            c.draw_series((0..5).map(|i| {
                let x0 = i as f64 + off;
                Rectangle::new([(x0, 0.0), (x0 + 0.38, shares[i])], color.filled())
            }))?
            .label(label)
            .legend(glyph(Glyph::Box(6), color.filled()));
            c.draw_series((0..5).map(|i| {
                Text::new(format!("{}", counts[i]), (i as f64 + off + 0.19, shares[i] + y_hi * 0.01), text.clone())
            }))?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .margin(12)
            .background_style(WHITE.mix(0.92))
            .border_style(palette::GREY.stroke_width(1))
            .label_font((FONT, 15).into_font().color(&palette::INK))
            .draw()?;
        Ok(())
    }
}

/// Tick label of the bar chart: the section name at each bar-group centre (0.5, 1.5, …), nothing elsewhere.
fn section_label(v: &f64) -> String {
    let half = (v * 2.0).round();
    if (v * 2.0 - half).abs() < 1e-6 && half as i64 % 2 == 1 {
        SECTION_NAMES.get((half as usize - 1) / 2).map_or(String::new(), |s| s.to_string())
    } else {
        String::new()
    }
}

fn text_anchor_bottom() -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    Pos::new(HPos::Center, VPos::Bottom)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use takeover::Calibration;

    fn onsets() -> Vec<OnsetPoint> {
        (0..40)
            .map(|i| {
                let v = 3.0 + i as f64 * 0.6;
                let wiggle = ((i * 7919) % 13) as f64 / 13.0 - 0.5;
                OnsetPoint { v, ittc: 1.18 - 0.0717 * v + 0.4 * wiggle, tm: 0.5 + 0.8 * wiggle }
            })
            .collect()
    }

    #[test]
    fn writes_svg_and_png_for_every_figure() {
        let dir = tempfile::tempdir().unwrap();
        let cal = Calibration::paper();
        let fit = Some(LineFit { slope: -0.07, intercept: 1.2, p: 0.0002 });
        let f6 = render(
            &IttcFigure { onsets: onsets(), fit, obvious: cal.obvious_risk },
            &dir.path().join("fig06"),
            FIG_SIZE,
        )
        .unwrap();
        assert!(f6.svg.starts_with("<svg") && f6.svg.contains("1/TTC at onset"));
        assert!(std::fs::metadata(&f6.png_path).unwrap().len() > 1000);
        let f7 = render(
            &TmFigure { onsets: onsets(), fit, potential: cal.potential_risk },
            &dir.path().join("fig07"),
            FIG_SIZE,
        )
        .unwrap();
        assert!(f7.svg.contains("PR1"));
        let roc = RocFigure {
            curves: vec![RocCurve {
                detector: "TTC".into(),
                auc: Some(0.8),
                points: vec![(0.0, 0.0), (0.2, 0.6), (1.0, 1.0)],
                style: CurveStyle::Line,
            }],
            operating_points: vec![OperatingPoint { label: "RL≥1".into(), fpr: 0.1, tpr: 0.8 }],
            n_dangerous: 10,
            n_normal: 20,
        };
        assert!(render(&roc, &dir.path().join("fig13"), FIG_SIZE).unwrap().svg.contains("AUC 0.800"));
        let cut = CutInFigure { normal: [1, 5, 20, 8, 2], dangerous: [2, 6, 5, 1, 0] };
        assert!(render(&cut, &dir.path().join("fig16"), FIG_SIZE).unwrap().svg.contains("dangerous (n = 14)"));
    }

    #[test]
    fn empty_and_non_finite_inputs_still_draw() {
        let dir = tempfile::tempdir().unwrap();
        let cal = Calibration::paper();
        let bad = vec![OnsetPoint { v: f64::NAN, ittc: f64::INFINITY, tm: f64::NEG_INFINITY }];
        let f =
            render(&IttcFigure { onsets: bad, fit: None, obvious: cal.obvious_risk }, &dir.path().join("a"), FIG_SIZE)
                .unwrap();
        assert!(f.svg.contains("no data"));
        let roc = RocFigure { curves: vec![], operating_points: vec![], n_dangerous: 0, n_normal: 0 };
        assert!(render(&roc, &dir.path().join("b"), FIG_SIZE).unwrap().svg.contains("no data"));
        let cut = CutInFigure { normal: [0; 5], dangerous: [0; 5] };
        assert!(render(&cut, &dir.path().join("c"), FIG_SIZE).is_ok());
    }

    #[test]
    fn padded_range_is_never_empty() {
        assert_eq!(padded_range([f64::NAN], 0.1, (0.0, 1.0)), (0.0, 1.0));
        let (lo, hi) = padded_range([2.0, 2.0], 0.1, (0.0, 1.0));
        assert!(hi - lo >= 1.0 - 1e-9);
    }
}
