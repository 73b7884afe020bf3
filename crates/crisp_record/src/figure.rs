//! Figures for papers: one panel of the workbench — a task's scene with its overlays (numbered
//! subgoals, paths, PIP attempts), the curriculum's distance histograms, or success curves with
//! a band — drawn at a chosen size in a light or a dark theme, as SVG, PNG or PDF.
//!
//! [`plotters`] draws the SVG: axes with labelled ticks, grids, series. The legend is drawn
//! beside the axes, never over the data. [`resvg`] rasterizes that SVG to PNG and [`svg2pdf`]
//! turns it into a vector PDF, both with the workbench's own typeface (egui's default font), so
//! a figure looks the same in every format and needs no system fonts (nor does the web build).

use std::sync::Arc;

use crisp::history::{Phase, RunHistory, d_g_subgoal_distances, proposed_subgoal_distances};
use crisp::trainer::CurriculumSnapshot;
use crisp_env::projection::{LegendEntry, Projection, legend, marker_radius, palette};
use crisp_env::{Footprint, GoalMetric, Scene, TaskKind, goal_chain, goal_point};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The largest side a figure may have (pixels): a bound on memory for a bad argument.
pub const MAX_SIDE: u32 = 8192;

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum FigureError {
    /// A side is below 64 or above [`MAX_SIDE`] pixels.
    #[error("figure size {width}x{height}: each side must be 64..={MAX_SIDE} pixels")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// A value to plot is NaN or infinite.
    #[error("{what}: a value is not finite")]
    NotFinite {
        /// Which series or panel.
        what: String,
    },
    /// Drawing the SVG failed.
    #[error("drawing the figure: {0}")]
    Draw(String),
    /// The SVG could not be read back (PNG, PDF).
    #[error("reading the figure's SVG: {0}")]
    Svg(String),
    /// Rasterizing or encoding the PNG failed.
    #[error("writing the PNG: {0}")]
    Png(String),
    /// Converting to PDF failed.
    #[error("writing the PDF: {0}")]
    Pdf(String),
    /// An unknown format name.
    #[error("figure format {0:?}: expected svg, png or pdf")]
    UnknownFormat(String),
}

/// A figure's colours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Theme {
    /// Dark text on white, for papers (the default).
    #[default]
    Light,
    /// The workbench's dark panels.
    Dark,
}

struct Colours {
    background: RGBColor,
    text: RGBColor,
    axis: RGBColor,
    grid: RGBColor,
    table: [u8; 3],
}

impl Theme {
    fn colours(self) -> Colours {
        match self {
            Theme::Light => {
                Colours { background: WHITE, text: RGBColor(0x22, 0x22, 0x22), axis: RGBColor(0x55, 0x55, 0x55), grid: RGBColor(0xe2, 0xe2, 0xe2), table: [0xe4, 0xe6, 0xea] }
            }
            Theme::Dark => {
                let [r, g, b] = palette::BACKGROUND;
                Colours {
                    background: RGBColor(r, g, b),
                    text: RGBColor(0xdd, 0xdd, 0xdd),
                    axis: RGBColor(0xaa, 0xaa, 0xaa),
                    grid: RGBColor(0x38, 0x38, 0x38),
                    table: palette::TABLE,
                }
            }
        }
    }
}

/// A figure's file format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Format {
    /// Scalable vector graphics, text as text.
    #[default]
    Svg,
    /// A PNG at the figure's size in pixels.
    Png,
    /// A one-page vector PDF, the page the figure's size at 96 pixels per inch.
    Pdf,
}

impl Format {
    /// All formats, in the menu's order.
    pub const ALL: [Format; 3] = [Format::Svg, Format::Pdf, Format::Png];

    /// The file extension (and the format's name).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
            Format::Pdf => "pdf",
        }
    }
}

impl std::str::FromStr for Format {
    type Err = FigureError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Format::ALL.into_iter().find(|f| f.extension().eq_ignore_ascii_case(s)).ok_or_else(|| FigureError::UnknownFormat(s.to_owned()))
    }
}

/// An sRGB colour with opacity (0..=255), as the workbench's overlays carry them.
pub type Rgba = [u8; 4];

/// Something drawn over a scene, in world coordinates (projected like the bodies): the
/// workbench's scene layers.
#[derive(Clone, Debug, PartialEq)]
pub enum Mark {
    /// A polyline, `width` pixels wide.
    Path {
        /// Its points.
        points: Vec<[f32; 3]>,
        /// Colour.
        rgba: Rgba,
        /// Width in pixels.
        width: f32,
    },
    /// Filled dots of `radius` metres (at least 2 pixels).
    Dots {
        /// Their centres.
        points: Vec<[f32; 3]>,
        /// Colour.
        rgba: Rgba,
        /// Radius in metres.
        radius: f32,
    },
    /// A ring of `radius` metres (at least 3 pixels).
    Ring {
        /// Its centre.
        at: [f32; 3],
        /// Colour.
        rgba: Rgba,
        /// Radius in metres.
        radius: f32,
        /// Line width in pixels.
        width: f32,
    },
    /// Segments between pairs of points.
    Links {
        /// The pairs.
        pairs: Vec<([f32; 3], [f32; 3])>,
        /// Colour.
        rgba: Rgba,
        /// Width in pixels.
        width: f32,
    },
    /// A text label beside a point (a subgoal's number).
    Label {
        /// The point.
        at: [f32; 3],
        /// The text.
        text: String,
        /// Colour.
        rgba: Rgba,
    },
}

/// A task's scene in one orthographic view with overlays, axes in metres, and a colour legend.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFigure {
    /// The title above the axes.
    pub title: String,
    /// The scene.
    pub scene: Scene,
    /// The view.
    pub projection: Projection,
    /// The overlays, drawn in order.
    pub marks: Vec<Mark>,
    /// Legend entries for the overlays, after the scene's own.
    pub legend: Vec<LegendEntry>,
}

