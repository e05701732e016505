//! `tether study envelope DIR --x KEY [--y KEY] [--bins N] [--event EVENT] [--mean COLUMN]`:
//! the probability of an event (default `not completed`) in bins of one or two input columns,
//! each with its Wilson interval, and optionally the conditional mean of an output per bin
//! (Student t) — as a table, JSON, and a figure (a curve with an interval band in 1-D, a heat
//! map in 2-D).
//!
//! Bins: a column with at most N distinct values gets one bin per value; otherwise N equal
//! widths over [min, max] (the last bin closed). `--filter EVENT` keeps only the rows with the
//! event (e.g. one sweep cell: `--filter "control.retrieval_rate_per_s == 1.27e-4"`). The
//! probability is over all rows of the bin, failed cases included. Wilson intervals treat the
//! rows of a bin as independent trials: for Latin-hypercube rows that is conservative; for a
//! uniform Sobol' box the "probability" is the failing fraction of the bin's area, and the
//! interval is a rough guide only.

use super::expr::parse_event;
use super::frame::{labelled, Frame, RowArgs};
use super::intervals::{self, Blocks};
use super::plot::{self, Heat, Mark};
use super::rank::sig;
use crate::InputError;
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;
use tether_stats::{means, proportions, Estimate};

/// `tether study envelope` arguments.
#[derive(Debug, clap::Args)]
pub struct EnvelopeArgs {
    /// Dataset directory.
    pub dir: PathBuf,
    /// Input column (or dotted key) on the x axis.
    #[arg(long, value_name = "KEY")]
    pub x: String,
    /// Second input column for a 2-D map.
    #[arg(long, value_name = "KEY")]
    pub y: Option<String>,
    /// Bins per axis (default 10 in 1-D, 8 in 2-D).
    #[arg(long, value_name = "N")]
    pub bins: Option<usize>,
    /// The event whose probability is mapped (docs/study-spec.md).
    #[arg(long, value_name = "EVENT", default_value = "not completed")]
    pub event: String,
    /// Also the conditional mean of this output column per bin.
    #[arg(long, value_name = "COLUMN")]
    pub mean: Option<String>,
    /// Row filter, confidence level, JSON.
    #[command(flatten)]
    pub rows: RowArgs,
    /// Write the figure (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub figure: Option<PathBuf>,
}

/// The bins of one axis.
#[derive(Debug, Clone, Serialize)]
pub struct Axis {
    /// Column name.
    pub column: String,
    /// Bin edges (N + 1) for equal-width bins, or the distinct values.
    pub edges: Vec<f64>,
    /// True when each bin is one distinct value.
    pub discrete: bool,
}

impl Axis {
    fn build(column: String, values: &[f64], bins: usize) -> Axis {
        let mut distinct: Vec<f64> = values.to_vec();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        if distinct.len() <= bins {
            return Axis {
                column,
                edges: distinct,
                discrete: true,
            };
        }
        let (lo, hi) = (distinct[0], distinct[distinct.len() - 1]);
        // The last edge is the maximum itself (lo + (hi − lo)·N/N can round below it).
        let edges = (0..=bins)
            .map(|i| {
                if i == bins {
                    hi
                } else {
                    lo + (hi - lo) * i as f64 / bins as f64
                }
            })
            .collect();
        Axis {
            column,
            edges,
            discrete: false,
        }
    }
    fn len(&self) -> usize {
        if self.discrete {
            self.edges.len()
        } else {
            self.edges.len() - 1
        }
    }
    fn bin(&self, v: f64) -> Option<usize> {
        if self.discrete {
            return self.edges.iter().position(|e| *e == v);
        }
        let n = self.len();
        let (lo, hi) = (self.edges[0], self.edges[n]);
        if !(v >= lo && v <= hi) {
            return None;
        }
        Some((((v - lo) / (hi - lo) * n as f64).floor() as usize).min(n - 1))
    }
    fn label(&self, i: usize) -> String {
        if self.discrete {
            sig(self.edges[i])
        } else {
            format!(
                "[{}, {}{}",
                sig(self.edges[i]),
                sig(self.edges[i + 1]),
                if i + 1 == self.len() { "]" } else { ")" }
            )
        }
    }
    fn center(&self, i: usize) -> f64 {
        if self.discrete {
            self.edges[i]
        } else {
            0.5 * (self.edges[i] + self.edges[i + 1])
        }
    }
}

