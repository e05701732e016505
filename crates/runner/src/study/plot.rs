//! Figures of the analysis commands, drawn with plotters and the font embedded for `tether
//! paper`: a curve of estimates with interval bars or a shaded band, a heat map with a colour
//! bar and per-cell marks, and grouped bars with interval whiskers. Everything must read in
//! grey scale: the heat-map palette is monotone in lightness (dark = high), marks are glyphs
//! (× infeasible, ? undecided, a frame around the best) and bar series differ in shade and outline.

use crate::paper::FAMILY;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

/// How a point or cell is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Plain.
    Plain,
    /// The chosen one.
    Best,
    /// Not decided.
    Undecided,
    /// Excluded.
    Infeasible,
    /// No data.
    Empty,
}

/// One point of a curve: x, estimate, lower, upper, mark.
pub type Point = (f64, f64, f64, f64, Mark);

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// A lightness-monotone palette (dark blue → light yellow, like cividis), t in [0, 1]; high
/// values dark.
pub fn shade(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (253, 234, 69),
        (170, 168, 113),
        (123, 123, 120),
        (64, 77, 108),
        (0, 34, 78),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-12 * lo.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// A curve of estimates against x with interval bars (`band = false`) or a shaded band.
pub fn curve(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[Point],
    band: bool,
) -> Result<()> {
    super::figures::register_font()?;
    let root = BitMapBackend::new(path, (960, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FAMILY, 22).into_font()).map_err(err)?;
    let (x0, x1) = range(points.iter().map(|p| p.0));
    let (y0, y1) = range(points.iter().flat_map(|p| [p.2, p.3, p.1]));
    let mut chart = ChartBuilder::on(&root)
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let ok: Vec<&Point> = points.iter().filter(|p| p.4 != Mark::Empty).collect();
    if band {
        let mut poly: Vec<(f64, f64)> = ok.iter().map(|p| (p.0, p.3)).collect();
        poly.extend(ok.iter().rev().map(|p| (p.0, p.2)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                RGBColor(200, 200, 200).filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                ok.iter().map(|p| (p.0, p.1)),
                BLACK.stroke_width(2),
            ))
            .map_err(err)?;
    } else {
        let cap = (x1 - x0) * 0.006;
        chart
            .draw_series(ok.iter().flat_map(|p| whisker(p.0, p.2, p.3, cap)))
            .map_err(err)?;
    }
    for p in &ok {
        draw_mark(&mut chart, p.0, p.1, p.4)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// An interval whisker: a vertical line from lo to hi at x with caps of half-width `cap`.
fn whisker(x: f64, lo: f64, hi: f64, cap: f64) -> [PathElement<(f64, f64)>; 3] {
    let style = BLACK.stroke_width(1);
    [
        PathElement::new(vec![(x, lo), (x, hi)], style),
        PathElement::new(vec![(x - cap, lo), (x + cap, lo)], style),
        PathElement::new(vec![(x - cap, hi), (x + cap, hi)], style),
    ]
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// `label` centred on `at`, in the embedded font at `size` px and colour `ink`.
fn centred(
    label: String,
    at: (f64, f64),
    size: u32,
    ink: RGBColor,
) -> Text<'static, (f64, f64), String> {
    Text::new(
        label,
        at,
        (FAMILY, size)
            .into_font()
            .color(&ink)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            )),
    )
}

fn draw_mark(chart: &mut Chart<'_, '_>, x: f64, y: f64, m: Mark) -> Result<()> {
    let text = |s: &str| centred(s.to_string(), (x, y), 22, BLACK);
    match m {
        Mark::Plain => chart
            .draw_series(std::iter::once(Circle::new((x, y), 4, BLACK.filled())))
            .map(|_| ()),
        Mark::Best => chart
            .draw_series(std::iter::once(Circle::new(
                (x, y),
                8,
                BLACK.stroke_width(3),
            )))
            .map(|_| ()),
        Mark::Undecided => chart.draw_series(std::iter::once(text("?"))).map(|_| ()),
        Mark::Infeasible => chart.draw_series(std::iter::once(text("×"))).map(|_| ()),
        Mark::Empty => Ok(()),
    }
    .map_err(err)
}

/// A heat map: `values[iy][ix]` (None: no data, left white), tick labels per column/row,
/// per-cell marks drawn as glyphs, and a colour bar labelled `value_label`.
pub struct Heat<'a> {
    /// Figure title.
    pub title: &'a str,
    /// x axis label.
    pub x_label: &'a str,
    /// y axis label.
    pub y_label: &'a str,
    /// Colour-bar label.
    pub value_label: &'a str,
    /// Labels of the x bins.
    pub x_ticks: Vec<String>,
    /// Labels of the y bins.
    pub y_ticks: Vec<String>,
    /// Values, row-major by y.
    pub values: Vec<Vec<Option<f64>>>,
    /// Marks, same shape.
    pub marks: Vec<Vec<Mark>>,
    /// Optional text per cell (e.g. counts), same shape.
    pub notes: Vec<Vec<String>>,
}