/// One line with an optional band (a mean with its spread, an IQM with a confidence band).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Its legend entry.
    pub label: String,
    /// Colour, sRGB.
    pub rgb: [u8; 3],
    /// `[x, y]` points.
    pub points: Vec<[f64; 2]>,
    /// `[x, low, high]`: the band, empty for none.
    pub band: Vec<[f64; 3]>,
}

/// A vertical marker line (a training phase, the snapshot shown).
#[derive(Clone, Debug, PartialEq)]
pub struct VMark {
    /// Its legend entry.
    pub label: String,
    /// Where.
    pub x: f64,
    /// Colour, sRGB.
    pub rgb: [u8; 3],
}

/// Lines against a shared x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvesFigure {
    /// The title.
    pub title: String,
    /// The x axis' description.
    pub x_label: String,
    /// The y axis' description.
    pub y_label: String,
    /// The lines, in legend order.
    pub series: Vec<Series>,
    /// Vertical markers.
    pub vmarks: Vec<VMark>,
    /// A y range the axis always includes (success: `[0, 1]`).
    pub include_y: Option<[f64; 2]>,
}

/// One histogram: groups of bars over shared bins.
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramPanel {
    /// The panel's title.
    pub title: String,
    /// The x axis' description.
    pub x_label: String,
    /// The y axis' description.
    pub y_label: String,
    /// The bins' span `[low, high]`, cut into equal bins.
    pub range: [f64; 2],
    /// `(label, colour, value per bin)`, in legend order; every group has the same bins.
    pub groups: Vec<(String, [u8; 3], Vec<f64>)>,
}

/// Histograms stacked top to bottom, sharing one legend.
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramFigure {
    /// The panels.
    pub panels: Vec<HistogramPanel>,
}

/// A figure of one of the workbench's panels.
#[derive(Clone, Debug, PartialEq)]
pub enum Figure {
    /// The scene view.
    Scene(SceneFigure),
    /// The curriculum's histograms.
    Histograms(HistogramFigure),
    /// Curves.
    Curves(CurvesFigure),
}

/// A figure's size in pixels (SVG user units; the PDF page at 96 per inch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Size {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

impl Default for Size {
    /// 800 x 500: a column-wide figure at a readable text size.
    fn default() -> Self {
        Self { width: 800, height: 500 }
    }
}

impl Size {
    fn check(self) -> Result<(), FigureError> {
        let ok = |s: u32| (64..=MAX_SIDE).contains(&s);
        if ok(self.width) && ok(self.height) { Ok(()) } else { Err(FigureError::BadSize { width: self.width, height: self.height }) }
    }
}

/// The figure in `format` at `size` in `theme`: the SVG's text, or the PNG's or the PDF's bytes.
pub fn render(figure: &Figure, format: Format, size: Size, theme: Theme) -> Result<Vec<u8>, FigureError> {
    let svg = svg(figure, size, theme)?;
    match format {
        Format::Svg => Ok(svg.into_bytes()),
        Format::Png => png(&svg),
        Format::Pdf => pdf(&svg),
    }
}

/// The figure as an SVG document.
pub fn svg(figure: &Figure, size: Size, theme: Theme) -> Result<String, FigureError> {
    size.check()?;
    check_finite(figure)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (size.width, size.height)).into_drawing_area();
        let colours = theme.colours();
        root.fill(&colours.background).map_err(draw)?;
        match figure {
            Figure::Scene(f) => scene(&root, f, &colours)?,
            Figure::Curves(f) => curves(&root, f, &colours)?,
            Figure::Histograms(f) => histograms(&root, f, &colours)?,
        }
        root.present().map_err(draw)?;
    }
    Ok(out)
}

// By value: it is `map_err`'s function.
#[allow(clippy::needless_pass_by_value)]
fn draw<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError::Draw(e.to_string())
}

fn check_finite(figure: &Figure) -> Result<(), FigureError> {
    let bad = |what: &str| Err(FigureError::NotFinite { what: what.to_owned() });
    match figure {
        Figure::Scene(f) => {
            let points = f.marks.iter().flat_map(|m| -> Vec<[f32; 3]> {
                match m {
                    Mark::Path { points, .. } | Mark::Dots { points, .. } => points.clone(),
                    Mark::Ring { at, .. } | Mark::Label { at, .. } => vec![*at],
                    Mark::Links { pairs, .. } => pairs.iter().flat_map(|(a, b)| [*a, *b]).collect(),
                }
            });
            if points.flat_map(IntoIterator::into_iter).any(|v| !v.is_finite()) {
                return bad(&format!("{}: an overlay", f.title));
            }
        }
        Figure::Curves(f) => {
            for s in &f.series {
                if s.points.iter().flatten().chain(s.band.iter().flatten()).any(|v| !v.is_finite()) {
                    return bad(&s.label);
                }
            }
            if f.vmarks.iter().any(|m| !m.x.is_finite()) {
                return bad(&format!("{}: a marker", f.title));
            }
        }
        Figure::Histograms(f) => {
            for p in &f.panels {
                if p.range.iter().any(|v| !v.is_finite()) || p.groups.iter().flat_map(|g| &g.2).any(|v| !v.is_finite()) {
                    return bad(&p.title);
                }
            }
        }
    }
    Ok(())
}

const FONT: &str = "sans-serif";

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn rgba(c: Rgba) -> RGBAColor {
    RGBAColor(c[0], c[1], c[2], f64::from(c[3]) / 255.0)
}

/// `[low, high]` widened where it is empty, so an axis always spans something and gets ticks.
fn span(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        let pad = (lo.abs() * 0.1).max(0.5);
        return (lo - pad, hi + pad);
    }
    (lo, hi)
}

/// The legend column's width for these labels (pixels), 0 for none.
fn legend_width(labels: &[&str], font_px: u32) -> u32 {
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    if longest == 0 {
        return 0;
    }
    // Glyphs average about 0.55 em; the swatch and padding take 40 px.
    u32::try_from(longest).unwrap_or(u32::MAX).saturating_mul(font_px * 11 / 20).saturating_add(40)
}

/// How a legend entry's swatch is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    /// A filled square (bodies, bars).
    Fill,
    /// A short line (series, markers).
    Line,
}