/// One bin.
#[derive(Debug, Clone, Serialize)]
pub struct Bin {
    /// x bin index.
    pub ix: usize,
    /// y bin index (0 in 1-D).
    pub iy: usize,
    /// x bin as text.
    pub x: String,
    /// y bin as text.
    pub y: Option<String>,
    /// Rows in the bin.
    pub n: u64,
    /// Rows with the event.
    pub events: u64,
    /// P(event) with its Wilson interval (None when empty).
    pub probability: Option<Estimate>,
    /// Conditional mean of `--mean` (None when fewer than 2 values).
    pub mean: Option<Estimate>,
}

/// The envelope.
#[derive(Debug, Serialize)]
pub struct Envelope {
    /// The event.
    pub event: String,
    /// The filter, if any.
    pub filter: Option<String>,
    /// Rows used.
    pub rows: usize,
    /// x axis.
    pub x: Axis,
    /// y axis.
    pub y: Option<Axis>,
    /// `--mean` column.
    pub mean_of: Option<String>,
    /// Bins (row-major by y).
    pub bins: Vec<Bin>,
    /// Notes on what the intervals mean for this design.
    pub notes: Vec<String>,
}

/// The number of bins per axis after checking the confidence level and the bin count.
fn bins_of(a: &EnvelopeArgs) -> Result<usize> {
    a.rows.check()?;
    let bins = a.bins.unwrap_or(if a.y.is_some() { 8 } else { 10 });
    if !(1..=200).contains(&bins) {
        return Err(InputError(format!("--bins {bins}: expected 1 to 200")).into());
    }
    Ok(bins)
}

/// The per-row columns an envelope is computed from.
struct Columns {
    event: Vec<bool>,
    xs: Vec<Option<f64>>,
    ys: Option<Vec<Option<f64>>>,
    means: Option<Vec<Option<f64>>>,
    blocks: Option<Blocks>,
}

/// Computes the envelope.
pub fn envelope(f: &Frame, a: &EnvelopeArgs) -> Result<Envelope> {
    let bins = bins_of(a)?;
    let mut notes = Vec::new();
    let event = parse_event(&a.event)?.mask(f, &mut notes)?;
    let keep = a.rows.keep(f, &mut notes)?;
    let c = Columns {
        event,
        xs: f.numeric(&a.x)?,
        ys: a.y.as_deref().map(|y| f.numeric(y)).transpose()?,
        means: a.mean.as_deref().map(|m| f.numeric(m)).transpose()?,
        blocks: Blocks::of(f)?,
    };
    let rows: Vec<usize> = (0..f.rows())
        .filter(|&i| keep[i] && c.xs[i].is_some() && c.ys.as_ref().is_none_or(|y| y[i].is_some()))
        .collect();
    if rows.is_empty() {
        return Err(
            InputError("envelope: no rows left (check --filter and the columns)".into()).into(),
        );
    }
    let col = |k: &str| f.resolve(k).unwrap_or_else(|| k.to_string());
    let x_vals: Vec<f64> = rows.iter().filter_map(|&i| c.xs[i]).collect();
    let x = Axis::build(col(&a.x), &x_vals, bins);
    let y = match (&a.y, &c.ys) {
        (Some(k), Some(yv)) => {
            let v: Vec<f64> = rows.iter().filter_map(|&i| yv[i]).collect();
            Some(Axis::build(col(k), &v, bins))
        }
        _ => None,
    };
    let out = members(&rows, &c, &x, y.as_ref())
        .iter()
        .enumerate()
        .map(|(j, m)| bin_stats(j, m, &c, &x, y.as_ref(), a.rows.confidence))
        .collect::<Result<Vec<_>>>()?;
    if let Some(s) = &f.study {
        notes.push(design_note(s.design().as_str(), c.blocks.as_ref()));
    }
    Ok(Envelope {
        event: a.event.clone(),
        filter: a.rows.filter.clone(),
        rows: rows.len(),
        x,
        y,
        mean_of: a.mean.as_deref().map(col),
        bins: out,
        notes,
    })
}