/// Draws a [`Heat`] map.
pub fn heatmap(path: &Path, h: &Heat<'_>) -> Result<()> {
    super::figures::register_font()?;
    let root = BitMapBackend::new(path, (1040, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(h.title, (FAMILY, 22).into_font())
        .map_err(err)?;
    let (main, bar) = root.split_horizontally(900);
    let (nx, ny) = (h.x_ticks.len(), h.y_ticks.len());
    let (vmin, vmax) = value_range(h);
    let norm = |v: f64| {
        if vmax > vmin {
            (v - vmin) / (vmax - vmin)
        } else {
            0.5
        }
    };
    let xt = h.x_ticks.clone();
    let yt = h.y_ticks.clone();
    let mut chart = ChartBuilder::on(&main)
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx * 2 + 1)
        .y_labels(ny * 2 + 1)
        .x_label_formatter(&|v| tick(&xt, *v))
        .y_label_formatter(&|v| tick(&yt, *v))
        .x_desc(h.x_label)
        .y_desc(h.y_label)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(err)?;
    for iy in 0..ny {
        for ix in 0..nx {
            draw_cell(&mut chart, h, (ix, iy), &norm)?;
        }
    }
    colour_bar(&bar, vmin, vmax, h.value_label)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The range of the map's values ([0, 1] when there are none; never empty).
fn value_range(h: &Heat<'_>) -> (f64, f64) {
    let (vmin, vmax) = h
        .values
        .iter()
        .flatten()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    if vmin.is_finite() {
        (vmin, vmax.max(vmin + 1e-300))
    } else {
        (0.0, 1.0)
    }
}

/// One cell of the map: its shade, its glyph and note, and the frame of the best cell.
fn draw_cell(
    chart: &mut Chart<'_, '_>,
    h: &Heat<'_>,
    (ix, iy): (usize, usize),
    norm: &dyn Fn(f64) -> f64,
) -> Result<()> {
    let v = h.values.get(iy).and_then(|r| r.get(ix)).copied().flatten();
    let fill = v.map_or(WHITE, |v| shade(norm(v)));
    let (x, y) = (ix as f64, iy as f64);
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x, y), (x + 1.0, y + 1.0)],
            fill.filled(),
        )))
        .map_err(err)?;
    let dark = v.is_some_and(|v| norm(v) > 0.5);
    let ink = if dark { WHITE } else { BLACK };
    let mark = h
        .marks
        .get(iy)
        .and_then(|r| r.get(ix))
        .copied()
        .unwrap_or(Mark::Plain);
    let note = h
        .notes
        .get(iy)
        .and_then(|r| r.get(ix))
        .cloned()
        .unwrap_or_default();
    let glyph = match mark {
        Mark::Undecided => "? ",
        Mark::Infeasible => "× ",
        _ => "",
    };
    let label = format!("{glyph}{note}");
    if !label.trim().is_empty() {
        chart
            .draw_series(std::iter::once(centred(label, (x + 0.5, y + 0.5), 13, ink)))
            .map_err(err)?;
    }
    if mark == Mark::Best {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x + 0.03, y + 0.03), (x + 0.97, y + 0.97)],
                ink.stroke_width(3),
            )))
            .map_err(err)?;
    }
    Ok(())
}