/// Draws `entries` top to bottom in `area` (the column beside the axes).
fn draw_legend(area: &DrawingArea<SVGBackend<'_>, Shift>, entries: &[(String, RGBAColor, Swatch)], colours: &Colours, font_px: u32, top: i32) -> Result<(), FigureError> {
    let font = (FONT, font_px).into_font().color(&colours.text).pos(Pos::new(HPos::Left, VPos::Center));
    let step = i32::try_from(font_px).unwrap_or(14) + 8;
    for (k, (label, colour, swatch)) in entries.iter().enumerate() {
        let y = top + i32::try_from(k).unwrap_or(0) * step;
        match swatch {
            Swatch::Fill => area.draw(&Rectangle::new([(8, y - 6), (20, y + 6)], colour.filled())).map_err(draw)?,
            Swatch::Line => area.draw(&PathElement::new(vec![(4, y), (24, y)], colour.stroke_width(3))).map_err(draw)?,
        }
        area.draw(&Text::new(label.clone(), (30, y), font.clone())).map_err(draw)?;
    }
    Ok(())
}

/// The font sizes for a figure of this size: (title, labels).
fn font_sizes(area: &DrawingArea<SVGBackend<'_>, Shift>) -> (u32, u32) {
    let (w, h) = area.dim_in_pixel();
    let base = (w.min(h) / 32).clamp(11, 28);
    (base + 4, base)
}

fn scene(root: &DrawingArea<SVGBackend<'_>, Shift>, f: &SceneFigure, colours: &Colours) -> Result<(), FigureError> {
    let (title_px, font_px) = font_sizes(root);
    let mut entries: Vec<(String, RGBAColor, Swatch)> = legend(&f.scene)
        .into_iter()
        .map(|e| {
            let c = if e.rgb == palette::TABLE { colours.table } else { e.rgb };
            (e.label, rgb(c).to_rgba(), Swatch::Fill)
        })
        .collect();
    entries.extend(f.legend.iter().map(|e| (e.label.clone(), rgb(e.rgb).to_rgba(), Swatch::Line)));
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    let (w, _) = root.dim_in_pixel();
    let legend_w = legend_width(&labels, font_px).min(w / 3);
    let (plot, side) = root.split_horizontally(w - legend_w);
    let plot = plot.titled(&f.title, (FONT, title_px).into_font().color(&colours.text)).map_err(draw)?;
    let (pw, ph) = plot.dim_in_pixel();
    let (margin, x_area, y_area) = (10u32, 2 * font_px + 14, 4 * font_px + 8);
    let inner = [f64::from(pw.saturating_sub(2 * margin + y_area).max(10)), f64::from(ph.saturating_sub(2 * margin + x_area).max(10))];
    // Equal scales on both axes: widen the shorter world side to the plot's aspect.
    let [lo, hi] = f.projection.bounds(&f.scene);
    let (mut x0, mut x1) = span(f64::from(lo[0]), f64::from(hi[0]));
    let (mut y0, mut y1) = span(f64::from(lo[1]), f64::from(hi[1]));
    let (ww, wh) = (x1 - x0, y1 - y0);
    if ww / wh < inner[0] / inner[1] {
        let grow = wh * inner[0] / inner[1] - ww;
        x0 -= 0.5 * grow;
        x1 += 0.5 * grow;
    } else {
        let grow = ww * inner[1] / inner[0] - wh;
        y0 -= 0.5 * grow;
        y1 += 0.5 * grow;
    }
    let mut chart = ChartBuilder::on(&plot).margin(margin).x_label_area_size(x_area).y_label_area_size(y_area).build_cartesian_2d(x0..x1, y0..y1).map_err(draw)?;
    let (ax, ay, _) = f.projection.axes();
    let names = ["x", "y", "z"];
    chart
        .configure_mesh()
        .x_desc(format!("{} (m)", names[ax]))
        .y_desc(format!("{} (m)", names[ay]))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, font_px).into_font().color(&colours.text))
        .axis_desc_style((FONT, font_px).into_font().color(&colours.text))
        .axis_style(colours.axis)
        .bold_line_style(colours.grid)
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(draw)?;
    let scale = f64::from(chart.plotting_area().dim_in_pixel().0) / (x1 - x0);
    let px = |metres: f32| f64::from(metres) * scale;
    let at = |p: [f32; 3]| {
        let q = f.projection.plane(p);
        (f64::from(q[0]), f64::from(q[1]))
    };
    let outline = RGBAColor(0, 0, 0, 0.35);
    for flat in crisp_env::flat_bodies(&f.scene, f.projection) {
        let c = palette::body(flat.body.kind);
        let fill = rgb(if c == palette::TABLE { colours.table } else { c });
        match flat.footprint {
            Footprint::Rect { min, max } => {
                let corners = [(f64::from(min[0]), f64::from(min[1])), (f64::from(max[0]), f64::from(max[1]))];
                chart.draw_series(std::iter::once(Rectangle::new(corners, fill.filled()))).map_err(draw)?;
                if flat.outlined {
                    chart.draw_series(std::iter::once(Rectangle::new(corners, outline.stroke_width(1)))).map_err(draw)?;
                }
            }
            Footprint::Disc { center, radius } => {
                let r = px(radius).max(1.0);
                chart.draw_series(std::iter::once(Circle::new((f64::from(center[0]), f64::from(center[1])), r, fill.filled()))).map_err(draw)?;
            }
        }
    }
    let goal = rgb(palette::GOAL);
    let r = px(marker_radius(&f.scene)).max(2.0);
    for m in &f.scene.markers {
        chart.draw_series([Circle::new(at(m.position), r, goal.mix(0.35).filled()), Circle::new(at(m.position), r, goal.stroke_width(2))]).map_err(draw)?;
    }
    let label_font = (FONT, font_px).into_font();
    for mark in &f.marks {
        match mark {
            Mark::Path { points, rgba: c, width } if points.len() > 1 => {
                chart.draw_series(std::iter::once(PathElement::new(points.iter().map(|&p| at(p)).collect::<Vec<_>>(), rgba(*c).stroke_width(stroke(*width))))).map_err(draw)?;
            }
            Mark::Path { .. } => {}
            Mark::Dots { points, rgba: c, radius } => {
                let r = px(*radius).max(2.0);
                chart.draw_series(points.iter().map(|&p| Circle::new(at(p), r, rgba(*c).filled()))).map_err(draw)?;
            }
            Mark::Ring { at: p, rgba: c, radius, width } => {
                chart.draw_series(std::iter::once(Circle::new(at(*p), px(*radius).max(3.0), rgba(*c).stroke_width(stroke(*width))))).map_err(draw)?;
            }
            Mark::Links { pairs, rgba: c, width } => {
                let style = rgba(*c).stroke_width(stroke(*width));
                chart.draw_series(pairs.iter().map(|&(a, b)| PathElement::new(vec![at(a), at(b)], style))).map_err(draw)?;
            }
            Mark::Label { at: p, text, rgba: c } => {
                let font = label_font.clone().color(&rgba(*c)).pos(Pos::new(HPos::Left, VPos::Bottom));
                chart.draw_series(std::iter::once(EmptyElement::at(at(*p)) + Text::new(text.clone(), (5, -4), font))).map_err(draw)?;
            }
        }
    }
    draw_legend(&side, &entries, colours, font_px, i32::try_from(title_px * 2 + 10).unwrap_or(40))
}