/// The rows of each bin (row-major by y).
fn members(rows: &[usize], c: &Columns, x: &Axis, y: Option<&Axis>) -> Vec<Vec<usize>> {
    let ny = y.map_or(1, Axis::len);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); x.len() * ny];
    for &i in rows {
        let ix = x.bin(c.xs[i].unwrap_or(f64::NAN));
        let iy = match (y, &c.ys) {
            (Some(ax), Some(yv)) => ax.bin(yv[i].unwrap_or(f64::NAN)),
            _ => Some(0),
        };
        if let (Some(ix), Some(iy)) = (ix, iy) {
            members[iy * x.len() + ix].push(i);
        }
    }
    members
}

/// Bin `j` with rows `m`: counts, P(event) and the conditional mean, design-aware.
fn bin_stats(
    j: usize,
    m: &[usize],
    c: &Columns,
    x: &Axis,
    y: Option<&Axis>,
    confidence: f64,
) -> Result<Bin> {
    let (ix, iy) = (j % x.len(), j / x.len());
    let k = m.iter().filter(|&&i| c.event[i]).count() as u64;
    let n = m.len() as u64;
    let vals: Vec<f64> = c
        .means
        .as_ref()
        .map(|mv| m.iter().filter_map(|&i| mv[i]).collect())
        .unwrap_or_default();
    Ok(Bin {
        ix,
        iy,
        x: x.label(ix),
        y: y.map(|a| a.label(iy)),
        n,
        events: k,
        probability: match &c.blocks {
            Some(b) => intervals::proportion(m, |i| c.event[i], Some(b), confidence)?,
            None => (n > 0)
                .then(|| proportions::wilson(k, n, confidence))
                .transpose()?,
        },
        mean: match (&c.blocks, &c.means) {
            (Some(b), Some(mv)) => b.interval(m, |i| mv[i], confidence)?,
            _ => (vals.len() >= 2)
                .then(|| means::student_t(&vals, confidence))
                .transpose()?,
        },
    })
}

/// What the intervals mean for the design (RQMC: [`intervals::design_note`]).
fn design_note(design: &str, blocks: Option<&Blocks>) -> String {
    if let Some(note) = blocks.and_then(|b| intervals::design_note(design, Some(b))) {
        return note;
    }
    match design {
        "sobol" => "Sobol' design: the rows of a bin are not independent trials; over a uniform box P is the failing fraction of the bin's area and the Wilson interval is a rough (typically conservative) guide".into(),
        "latin_hypercube" => "Latin hypercube design: Wilson intervals treat rows as independent, which is conservative for stratified samples".into(),
        d => format!("{d} design: rows are independent draws; Wilson intervals apply as stated"),
    }
}

/// Runs `tether study envelope`.
pub fn run(a: &EnvelopeArgs) -> Result<()> {
    if let Some(p) = &a.figure {
        crate::atomic::check_destination("--figure", p, &["png"])?;
    }
    let f = Frame::load(&a.dir)?;
    let e = envelope(&f, a)?;
    if let Some(p) = &a.figure {
        figure(&e, p)?;
    }
    if a.rows.json {
        crate::outln!("{}", serde_json::to_string_pretty(&e)?);
        return Ok(());
    }
    crate::out!("{}", text(&e, a.rows.confidence));
    if let Some(p) = &a.figure {
        crate::outln!("figure: {}", p.display());
    }
    Ok(())
}

