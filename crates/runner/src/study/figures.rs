//! The PNG figures of `tether study report`, drawn with plotters and the embedded DejaVu Sans
//! subset of the paper figures (no system fonts): outcome probabilities with their intervals,
//! histogram and ECDF of an output split by outcome, running estimates with their bands
//! against the number of cases, scatters of the strongest input–output pairs, and last run's
//! distributions under this run's.
//!
//! Colours: a palette whose grey levels (luma 0.299 R + 0.587 G + 0.114 B) are at least ~30
//! apart, so a grey-scale print still separates the series; lines also differ in dash pattern
//! and bars carry black outlines. Every axis names its quantity and unit.

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use tether_stats::running::RunningEstimate;

/// Colours by outcome index, ordered by grey level: black (luma 0), dark blue (51), crimson
/// (84), orange (119), sky blue (158), yellow (213).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 60, 140),
    RGBColor(180, 40, 60),
    RGBColor(213, 94, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
];

/// Colour of series `i`.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Grey level of a colour (ITU-R BT.601 luma).
pub fn luma(c: RGBColor) -> f64 {
    0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64
}

const FAMILY: &str = crate::paper::FAMILY;

/// Registers the embedded font with plotters (idempotent).
pub fn register_font() -> Result<()> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, crate::paper::FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the embedded font cannot be parsed"))
    }
}

/// A compact tick label: plain decimals for moderate magnitudes, else scientific (`4e10`).
pub fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
    }
}

fn pe<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One series of values with its label (an outcome, a run).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour index into [`PALETTE`].
    pub colour: usize,
    /// Values, already in the plotted unit.
    pub values: Vec<f64>,
}

/// A probability bar: label, estimate, interval.
#[derive(Debug, Clone)]
pub struct Bar {
    /// Category (an outcome).
    pub label: String,
    /// Count and cases, printed on the bar.
    pub count: u64,
    /// Probability estimate.
    pub estimate: f64,
    /// Interval.
    pub lower: f64,
    /// Interval.
    pub upper: f64,
}

fn range_of<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.03).max(hi.abs().max(1.0) * 1e-9);
    (lo - pad, hi + pad)
}

/// Outcome probabilities over all cases with their Wilson intervals.
pub fn outcome_bars(path: &Path, size: (u32, u32), title: &str, bars: &[Bar]) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let k = bars.len().max(1) as f64;
    let top = bars.iter().map(|b| b.upper).fold(0.0, f64::max).max(0.05) * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..k - 0.5, 0.0..top.min(1.05))
        .map_err(pe)?;
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    let fmt = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            labels.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(bars.len().max(1) * 2 + 1)
        .x_label_formatter(&fmt)
        .x_desc("outcome")
        .y_desc("probability over all cases [-]")
        .y_label_formatter(&tick)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .draw()
        .map_err(pe)?;
    for (i, b) in bars.iter().enumerate() {
        let x = i as f64;
        let c = colour(i);
        chart
            .draw_series([Rectangle::new(
                [(x - 0.3, 0.0), (x + 0.3, b.estimate)],
                c.mix(0.85).filled(),
            )])
            .map_err(pe)?;
        chart
            .draw_series([Rectangle::new(
                [(x - 0.3, 0.0), (x + 0.3, b.estimate)],
                BLACK.stroke_width(1),
            )])
            .map_err(pe)?;
        let whisker =
            |y: f64| PathElement::new(vec![(x - 0.08, y), (x + 0.08, y)], BLACK.stroke_width(2));
        chart
            .draw_series([
                PathElement::new(vec![(x, b.lower), (x, b.upper)], BLACK.stroke_width(2)),
                whisker(b.lower),
                whisker(b.upper),
            ])
            .map_err(pe)?;
        let text = format!("{} ({:.2} %)", b.count, 100.0 * b.estimate);
        chart
            .draw_series([Text::new(
                text,
                (x - 0.28, b.upper + top * 0.02),
                (FAMILY, 14).into_font(),
            )])
            .map_err(pe)?;
    }
    root.present().map_err(pe)?;
    Ok(())
}