/// A tick label: whole numbers without a decimal point, others with up to four decimals and no
/// trailing zeros.
// By reference: plotters' label formatter takes `&f64`.
#[allow(clippy::trivially_copy_pass_by_ref)]
fn tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) {
        format!("{}", v.round() as i64)
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// A stroke width in whole pixels (plotters' unit), at least 1.
fn stroke(width: f32) -> u32 {
    width.round().clamp(1.0, 64.0) as u32
}

fn curves(root: &DrawingArea<SVGBackend<'_>, Shift>, f: &CurvesFigure, colours: &Colours) -> Result<(), FigureError> {
    let (title_px, font_px) = font_sizes(root);
    let mut entries: Vec<(String, RGBAColor, Swatch)> = f.series.iter().map(|s| (s.label.clone(), rgb(s.rgb).to_rgba(), Swatch::Line)).collect();
    entries.extend(f.vmarks.iter().map(|m| (m.label.clone(), rgb(m.rgb).to_rgba(), Swatch::Line)));
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    let (w, _) = root.dim_in_pixel();
    let legend_w = legend_width(&labels, font_px).min(w / 3);
    let (plot, side) = root.split_horizontally(w - legend_w);
    let plot = plot.titled(&f.title, (FONT, title_px).into_font().color(&colours.text)).map_err(draw)?;
    let xs = f.series.iter().flat_map(|s| s.points.iter().map(|p| p[0]).chain(s.band.iter().map(|b| b[0]))).chain(f.vmarks.iter().map(|m| m.x));
    let (xlo, xhi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let ys = f.series.iter().flat_map(|s| s.points.iter().map(|p| p[1]).chain(s.band.iter().flat_map(|b| [b[1], b[2]]))).chain(f.include_y.into_iter().flatten());
    let (ylo, yhi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let (x0, x1) = span(xlo, xhi);
    let (y0, y1) = span(ylo, yhi);
    let pad = 0.04 * (y1 - y0);
    let mut chart = ChartBuilder::on(&plot)
        .margin(10)
        .x_label_area_size(2 * font_px + 14)
        .y_label_area_size(4 * font_px + 8)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(draw)?;
    mesh(&mut chart, &f.x_label, &f.y_label, colours, font_px)?;
    for s in &f.series {
        if s.band.len() > 1 {
            let mut outline: Vec<(f64, f64)> = s.band.iter().map(|b| (b[0], b[2])).collect();
            outline.extend(s.band.iter().rev().map(|b| (b[0], b[1])));
            chart.draw_series(std::iter::once(Polygon::new(outline, rgb(s.rgb).mix(0.2).filled()))).map_err(draw)?;
        }
    }
    for s in &f.series {
        let points: Vec<(f64, f64)> = s.points.iter().map(|p| (p[0], p[1])).collect();
        if points.len() == 1 {
            chart.draw_series(std::iter::once(Circle::new(points[0], 3, rgb(s.rgb).filled()))).map_err(draw)?;
        }
        chart.draw_series(std::iter::once(PathElement::new(points, rgb(s.rgb).stroke_width(2)))).map_err(draw)?;
    }
    for m in &f.vmarks {
        chart.draw_series(std::iter::once(PathElement::new(vec![(m.x, y0 - pad), (m.x, y1 + pad)], rgb(m.rgb).mix(0.8).stroke_width(1)))).map_err(draw)?;
    }
    draw_legend(&side, &entries, colours, font_px, i32::try_from(title_px * 2 + 10).unwrap_or(40))
}

fn mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    x_label: &str,
    y_label: &str,
    colours: &Colours,
    font_px: u32,
) -> Result<(), FigureError> {
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(6)
        .y_labels(5)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, font_px).into_font().color(&colours.text))
        .axis_desc_style((FONT, font_px).into_font().color(&colours.text))
        .axis_style(colours.axis)
        .bold_line_style(colours.grid)
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(|e| FigureError::Draw(e.to_string()))
}