fn tick(labels: &[String], v: f64) -> String {
    let f = v - v.floor();
    if (f - 0.5).abs() < 1e-6 {
        labels.get(v.floor() as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(76)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .draw()
        .map_err(err)?;
    let steps = 100;
    let span = hi - lo;
    chart
        .draw_series((0..steps).map(|i| {
            let a = lo + span * i as f64 / steps as f64;
            let b = lo + span * (i + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                shade((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// One series of a bar chart: name, values per group, lower and upper bounds, fill shade.
pub struct BarSeries {
    /// Legend name.
    pub name: String,
    /// (estimate, lower, upper) per group.
    pub values: Vec<(f64, f64, f64)>,
    /// Fill.
    pub fill: RGBColor,
}

/// Grouped bars (one group per label) with interval whiskers.
pub fn bars(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[BarSeries],
) -> Result<()> {
    super::figures::register_font()?;
    let root = BitMapBackend::new(path, (1040, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FAMILY, 22).into_font()).map_err(err)?;
    let (lo, hi) = range(
        series
            .iter()
            .flat_map(|s| s.values.iter().flat_map(|v| [v.0, v.1, v.2]))
            .chain([0.0]),
    );
    let ng = groups.len();
    let labels = groups.to_vec();
    let mut chart = ChartBuilder::on(&root)
        .margin(16)
        .x_label_area_size(70)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..ng as f64, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(ng * 2 + 1)
        .x_label_formatter(&|v| tick(&labels, *v))
        .y_desc(y_label)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let ns = series.len().max(1) as f64;
    let width = 0.8 / ns;
    for (si, s) in series.iter().enumerate() {
        let fill = s.fill;
        let x_of = move |g: usize| g as f64 + 0.1 + width * si as f64;
        chart
            .draw_series(s.values.iter().enumerate().map(|(g, v)| {
                Rectangle::new(
                    [(x_of(g), 0.0), (x_of(g) + width * 0.9, v.0)],
                    fill.filled(),
                )
            }))
            .map_err(err)?
            .label(s.name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], fill.filled()));
        chart
            .draw_series(s.values.iter().enumerate().map(|(g, v)| {
                Rectangle::new(
                    [(x_of(g), 0.0), (x_of(g) + width * 0.9, v.0)],
                    BLACK.stroke_width(1),
                )
            }))
            .map_err(err)?;
        chart
            .draw_series(
                s.values
                    .iter()
                    .enumerate()
                    .flat_map(|(g, v)| whisker(x_of(g) + width * 0.45, v.1, v.2, width * 0.2)),
            )
            .map_err(err)?;
    }
    super::figures::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 15, 0.9)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The glyph of a [`LogSeries`]: series differ by shape as well as shade, so that a grey-scale
/// print keeps them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Glyph {
    /// A filled circle.
    Circle,
    /// An open square.
    Square,
    /// An open triangle.
    Triangle,
    /// A cross.
    Cross,
    /// A filled diamond.
    Diamond,
}

/// One series of a [`LogLog`] panel: legend name, points (x, y), both positive (others are
/// left out), joined in their order, and how they are drawn.
pub struct LogSeries {
    /// Legend name.
    pub name: String,
    /// The points, joined in this order.
    pub points: Vec<(f64, f64)>,
    /// The point glyph.
    pub glyph: Glyph,
    /// Line and glyph colour.
    pub ink: RGBColor,
}

/// One panel of a [`LogLog`] figure.
pub struct LogPanel {
    /// Panel title.
    pub title: String,
    /// Its series.
    pub series: Vec<LogSeries>,
    /// Points circled and labelled (e.g. the default setting).
    pub highlights: Vec<((f64, f64), String)>,
}

/// Panels side by side on log–log axes that share their labels and a dashed horizontal
/// reference line (e.g. an accuracy target).
pub struct LogLog<'a> {
    /// Figure title.
    pub title: &'a str,
    /// x axis label.
    pub x_label: &'a str,
    /// y axis label.
    pub y_label: &'a str,
    /// The panels, left to right.
    pub panels: Vec<LogPanel>,
    /// A horizontal line at y with its label.
    pub reference: Option<(f64, String)>,
}

/// Draws a [`LogLog`] figure; the axes of every panel span all panels' points.
pub fn log_log(path: &Path, fig: &LogLog<'_>) -> Result<()> {
    super::figures::register_font()?;
    let width = 40 + 520 * fig.panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (width, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(fig.title, (FAMILY, 22).into_font())
        .map_err(err)?;
    let points = || {
        fig.panels
            .iter()
            .flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().copied()))
            .filter(plottable)
    };
    let ys = points()
        .map(|p| p.1)
        .chain(fig.reference.iter().map(|r| r.0));
    let axes = (decades(points().map(|p| p.0)), decades(ys));
    let areas = root.split_evenly((1, fig.panels.len().max(1)));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        log_panel(area, fig, panel, axes)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// A point a log–log axis can show.
fn plottable(&(x, y): &(f64, f64)) -> bool {
    x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()
}

/// One panel of a [`LogLog`] figure on `area` with the x and y ranges `axes`.
fn log_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    fig: &LogLog<'_>,
    panel: &LogPanel,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    if let Some((y, label)) = &fig.reference {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, *y), (x1, *y)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(err)?;
        let at = (x0 * (x1 / x0).powf(0.02), *y * (y1 / y0).powf(0.025));
        let font = (FAMILY, 13).into_font().color(&grey);
        chart
            .draw_series(std::iter::once(Text::new(label.clone(), at, font)))
            .map_err(err)?;
    }
    for s in &panel.series {
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(plottable).collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), s.ink.stroke_width(1)))
            .map_err(err)?;
        draw_glyphs(&mut chart, &pts, s.glyph, s.ink)?.label(s.name.as_str());
    }
    for (at, label) in &panel.highlights {
        let ring = EmptyElement::at(*at)
            + Circle::new((0, 0), 11, BLACK.stroke_width(2))
            + Text::new(label.clone(), (14, 6), (FAMILY, 15).into_font());
        chart.draw_series(std::iter::once(ring)).map_err(err)?;
    }
    super::figures::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14, 0.9)
}