/// Histogram (stacked by series) and ECDF (one line per series) of one output, side by side.
pub fn distribution(
    path: &Path,
    size: (u32, u32),
    title: &str,
    x_label: &str,
    series: &[Series],
) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let root = root.titled(title, (FAMILY, 20)).map_err(pe)?;
    let (left, right) = root.split_horizontally(size.0 / 2);
    histogram(&left, x_label, series, true)?;
    ecdf(&right, x_label, series, &[])?;
    root.present().map_err(pe)?;
    Ok(())
}

/// Bin edges over the values: √n rule capped to 10…60 bins.
fn edges(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let bins = ((n as f64).sqrt().round() as usize).clamp(10, 60);
    let w = (hi - lo) / bins as f64;
    (0..=bins).map(|i| lo + w * i as f64).collect()
}

fn counts(values: &[f64], e: &[f64]) -> Vec<f64> {
    let bins = e.len() - 1;
    let w = e[1] - e[0];
    let mut c = vec![0.0; bins];
    for &v in values {
        let i = (((v - e[0]) / w).floor().max(0.0) as usize).min(bins - 1);
        c[i] += 1.0;
    }
    c
}

/// Histogram panel: stacked bars when `stacked`, else outlines (dashed for series > 0).
fn histogram(area: &Area, x_label: &str, series: &[Series], stacked: bool) -> Result<()> {
    let (lo, hi) = range_of(series.iter().flat_map(|s| s.values.iter()));
    let n = series.iter().map(|s| s.values.len()).sum::<usize>();
    let e = edges(lo, hi, n);
    let per: Vec<Vec<f64>> = series.iter().map(|s| counts(&s.values, &e)).collect();
    let top = if stacked {
        (0..e.len() - 1)
            .map(|b| per.iter().map(|c| c[b]).sum::<f64>())
            .fold(1.0, f64::max)
    } else {
        per.iter()
            .flat_map(|c| c.iter().copied())
            .fold(1.0, f64::max)
    };
    let mut chart = panel(area, (lo, hi), top * 1.08, x_label, "cases per bin")?;
    let mut base = vec![0.0; e.len() - 1];
    for (s, c) in series.iter().zip(&per) {
        let col = colour(s.colour);
        if stacked {
            let rects: Vec<Rectangle<(f64, f64)>> = (0..c.len())
                .filter(|&b| c[b] > 0.0)
                .flat_map(|b| {
                    let r = [(e[b], base[b]), (e[b + 1], base[b] + c[b])];
                    [
                        Rectangle::new(r, col.mix(0.85).filled()),
                        Rectangle::new(r, BLACK.stroke_width(1)),
                    ]
                })
                .collect();
            chart
                .draw_series(rects)
                .map_err(pe)?
                .label(s.label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], col.filled()));
            for b in 0..c.len() {
                base[b] += c[b];
            }
        } else {
            let mut pts = vec![(e[0], 0.0)];
            for b in 0..c.len() {
                pts.push((e[b], c[b]));
                pts.push((e[b + 1], c[b]));
            }
            pts.push((e[c.len()], 0.0));
            let style = col.stroke_width(2);
            line(&mut chart, pts, s.colour, style, &s.label)?;
        }
    }
    legend(&mut chart)
}

/// A chart with real axes drawn into a PNG.
pub type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A distribution panel over x in `lo..hi` and y in `0..top`, with its mesh and axis labels.
fn panel<'a, 'b>(
    area: &'a Area<'b>,
    (lo, hi): (f64, f64),
    top: f64,
    x_label: &str,
    y_label: &str,
) -> Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_labels(6)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(pe)?;
    Ok(chart)
}

/// A line with dash pattern by series index (solid, dashed, dotted, long dash, …).
fn line<'a, 'b>(
    chart: &mut Chart<'a, 'b>,
    pts: Vec<(f64, f64)>,
    i: usize,
    style: ShapeStyle,
    label: &str,
) -> Result<()> {
    let col = style.color;
    let legend =
        move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3));
    let dash = [(0, 0), (10, 5), (3, 4), (18, 6), (6, 3), (2, 2)][i % 6];
    if dash.0 == 0 {
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(pe)?
            .label(label)
            .legend(legend);
    } else {
        chart
            .draw_series(DashedLineSeries::new(pts, dash.0, dash.1, style))
            .map_err(pe)?
            .label(label)
            .legend(legend);
    }
    Ok(())
}