fn histograms(root: &DrawingArea<SVGBackend<'_>, Shift>, f: &HistogramFigure, colours: &Colours) -> Result<(), FigureError> {
    let (title_px, font_px) = font_sizes(root);
    // One legend for all panels: the groups of the first panel that has them.
    let entries: Vec<(String, RGBAColor, Swatch)> =
        f.panels.iter().find(|p| !p.groups.is_empty()).map_or_else(Vec::new, |p| p.groups.iter().map(|g| (g.0.clone(), rgb(g.1).to_rgba(), Swatch::Fill)).collect());
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    let (w, _) = root.dim_in_pixel();
    let legend_w = legend_width(&labels, font_px).min(w / 3);
    let (plots, side) = root.split_horizontally(w - legend_w);
    let n = f.panels.len().max(1);
    for (panel, area) in f.panels.iter().zip(plots.split_evenly((n, 1))) {
        let area = area.titled(&panel.title, (FONT, title_px - 2).into_font().color(&colours.text)).map_err(draw)?;
        let (x0, x1) = span(panel.range[0], panel.range[1]);
        let top = panel.groups.iter().flat_map(|g| g.2.iter().copied()).fold(0.0f64, f64::max);
        let (_, y1) = span(0.0, top);
        let mut chart =
            ChartBuilder::on(&area).margin(8).x_label_area_size(2 * font_px + 12).y_label_area_size(4 * font_px + 8).build_cartesian_2d(x0..x1, 0.0..y1 * 1.05).map_err(draw)?;
        mesh(&mut chart, &panel.x_label, &panel.y_label, colours, font_px)?;
        let groups = panel.groups.len().max(1);
        for (k, (_, colour, values)) in panel.groups.iter().enumerate() {
            let bins = values.len().max(1);
            let width = (x1 - x0) / bins as f64;
            let bar = 0.8 * width / groups as f64;
            let bars = values.iter().enumerate().map(|(i, &v)| {
                let left = x0 + i as f64 * width + 0.1 * width + k as f64 * bar;
                Rectangle::new([(left, 0.0), (left + bar, v)], rgb(*colour).filled())
            });
            chart.draw_series(bars).map_err(draw)?;
        }
    }
    draw_legend(&side, &entries, colours, font_px, i32::try_from(title_px * 2 + 10).unwrap_or(40))
}

// ---- Panels of a run: the same marks, histograms and curves the workbench draws ----

/// The fraction of `values` in each of `bins` equal bins of `[0, max]`; values at or past `max`
/// count in the last bin, negative ones in the first, NaN in none (but in the total, so a broken
/// value shows as a gap). The curriculum's distance histograms, in the workbench and in figures.
pub fn histogram_fractions(values: &[f32], max: f32, bins: usize) -> Vec<f64> {
    let bins = bins.max(1);
    let mut counts = vec![0usize; bins];
    for &v in values.iter().filter(|v| v.is_finite()) {
        let b = if max > 0.0 { ((v / max) * bins as f32).floor().max(0.0) as usize } else { 0 };
        counts[b.min(bins - 1)] += 1;
    }
    let n = values.len().max(1) as f64;
    counts.iter().map(|&c| c as f64 / n).collect()
}

/// Bins of the curriculum's distance histograms.
pub const HISTOGRAM_BINS: usize = 12;

/// The colours of the paper's three training phases (initial, mid, final), sRGB.
pub const PHASE_RGB: [[u8; 3]; 3] = [[0x6a, 0xa8, 0xff], [0xf0, 0xa0, 0x28], [0xe0, 0x50, 0x80]];

/// The distance axis' description for a task's subgoal metric: metres on most tasks, the scaled
/// per-element distance on the kitchen (where angles and metres mix).
pub fn distance_axis(task: Option<TaskKind>, metric: &GoalMetric) -> &'static str {
    let l2 = *metric == GoalMetric::L2;
    match task.map(TaskKind::distance_unit) {
        Some("rad") if l2 => "radians (L2 over the hinge angles)",
        Some("rad") => "radians (largest element distance)",
        _ if l2 => "metres",
        _ => "subgoal metric (largest scaled element distance)",
    }
}

/// The per-phase subgoal steps of `history` (`epochs` long): for each phase found, its snapshot
/// index, the proposed subgoals' distances from the previous reached state and the `D_g`
/// subgoals' from each other, in `metric`.
pub fn phase_distances(history: &RunHistory, epochs: usize, metric: &GoalMetric) -> Vec<(Phase, usize, Vec<f32>, Vec<f32>)> {
    Phase::ALL
        .iter()
        .filter_map(|&p| {
            let i = history.phase_index(p, epochs)?;
            Some((p, i, proposed_subgoal_distances(&history.snapshots[i], metric), d_g_subgoal_distances(&history.snapshots[i], metric)))
        })
        .collect()
}

/// The curriculum's distance histograms of run `name` (`epochs` long, on `task`): the proposed
/// subgoal step and the `D_g` subgoal step, a group of bars per phase.
pub fn curriculum_histograms(name: &str, history: &RunHistory, epochs: usize, task: TaskKind) -> Result<Figure, FigureError> {
    if history.snapshots.is_empty() {
        return Err(FigureError::Draw(format!("{name}: no curriculum snapshots")));
    }
    let metric = task.make().spec().subgoal_metric.clone();
    let per_phase = phase_distances(history, epochs, &metric);
    let max = per_phase.iter().flat_map(|(_, _, a, b)| a.iter().chain(b)).copied().fold(0.05f32, f32::max);
    let unit = distance_axis(Some(task), &metric);
    let panel = |title: String, proposed: bool| HistogramPanel {
        title,
        x_label: unit.to_owned(),
        y_label: "fraction per bin".to_owned(),
        range: [0.0, f64::from(max)],
        groups: per_phase
            .iter()
            .enumerate()
            .map(|(k, (phase, i, a, b))| {
                (format!("{} (epoch {})", phase.name(), history.snapshots[*i].epoch), PHASE_RGB[k % 3], histogram_fractions(if proposed { a } else { b }, max, HISTOGRAM_BINS))
            })
            .collect(),
    };
    Ok(Figure::Histograms(HistogramFigure {
        panels: vec![
            panel(format!("{name} · proposed subgoal step (from the previous reached state)"), true),
            panel("D_g subgoal step (between consecutive D_g subgoals)".to_owned(), false),
        ],
    }))
}