/// The glyphs of one series at `pts`, with the same glyph as its legend entry.
fn draw_glyphs<'c, 'a, 'b, CT>(
    chart: &'c mut ChartContext<'a, BitMapBackend<'b>, CT>,
    pts: &[(f64, f64)],
    glyph: Glyph,
    ink: RGBColor,
) -> Result<&'c mut plotters::chart::SeriesAnno<'a, BitMapBackend<'b>>>
where
    'b: 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let open = ink.stroke_width(2);
    let at = |p: (f64, f64)| EmptyElement::at(p);
    let anno = match glyph {
        Glyph::Circle => chart
            .draw_series(
                pts.iter()
                    .map(|&p| at(p) + Circle::new((0, 0), 4, ink.filled())),
            )
            .map_err(err)?
            .legend(move |c| EmptyElement::at(c) + Circle::new((0, 0), 4, ink.filled())),
        Glyph::Square => chart
            .draw_series(
                pts.iter()
                    .map(|&p| at(p) + Rectangle::new([(-4, -4), (4, 4)], open)),
            )
            .map_err(err)?
            .legend(move |c| EmptyElement::at(c) + Rectangle::new([(-4, -4), (4, 4)], open)),
        Glyph::Triangle => {
            let edge = vec![(0, -6), (5, 4), (-5, 4), (0, -6)];
            let e2 = edge.clone();
            chart
                .draw_series(
                    pts.iter()
                        .map(|&p| at(p) + PathElement::new(edge.clone(), open)),
                )
                .map_err(err)?
                .legend(move |c| EmptyElement::at(c) + PathElement::new(e2.clone(), open))
        }
        Glyph::Cross => chart
            .draw_series(pts.iter().map(|&p| at(p) + Cross::new((0, 0), 5, open)))
            .map_err(err)?
            .legend(move |c| EmptyElement::at(c) + Cross::new((0, 0), 5, open)),
        Glyph::Diamond => {
            let shape = vec![(0, -6), (6, 0), (0, 6), (-6, 0)];
            let s2 = shape.clone();
            chart
                .draw_series(
                    pts.iter()
                        .map(|&p| at(p) + Polygon::new(shape.clone(), ink.filled())),
                )
                .map_err(err)?
                .legend(move |c| EmptyElement::at(c) + Polygon::new(s2.clone(), ink.filled()))
        }
    };
    Ok(anno)
}

/// Whole decades around the positive finite values ([1, 10] when there are none).
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_is_monotone_in_lightness() {
        // Rec. 601 luma must fall strictly from t = 0 to t = 1, so grey-scale prints keep order.
        let luma =
            |c: RGBColor| 0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2);
        let mut last = f64::INFINITY;
        for i in 0..=50 {
            let l = luma(shade(i as f64 / 50.0));
            assert!(l < last, "luma not decreasing at {i}: {l} >= {last}");
            last = l;
        }
    }

    #[test]
    fn log_axes_span_whole_decades_around_the_points() {
        assert_eq!(decades([3e3, 4.5e4].into_iter()), (1e3, 1e5));
        assert_eq!(
            decades([2e-9, 1e-4, 0.0, f64::NAN].into_iter()),
            (1e-9, 1e-4)
        );
        // One value on a decade still gets a decade of room.
        assert_eq!(decades([1e-4].into_iter()), (1e-4, 1e-3));
        assert_eq!(decades(std::iter::empty()), (1.0, 10.0));
    }
}