fn legend<'a, 'b>(chart: &mut Chart<'a, 'b>) -> Result<()>
where
    'b: 'a,
{
    draw_legend(chart, SeriesLabelPosition::UpperLeft, 13, 0.85)
}

/// The series legend of every tether figure: a framed box at `position`, labels in the
/// embedded font at `font` px, the background white at `opacity`.
pub fn draw_legend<'a, 'b, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, CT>,
    position: SeriesLabelPosition,
    font: u32,
    opacity: f64,
) -> Result<()>
where
    'b: 'a,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .label_font((FAMILY, font))
        .position(position)
        .draw()
        .map_err(pe)
}

/// ECDF panel: one step line per series (and the `extra` series after them).
fn ecdf(area: &Area, x_label: &str, series: &[Series], extra: &[Series]) -> Result<()> {
    let all: Vec<&Series> = series.iter().chain(extra).collect();
    let (lo, hi) = range_of(all.iter().flat_map(|s| s.values.iter()));
    let mut chart = panel(area, (lo, hi), 1.0, x_label, "fraction of cases <= x [-]")?;
    for s in &all {
        if s.values.is_empty() {
            continue;
        }
        let mut v = s.values.clone();
        v.sort_by(f64::total_cmp);
        let n = v.len() as f64;
        let step = (v.len() / 1500).max(1);
        let mut pts = vec![(lo, 0.0)];
        for (i, x) in v.iter().enumerate().step_by(step) {
            pts.push((*x, i as f64 / n));
            pts.push((*x, ((i + step).min(v.len())) as f64 / n));
        }
        pts.push((hi, 1.0));
        line(
            &mut chart,
            pts,
            s.colour,
            colour(s.colour).stroke_width(2),
            &format!("{} (n {})", s.label, v.len()),
        )?;
    }
    legend(&mut chart)
}

/// A running estimate for the convergence figure.
pub struct Running<'a> {
    /// Panel's y-axis label with unit.
    pub y_label: String,
    /// Estimate with its band.
    pub estimate: &'a RunningEstimate,
    /// Scale applied to the values (unit conversion).
    pub scale: f64,
}

/// Running estimates with their bands against the number of cases (log axis), stacked.
pub fn running(path: &Path, size: (u32, u32), title: &str, panels: &[Running]) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let root = root.titled(title, (FAMILY, 20)).map_err(pe)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (p, area) in panels.iter().zip(areas.iter()) {
        running_panel(area, p)?;
    }
    root.present().map_err(pe)?;
    Ok(())
}

fn running_panel(area: &Area, p: &Running) -> Result<()> {
    let pts = &p.estimate.points;
    let n_max = pts.last().map_or(2, |q| q.n).max(2) as f64;
    // The y range covers the band from 20 cases on (the first few bands are huge).
    let from = pts.iter().filter(|q| q.n >= 20.min(pts.len()));
    let (lo, hi) = range_of(
        from.flat_map(|q| [q.lower * p.scale, q.upper * p.scale])
            .collect::<Vec<_>>()
            .iter(),
    );
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(80)
        .build_cartesian_2d((1.0..n_max).log_scale(), lo..hi)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc("number of cases (in case-id order) [-]")
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(pe)?;
    let clamp = |v: f64| v.clamp(lo, hi);
    let step = (pts.len() / 2000).max(1);
    let thin: Vec<_> = pts.iter().step_by(step).chain(pts.last()).collect();
    let band: Vec<(f64, f64)> = thin
        .iter()
        .map(|q| (q.n as f64, clamp(q.upper * p.scale)))
        .chain(
            thin.iter()
                .rev()
                .map(|q| (q.n as f64, clamp(q.lower * p.scale))),
        )
        .collect();
    let band_label = format!(
        "{:.0} % band ({})",
        100.0 * p.estimate.confidence,
        p.estimate.method
    );
    chart
        .draw_series([Polygon::new(band, colour(4).mix(0.45).filled())])
        .map_err(pe)?
        .label(band_label)
        .legend(|(x, y)| {
            Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour(4).mix(0.45).filled())
        });
    let est: Vec<(f64, f64)> = thin
        .iter()
        .map(|q| (q.n as f64, clamp(q.estimate * p.scale)))
        .collect();
    chart
        .draw_series(LineSeries::new(est, BLACK.stroke_width(2)))
        .map_err(pe)?
        .label("running estimate")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(pe)
}