/// The layout one curriculum scene shows and its marks: the `D_g` subgoals of that layout, and
/// for an evaluation episode its proposed subgoals (numbered; rope subgoals as chains), the
/// states the primitive reached and the gap between them. With `show_d_g`, demo layout
/// `d_g_layout` and its `D_g` path instead.
pub fn curriculum_marks(task: TaskKind, snap: &CurriculumSnapshot, episode: usize, show_d_g: bool, d_g_layout: u64) -> (u64, Vec<Mark>) {
    let fade = |c: [u8; 3], f: f32| [c[0], c[1], c[2], (255.0 * f) as u8];
    let opaque = |c: [u8; 3]| fade(c, 1.0);
    let layout = if show_d_g { d_g_layout } else { snap.proposed.get(episode).map_or(crisp_env::Split::Test.range().start, |p| p.0) };
    let mut marks = Vec::new();
    let d_g: Vec<[f32; 3]> = snap.d_g.iter().filter(|(l, _)| *l == layout).map(|(_, g)| goal_point(task, g)).collect();
    let d_g_path = Mark::Path { points: d_g.clone(), rgba: fade(palette::DG, 0.5), width: 1.0 };
    marks.push(Mark::Dots { points: d_g, rgba: opaque(palette::DG), radius: 0.01 });
    if show_d_g {
        marks.push(d_g_path);
    } else if let Some((_, subgoals, reached)) = snap.proposed.get(episode) {
        let sg: Vec<[f32; 3]> = subgoals.iter().map(|g| goal_point(task, g)).collect();
        let rs: Vec<[f32; 3]> = reached.iter().map(|g| goal_point(task, g)).collect();
        marks.push(Mark::Path { points: rs.clone(), rgba: opaque(palette::PATH), width: 2.0 });
        marks.push(Mark::Links { pairs: sg.iter().copied().zip(rs.iter().copied()).collect(), rgba: fade(palette::MISSED, 0.6), width: 1.0 });
        marks.push(Mark::Dots { points: sg.clone(), rgba: opaque(palette::SUBGOAL), radius: 0.01 });
        for g in subgoals {
            if let Some(points) = goal_chain(task, g) {
                marks.push(Mark::Path { points, rgba: fade(palette::SUBGOAL, 0.5), width: 1.5 });
            }
        }
        for (i, p) in sg.iter().enumerate() {
            marks.push(Mark::Label { at: *p, text: format!("{}", i + 1), rgba: opaque(palette::SUBGOAL) });
        }
    }
    (layout, marks)
}

/// Legend entries for `marks` drawn in the palette's overlay colours
/// ([`crisp_env::projection::overlay_meaning`]), in the order they are first drawn.
pub fn marks_legend(marks: &[Mark]) -> Vec<LegendEntry> {
    overlay_legend(marks.iter().map(Mark::rgba))
}

/// Legend entries for overlays drawn in `colours` (the palette's overlay colours among them,
/// [`crisp_env::projection::overlay_meaning`]), in the order they first come.
pub fn overlay_legend(colours: impl IntoIterator<Item = Rgba>) -> Vec<LegendEntry> {
    let mut entries: Vec<LegendEntry> = Vec::new();
    for [r, g, b, _] in colours {
        if let Some(label) = crisp_env::projection::overlay_meaning([r, g, b])
            && !entries.iter().any(|e| e.label == label)
        {
            entries.push(LegendEntry { label: label.to_owned(), rgb: crisp_env::projection::palette_rgb_of(label).unwrap_or([r, g, b]) });
        }
    }
    entries
}

impl Mark {
    /// Its colour.
    pub fn rgba(&self) -> Rgba {
        match self {
            Mark::Path { rgba, .. } | Mark::Dots { rgba, .. } | Mark::Ring { rgba, .. } | Mark::Links { rgba, .. } | Mark::Label { rgba, .. } => *rgba,
        }
    }
}

/// A curriculum scene of run `name` as a figure: the episode's layout (evaluation episode
/// `episode` of snapshot `snapshot`) with its numbered subgoals, in `task`'s usual view.
pub fn curriculum_scene(name: &str, history: &RunHistory, snapshot: usize, episode: usize, task: TaskKind) -> Result<Figure, FigureError> {
    let snap = history.snapshots.get(snapshot).ok_or_else(|| FigureError::Draw(format!("{name}: no snapshot {snapshot} (it has {})", history.snapshots.len())))?;
    let (layout, marks) = curriculum_marks(task, snap, episode, false, 0);
    let mut env = task.make();
    env.reset(layout);
    Ok(Figure::Scene(SceneFigure {
        title: format!("{name} · epoch {} · layout {layout}", snap.epoch),
        scene: env.scene(),
        projection: Projection::for_task(task),
        legend: marks_legend(&marks),
        marks,
    }))
}

/// Test success against epochs, one line per run.
pub fn success_curves(title: &str, runs: &[(String, &RunHistory)]) -> Result<Figure, FigureError> {
    let series: Vec<Series> = runs
        .iter()
        .enumerate()
        .filter_map(|(i, (label, h))| {
            let points: Vec<[f64; 2]> = h.curve(|m| m.test_success).into_iter().filter(|p| p[0].is_finite() && p[1].is_finite()).collect();
            (!points.is_empty()).then(|| Series { label: label.clone(), rgb: SERIES_RGB[i % SERIES_RGB.len()], points, band: Vec::new() })
        })
        .collect();
    if series.is_empty() {
        return Err(FigureError::Draw(format!("{title}: no run has been evaluated")));
    }
    Ok(Figure::Curves(CurvesFigure {
        title: title.to_owned(),
        x_label: "epoch".into(),
        y_label: "success rate (held-out layouts)".into(),
        series,
        vmarks: Vec::new(),
        include_y: Some([0.0, 1.0]),
    }))
}

/// One group of [`band_curves`]: its label, colour and `[x, mean, low, high]` points.
pub type BandGroup = (String, [u8; 3], Vec<[f64; 4]>);

/// Groups of seeds compared: per group its label, colour and `[x, mean, low, high]` points, drawn as the
/// mean line with a band from `low` to `high` (a results folder's methods; the workbench's
/// comparison and `crisp figure --panel compare`). A success `column` gets the `[0, 1]` axis.
pub fn band_curves(title: &str, x_label: &str, column: &str, groups: &[BandGroup]) -> Result<Figure, FigureError> {
    if groups.iter().all(|(_, _, p)| p.is_empty()) {
        return Err(FigureError::Draw(format!("{title}: nothing to draw")));
    }
    let series = groups
        .iter()
        .map(|(label, rgb, points)| Series {
            label: label.clone(),
            rgb: *rgb,
            points: points.iter().map(|p| [p[0], p[1]]).collect(),
            band: points.iter().map(|p| [p[0], p[2], p[3]]).collect(),
        })
        .collect();
    Ok(Figure::Curves(CurvesFigure {
        title: title.to_owned(),
        x_label: x_label.to_owned(),
        y_label: column.to_owned(),
        series,
        vmarks: Vec::new(),
        include_y: column.contains("success").then_some([0.0, 1.0]),
    }))
}