fn text(e: &Envelope, confidence: f64) -> String {
    let mut s = format!(
        "P({}) by {}{} over {} rows{}; Wilson {} % intervals\n\n",
        e.event,
        labelled(&e.x.column),
        e.y.as_ref()
            .map(|y| format!(" and {}", labelled(&y.column)))
            .unwrap_or_default(),
        e.rows,
        e.filter
            .as_ref()
            .map(|f| format!(" with {f}"))
            .unwrap_or_default(),
        confidence * 100.0
    );
    s.push_str(&format!("{:<26}", e.x.column));
    if let Some(y) = &e.y {
        s.push_str(&format!(" {:<26}", y.column));
    }
    s.push_str(&format!(
        " {:>6} {:>6} {:<28}",
        "n", "events", "P [interval]"
    ));
    if let Some(m) = &e.mean_of {
        s.push_str(&format!(" mean {}", labelled(m)));
    }
    s.push('\n');
    for b in &e.bins {
        s.push_str(&format!("{:<26}", b.x));
        if let Some(y) = &b.y {
            s.push_str(&format!(" {y:<26}"));
        }
        let p = b
            .probability
            .map(|p| format!("{:.4} [{:.4}, {:.4}]", p.estimate, p.lower, p.upper))
            .unwrap_or_else(|| "-".into());
        s.push_str(&format!(" {:>6} {:>6} {p:<28}", b.n, b.events));
        if e.mean_of.is_some() {
            s.push_str(
                &b.mean
                    .map(|m| format!(" {} [{}, {}]", sig(m.estimate), sig(m.lower), sig(m.upper)))
                    .unwrap_or_else(|| " -".into()),
            );
        }
        s.push('\n');
    }
    for n in &e.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s
}

fn figure(e: &Envelope, path: &std::path::Path) -> Result<()> {
    let title = format!(
        "P({}){}",
        e.event,
        e.filter
            .as_ref()
            .map(|f| format!(" with {f}"))
            .unwrap_or_default()
    );
    let Some(y) = &e.y else {
        let pts: Vec<plot::Point> = e
            .bins
            .iter()
            .filter_map(|b| {
                let p = b.probability?;
                Some((e.x.center(b.ix), p.estimate, p.lower, p.upper, Mark::Plain))
            })
            .collect();
        return plot::curve(
            path,
            &title,
            &labelled(&e.x.column),
            &format!("P({})", e.event),
            &pts,
            true,
        );
    };
    let (nx, ny) = (e.x.len(), y.len());
    let mut values = vec![vec![None; nx]; ny];
    let mut notes = vec![vec![String::new(); nx]; ny];
    for b in &e.bins {
        values[b.iy][b.ix] = b.probability.map(|p| p.estimate);
        notes[b.iy][b.ix] = if b.n > 0 {
            format!("{}/{}", b.events, b.n)
        } else {
            String::new()
        };
    }
    plot::heatmap(
        path,
        &Heat {
            title: &title,
            x_label: &labelled(&e.x.column),
            y_label: &labelled(&y.column),
            value_label: &format!("P({})", e.event),
            x_ticks: (0..nx).map(|i| e.x.label(i)).collect(),
            y_ticks: (0..ny).map(|i| y.label(i)).collect(),
            values,
            marks: vec![vec![Mark::Plain; nx]; ny],
            notes,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_equal_width_with_a_closed_last_bin_or_one_per_value() {
        let a = Axis::build("x".into(), &[0.0, 1.0, 2.5, 6.0, 10.0], 4);
        assert_eq!(a.edges, vec![0.0, 2.5, 5.0, 7.5, 10.0]);
        assert_eq!(a.bin(0.0), Some(0));
        assert_eq!(a.bin(2.5), Some(1));
        assert_eq!(a.bin(10.0), Some(3), "the maximum falls in the last bin");
        assert_eq!(a.bin(10.5), None);
        // A maximum that lo + (hi − lo)·N/N rounds below still falls in the last bin.
        let (lo, hi) = (-0.5986306372115064, -0.21303767665845233);
        let a = Axis::build("x".into(), &[lo, -0.3, hi], 1);
        assert_eq!(a.bin(hi), Some(0));
        let d = Axis::build("x".into(), &[1.27e-4, 2e-4, 1.27e-4], 10);
        assert!(d.discrete);
        assert_eq!(d.len(), 2);
        assert_eq!(d.bin(2e-4), Some(1));
    }
}