/// One scatter panel: an input against an output, points coloured by outcome.
pub struct Scatter {
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Panel title (the pair and its rank correlation).
    pub title: String,
    /// Points (x, y, colour index).
    pub points: Vec<(f64, f64, usize)>,
}

/// Scatter panels in a grid of two columns.
pub fn scatters(
    path: &Path,
    size: (u32, u32),
    title: &str,
    panels: &[Scatter],
    legend_items: &[(String, usize)],
) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let root = root.titled(title, (FAMILY, 20)).map_err(pe)?;
    let rows = panels.len().div_ceil(2).max(1);
    let areas = root.split_evenly((rows, 2));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let (xl, xh) = range_of(p.points.iter().map(|q| &q.0));
        let (yl, yh) = range_of(p.points.iter().map(|q| &q.1));
        let mut chart = ChartBuilder::on(area)
            .caption(p.title.as_str(), (FAMILY, 15))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xl..xh, yl..yh)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc(p.x_label.as_str())
            .y_desc(p.y_label.as_str())
            .x_labels(5)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(pe)?;
        for (label, c) in legend_items {
            let col = colour(*c);
            let pts = p
                .points
                .iter()
                .filter(|q| q.2 == *c)
                .map(|q| Circle::new((q.0, q.1), 2, col.filled()));
            chart
                .draw_series(pts)
                .map_err(pe)?
                .label(label.as_str())
                .legend(move |(x, y)| Circle::new((x + 6, y), 4, col.filled()));
        }
        legend(&mut chart)?;
    }
    root.present().map_err(pe)?;
    Ok(())
}

/// One output of two runs for the comparison figure.
pub struct Versus {
    /// x-axis label with unit.
    pub x_label: String,
    /// Last run's values.
    pub baseline: Series,
    /// This run's values.
    pub candidate: Series,
}

/// Last run's distribution under this run's: histogram outlines and ECDFs, one row per output.
pub fn versus(path: &Path, size: (u32, u32), title: &str, rows: &[Versus]) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let root = root.titled(title, (FAMILY, 20)).map_err(pe)?;
    let areas = root.split_evenly((rows.len().max(1), 2));
    for (i, r) in rows.iter().enumerate() {
        let both = [r.baseline.clone(), r.candidate.clone()];
        histogram(&areas[2 * i], &r.x_label, &both, false)?;
        ecdf(&areas[2 * i + 1], &r.x_label, &both, &[])?;
    }
    root.present().map_err(pe)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_compact() {
        assert_eq!(tick(&5000.0), "5000");
        assert_eq!(tick(&0.25), "0.25");
        assert_eq!(tick(&4e10), "4e10");
        assert_eq!(tick(&1.5e-5), "1.5e-5");
        assert_eq!(tick(&0.0), "0");
    }

    #[test]
    fn palette_grey_levels_are_distinct() {
        let mut l: Vec<f64> = PALETTE.iter().map(|c| luma(*c)).collect();
        l.sort_by(f64::total_cmp);
        for w in l.windows(2) {
            assert!(w[1] - w[0] >= 30.0, "{l:?}");
        }
    }

    #[test]
    fn histogram_counts_every_value_once() {
        let v: Vec<f64> = (0..1000).map(|i| i as f64 / 999.0).collect();
        let e = edges(0.0, 1.0, v.len());
        assert_eq!(e.len(), 33);
        assert_eq!(counts(&v, &e).iter().sum::<f64>(), 1000.0);
    }
}