/// The colours of lines and groups, in order: ten well-separated hues, then again.
pub const SERIES_RGB: [[u8; 3]; 10] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]];

/// The typeface text is drawn with in PNG and PDF: the workbench's own (egui's default
/// proportional font), loaded once.
fn fonts() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<Arc<resvg::usvg::fontdb::Database>> = std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(epaint_default_fonts::UBUNTU_LIGHT.to_vec());
        let family = db.faces().next().and_then(|f| f.families.first()).map(|f| f.0.clone());
        if let Some(family) = family {
            db.set_sans_serif_family(family.clone());
            db.set_serif_family(family);
        }
        Arc::new(db)
    })
    .clone()
}

fn tree(svg: &str) -> Result<resvg::usvg::Tree, FigureError> {
    let options = resvg::usvg::Options { fontdb: fonts(), font_family: "sans-serif".into(), ..resvg::usvg::Options::default() };
    resvg::usvg::Tree::from_str(svg, &options).map_err(|e| FigureError::Svg(e.to_string()))
}

/// An SVG figure as a PNG at its own size in pixels.
pub fn png(svg: &str) -> Result<Vec<u8>, FigureError> {
    let tree = tree(svg)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| FigureError::Png(format!("{}x{} pixels", size.width(), size.height())))?;
    resvg::render(&tree, resvg::tiny_skia::Transform::identity(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| FigureError::Png(e.to_string()))
}

/// An SVG figure as a one-page PDF, text embedded as a subset of the font.
pub fn pdf(svg: &str) -> Result<Vec<u8>, FigureError> {
    let tree = tree(svg)?;
    svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), svg2pdf::PageOptions { dpi: 96.0 }).map_err(|e| FigureError::Pdf(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    fn scene_figure(task: TaskKind) -> Figure {
        let mut env = task.make();
        env.reset(0);
        let scene = env.scene();
        let c = scene.markers[0].position;
        Figure::Scene(SceneFigure {
            title: format!("{} · two subgoals", task.name()),
            projection: Projection::for_task(task),
            marks: vec![
                Mark::Path { points: vec![[0.0, 0.0, 0.0], c], rgba: [255, 122, 217, 255], width: 2.0 },
                Mark::Dots { points: vec![c], rgba: [60, 120, 255, 255], radius: 0.01 },
                Mark::Label { at: c, text: "1".into(), rgba: [60, 120, 255, 255] },
            ],
            legend: vec![LegendEntry { label: "subgoals".into(), rgb: palette::SUBGOAL }],
            scene,
        })
    }

    fn curves() -> Figure {
        let series = |label: &str, rgb, k: f64| Series {
            label: label.into(),
            rgb,
            points: (0..10).map(|i| [f64::from(i) * 10.0, k * f64::from(i) / 10.0]).collect(),
            band: (0..10).map(|i| [f64::from(i) * 10.0, k * f64::from(i) / 12.0, (k * f64::from(i) / 8.0).min(1.0)]).collect(),
        };
        Figure::Curves(CurvesFigure {
            title: "test success".into(),
            x_label: "epoch".into(),
            y_label: "success".into(),
            series: vec![series("crisp-irl", [0xe0, 0x50, 0x80], 0.9), series("bc", [0x6a, 0xa8, 0xff], 0.5)],
            vmarks: vec![VMark { label: "mid".into(), x: 45.0, rgb: [0xf0, 0xa0, 0x28] }],
            include_y: Some([0.0, 1.0]),
        })
    }

    /// The `<text>` elements of an SVG: their `text-anchor`, `x` and (trimmed) contents.
    fn elements(svg: &str) -> Vec<(String, f64, String)> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let attr = |name: &str| t.split(&format!(" {name}=\"")).nth(1)?.split('"').next();
                let (_, rest) = t.split_once('>')?;
                Some((attr("text-anchor")?.to_owned(), attr("x")?.parse().ok()?, rest.split_once("</text>")?.0.trim().to_owned()))
            })
            .collect()
    }

    /// The contents of the `<text>` elements with this `text-anchor`.
    fn texts(svg: &str, anchor: &str) -> Vec<String> {
        elements(svg).into_iter().filter(|(a, _, _)| a == anchor).map(|(_, _, t)| t).collect()
    }

    #[test]
    fn every_axis_has_at_least_two_labelled_ticks() {
        let flat = Figure::Curves(CurvesFigure {
            title: "a constant".into(),
            x_label: "epoch".into(),
            y_label: "loss".into(),
            series: vec![Series { label: "one point".into(), rgb: [1, 2, 3], points: vec![[5.0, 0.25]], band: vec![] }],
            vmarks: vec![],
            include_y: None,
        });
        let histograms = Figure::Histograms(HistogramFigure {
            panels: vec![HistogramPanel {
                title: "steps".into(),
                x_label: "metres".into(),
                y_label: "fraction".into(),
                range: [0.0, 0.3],
                groups: vec![("final".into(), [1, 2, 3], vec![0.2, 0.5, 0.3])],
            }],
        });
        for figure in [scene_figure(TaskKind::Maze), scene_figure(TaskKind::Pick), curves(), flat, histograms] {
            let svg = svg(&figure, Size { width: 400, height: 260 }, Theme::Light).expect("draws");
            let numeric = |v: Vec<String>| v.into_iter().filter(|t| t.trim().parse::<f64>().is_ok()).count();
            // x tick labels are centred under their ticks, y tick labels end at theirs.
            assert!(numeric(texts(&svg, "middle")) >= 2, "x ticks: {:?}", texts(&svg, "middle"));
            assert!(numeric(texts(&svg, "end")) >= 2, "y ticks: {:?}", texts(&svg, "end"));
        }
    }

    #[test]
    fn the_legend_sits_beside_the_axes_and_follows_the_series_order() {
        let svg = svg(&curves(), Size::default(), Theme::Light).expect("draws");
        let starts = texts(&svg, "start");
        let order: Vec<&str> = starts.iter().map(String::as_str).filter(|t| ["crisp-irl", "bc", "mid"].contains(t)).collect();
        assert_eq!(order, ["crisp-irl", "bc", "mid"]);
        // The legend's text starts right of every x tick label.
        let all = elements(&svg);
        let legend_x = all.iter().find(|(a, _, t)| a == "start" && t == "crisp-irl").map(|e| e.1).expect("the legend");
        let ticks: Vec<f64> = all.iter().filter(|(a, _, t)| a == "middle" && t.parse::<f64>().is_ok()).map(|e| e.1).collect();
        assert!(!ticks.is_empty() && ticks.iter().all(|&x| x < legend_x), "{ticks:?} vs {legend_x}");
    }

    #[test]
    fn a_kitchen_scene_names_its_parts_in_their_colours() {
        let svg = svg(&scene_figure(TaskKind::Kitchen), Size::default(), Theme::Light).expect("draws");
        for part in ["microwave", "slide cabinet", "light switch", "hinge cabinet/left", "object", "goal", "subgoals"] {
            assert!(texts(&svg, "start").iter().any(|t| t == part), "{part}");
        }
        for c in &palette::PARTS[..9] {
            let hex = format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2]);
            assert!(svg.contains(&hex), "no {hex}");
        }
    }

    #[test]
    fn png_and_pdf_come_from_the_svg_at_its_size_with_text() {
        let figure = scene_figure(TaskKind::Maze);
        let size = Size { width: 640, height: 400 };
        let png = render(&figure, Format::Png, size, Theme::Light).expect("png");
        let decoded = gif_free_png_size(&png);
        assert_eq!(decoded, (640, 400));
        let pdf = render(&figure, Format::Pdf, size, Theme::Dark).expect("pdf");
        assert!(pdf.starts_with(b"%PDF-"), "{:?}", &pdf[..8]);
        let text = String::from_utf8_lossy(&pdf);
        // 640 x 400 pixels at 96 per inch is a 480 x 300 point page; the font is embedded.
        assert!(text.contains("/MediaBox [0 0 480 300]"), "no 480 x 300 page");
        assert!(text.contains("/FontFile2") || text.contains("/FontFile3"), "no embedded font");
        let text = svg(&figure, size, Theme::Light).expect("svg");
        assert!(text.contains("fill=\"#FFFFFF\""), "light background");
    }

    /// Width and height from a PNG's IHDR chunk.
    fn gif_free_png_size(png: &[u8]) -> (u32, u32) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&png[16..20]), be(&png[20..24]))
    }

    #[test]
    fn histogram_fractions_bin_each_value_once_and_clamp_the_ends() {
        let f = histogram_fractions(&[0.0, 0.1, 0.5, 0.99, 1.0, 7.0, -0.2, f32::NAN], 1.0, 2);
        // NaN is counted in the total but in no bin, so a broken value shows as a gap.
        assert_eq!(f, vec![3.0 / 8.0, 4.0 / 8.0]);
        assert_eq!(histogram_fractions(&[], 1.0, 3), vec![0.0; 3]);
        assert_eq!(histogram_fractions(&[0.3], 0.0, 2), vec![1.0, 0.0], "a zero range puts everything in the first bin");
    }

    #[test]
    fn a_runs_curriculum_makes_a_scene_histograms_and_a_success_curve() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/runs/maze-crisp-irl-seed0.jsonl")).expect("the bundled run");
        let history = RunHistory::from_jsonl("bundled", &text).expect("parses");
        let last = history.snapshots.len() - 1;
        let Figure::Scene(scene) = curriculum_scene("bundled", &history, last, 0, TaskKind::MazeEasy).expect("scene") else { panic!("a scene") };
        let labels: Vec<&str> = scene.legend.iter().map(|e| e.label.as_str()).collect();
        assert!(labels.contains(&"subgoals") && labels.contains(&"trajectory"), "{labels:?}");
        let numbered = scene.marks.iter().filter(|m| matches!(m, Mark::Label { .. })).count();
        assert_eq!(numbered, history.snapshots[last].proposed[0].1.len());
        let epochs = history.metrics.last().map_or(0, |m| m.epoch);
        let figure = curriculum_histograms("bundled", &history, epochs, TaskKind::MazeEasy).expect("histograms");
        let Figure::Histograms(h) = &figure else { panic!("histograms") };
        assert_eq!(h.panels.len(), 2);
        assert!(h.panels[0].groups.iter().all(|g| g.2.len() == HISTOGRAM_BINS && (g.2.iter().sum::<f64>() - 1.0).abs() < 1e-9 || g.2.iter().all(|&v| v == 0.0)));
        let text = svg(&figure, Size::default(), Theme::Light).expect("draws");
        assert!(texts(&text, "start").iter().any(|t| t.starts_with("initial (epoch")), "phase legend");
        let curves = success_curves("maze", &[("bundled".into(), &history)]).expect("evaluated");
        svg(&curves, Size::default(), Theme::Dark).expect("draws");
        assert!(success_curves("none", &[]).is_err());
    }

    #[test]
    fn bad_sizes_values_and_formats_are_refused_by_name() {
        let figure = curves();
        assert_eq!(svg(&figure, Size { width: 10, height: 300 }, Theme::Light), Err(FigureError::BadSize { width: 10, height: 300 }));
        let Figure::Curves(mut c) = figure else { unreachable!() };
        c.series[1].points[3][1] = f64::NAN;
        assert_eq!(svg(&Figure::Curves(c), Size::default(), Theme::Light), Err(FigureError::NotFinite { what: "bc".into() }));
        assert_eq!("PDF".parse::<Format>(), Ok(Format::Pdf));
        assert_eq!("jpeg".parse::<Format>(), Err(FigureError::UnknownFormat("jpeg".into())));
    }
}
