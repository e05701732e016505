//! `tether study sensitivity DIR`: how strongly each sampled or swept input drives each output
//! — Spearman rank correlations and partial rank correlation coefficients (PRCC, the other
//! inputs partialled out), each with its Fisher-z interval and p-value, from tether-stats.
//! These apply to any design (Monte Carlo, Latin hypercube, Sobol', sweeps).
//!
//! Outputs (`--output`, repeatable): a numeric column (its rows with a value) or an event such
//! as `not completed` (its 0/1 indicator over every row). Default: `retrieval_time_s`,
//! `total_impulse_n_s` and `not completed`. Inputs: the study's randomly sampled keys and the
//! swept keys with more than one value, minus any constant in the rows used.
//!
//! For a study whose rows are in Saltelli layout (design `saltelli`, [`super::saltelli`]),
//! [`sobol_by_cell`] gives first-order and total Sobol' indices per sweep cell with bootstrap
//! intervals (tether-stats' Saltelli-2010/Jansen estimators, SALib's).

use super::design::Design;
use super::expr::parse_event;
use super::frame::{Frame, RowArgs};
use super::plot::{self, BarSeries};
use super::spec::column_name;
use crate::InputError;
use anyhow::Result;
use plotters::style::RGBColor;
use serde::Serialize;
use std::path::PathBuf;
use tether_stats::sensitivity::{prcc, sobol_indices, spearman, Correlation, SobolIndex};

/// `tether study sensitivity` arguments.
#[derive(Debug, clap::Args)]
pub struct SensitivityArgs {
    /// Dataset directory.
    pub dir: PathBuf,
    /// An output column or event (repeatable); default retrieval_time_s, total_impulse_n_s and
    /// `not completed`.
    #[arg(long = "output", value_name = "COLUMN|EVENT")]
    pub outputs: Vec<String>,
    /// Row filter, confidence level, JSON.
    #[command(flatten)]
    pub rows: RowArgs,
    /// Write a bar chart of the PRCCs (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub figure: Option<PathBuf>,
}

/// Sensitivity of one output to one input.
#[derive(Debug, Clone, Serialize)]
pub struct Entry {
    /// Input key.
    pub input: String,
    /// Spearman's ρ with interval and p-value (None: degenerate).
    pub spearman: Option<Correlation>,
    /// PRCC with interval and p-value (None: degenerate).
    pub prcc: Option<Correlation>,
}

/// All inputs for one output.
#[derive(Debug, Clone, Serialize)]
pub struct OutputSensitivity {
    /// Output column or event.
    pub output: String,
    /// Rows used.
    pub n: usize,
    /// Per input.
    pub inputs: Vec<Entry>,
    /// Why a statistic is missing, if one is.
    pub notes: Vec<String>,
}

/// The outputs to analyse: `--output` as given, or by default the retrieval time, the total
/// impulse and `not completed`.
fn outputs_of(a: &SensitivityArgs) -> Vec<String> {
    if a.outputs.is_empty() {
        vec![
            "retrieval_time_s".into(),
            "total_impulse_n_s".into(),
            "not completed".into(),
        ]
    } else {
        a.outputs.clone()
    }
}

fn inputs_of(f: &Frame) -> Result<Vec<String>> {
    let Some(s) = &f.study else {
        return Err(InputError(
            "sensitivity: the dataset has no study.toml (which columns are inputs?)".into(),
        )
        .into());
    };
    let mut keys: Vec<String> = s
        .samples()
        .iter()
        .filter(|(_, d)| d.is_random())
        .map(|(k, _)| k.clone())
        .chain(
            s.axes()
                .iter()
                .filter(|(_, v)| v.len() > 1)
                .map(|(k, _)| k.clone()),
        )
        .collect();
    keys.sort();
    Ok(keys)
}

fn output_values(f: &Frame, name: &str, warn: &mut Vec<String>) -> Result<Vec<Option<f64>>> {
    if f.resolve(name).is_some() {
        return f.numeric(name);
    }
    let m = parse_event(name)?.mask(f, warn)?;
    Ok(m.into_iter()
        .map(|b| Some(f64::from(u8::from(b))))
        .collect())
}

/// Computes rank correlations and PRCCs of every output.
pub fn analyse(f: &Frame, a: &SensitivityArgs) -> Result<Vec<OutputSensitivity>> {
    a.rows.check()?;
    let mut warn = Vec::new();
    let keep = a.rows.keep(f, &mut warn)?;
    let keys = inputs_of(f)?;
    let cols: Vec<Vec<Option<f64>>> = keys
        .iter()
        .map(|k| f.numeric(&column_name(k)))
        .collect::<Result<_>>()?;
    let outputs = outputs_of(a);
    outputs
        .iter()
        .map(|o| {
            let y = output_values(f, o, &mut warn)?;
            let rows: Vec<usize> = (0..f.rows())
                .filter(|&i| keep[i] && y[i].is_some() && cols.iter().all(|c| c[i].is_some()))
                .collect();
            one_output(o, &keys, &cols, &y, &rows, a.rows.confidence, &warn)
        })
        .collect()
}

fn one_output(
    name: &str,
    keys: &[String],
    cols: &[Vec<Option<f64>>],
    y: &[Option<f64>],
    rows: &[usize],
    confidence: f64,
    warn: &[String],
) -> Result<OutputSensitivity> {
    let yv: Vec<f64> = rows.iter().filter_map(|&i| y[i]).collect();
    let xs: Vec<Vec<f64>> = cols
        .iter()
        .map(|c| rows.iter().filter_map(|&i| c[i]).collect())
        .collect();
    let varying: Vec<usize> = (0..keys.len())
        .filter(|&j| xs[j].iter().any(|v| *v != xs[j][0]))
        .collect();
    let mut notes: Vec<String> = warn.to_vec();
    let slices: Vec<&[f64]> = varying.iter().map(|&j| xs[j].as_slice()).collect();
    let partial = match prcc(&slices, &yv, confidence) {
        Ok(p) => Some(p),
        Err(e) => {
            notes.push(format!("PRCC: {e}"));
            None
        }
    };
    let mut inputs = Vec::new();
    for (pos, &j) in varying.iter().enumerate() {
        let s = match spearman(&xs[j], &yv, confidence) {
            Ok(s) => Some(s),
            Err(e) => {
                notes.push(format!("Spearman {}: {e}", keys[j]));
                None
            }
        };
        inputs.push(Entry {
            input: keys[j].clone(),
            spearman: s,
            prcc: partial.as_ref().map(|p| p[pos]),
        });
    }
    Ok(OutputSensitivity {
        output: name.to_string(),
        n: rows.len(),
        inputs,
        notes,
    })
}

/// Runs `tether study sensitivity`.
pub fn run(a: &SensitivityArgs) -> Result<()> {
    if let Some(p) = &a.figure {
        crate::atomic::check_destination("--figure", p, &["png"])?;
    }
    let f = Frame::load(&a.dir)?;
    if f.study
        .as_ref()
        .is_some_and(|s| s.design() == Design::Saltelli)
    {
        return run_sobol(&f, a);
    }
    let res = analyse(&f, a)?;
    if let Some(p) = &a.figure {
        figure(&res, p)?;
    }
    if a.rows.json {
        crate::outln!("{}", serde_json::to_string_pretty(&res)?);
        return Ok(());
    }
    let design = f.study.as_ref().map_or("unknown", |s| s.design().as_str());
    crate::outln!(
        "rank correlations (Spearman) and partial rank correlations (PRCC) with Fisher-z {} % intervals; design {design}, {} rows",
        a.rows.confidence * 100.0,
        f.rows()
    );
    let c = |x: &Option<Correlation>| {
        x.map(|c| {
            format!(
                "{:+.3} [{:+.3}, {:+.3}] p {:.1e}",
                c.coefficient.estimate, c.coefficient.lower, c.coefficient.upper, c.p_value
            )
        })
        .unwrap_or_else(|| "-".into())
    };
    for o in &res {
        crate::outln!("\n{} (n = {})", o.output, o.n);
        crate::outln!(
            "  {:<36} {:<36} {:<36}",
            "input",
            "Spearman rho [interval]",
            "PRCC [interval]"
        );
        for e in &o.inputs {
            crate::outln!(
                "  {:<36} {:<36} {:<36}",
                e.input,
                c(&e.spearman),
                c(&e.prcc)
            );
        }
        for n in &o.notes {
            crate::outln!("  note: {n}");
        }
    }
    print_figure_line(a.figure.as_deref())?;
    Ok(())
}

/// The `figure:` line after the text output, when a figure was written.
fn print_figure_line(figure: Option<&std::path::Path>) -> Result<()> {
    if let Some(p) = figure {
        crate::outln!("\nfigure: {}", p.display());
    }
    Ok(())
}

/// The last part of each dotted key (the bar-chart group labels).
fn short_names<'a>(keys: impl Iterator<Item = &'a str>) -> Vec<String> {
    keys.map(|k| k.rsplit('.').next().unwrap_or(k).to_string())
        .collect()
}

fn figure(res: &[OutputSensitivity], path: &std::path::Path) -> Result<()> {
    let Some(first) = res.first() else {
        return Ok(());
    };
    let groups = short_names(first.inputs.iter().map(|e| e.input.as_str()));
    let shades = [
        RGBColor(40, 40, 40),
        RGBColor(140, 140, 140),
        RGBColor(225, 225, 225),
        RGBColor(90, 90, 90),
    ];
    let series: Vec<BarSeries> = res
        .iter()
        .enumerate()
        .map(|(i, o)| BarSeries {
            name: format!("PRCC with {}", o.output),
            values: first
                .inputs
                .iter()
                .map(|e| {
                    o.inputs
                        .iter()
                        .find(|x| x.input == e.input)
                        .and_then(|x| x.prcc)
                        .map_or((0.0, 0.0, 0.0), |c| {
                            (
                                c.coefficient.estimate,
                                c.coefficient.lower,
                                c.coefficient.upper,
                            )
                        })
                })
                .collect(),
            fill: shades[i % shades.len()],
        })
        .collect();
    plot::bars(
        path,
        "Partial rank correlation of each input with each output",
        "PRCC",
        &groups,
        &series,
    )
}

/// Bootstrap resamples of the Sobol' intervals (SALib's default is 100).
const RESAMPLES: usize = 1000;

/// `sensitivity` on a Saltelli dataset: S1 and ST per cell and output.
fn run_sobol(f: &Frame, a: &SensitivityArgs) -> Result<()> {
    if a.rows.filter.is_some() {
        return Err(InputError("--filter: a Saltelli design's rows must all be used (its layout); filter by sweep cell instead is automatic".into()).into());
    }
    let keys: Vec<String> = f
        .study
        .as_ref()
        .map(|s| {
            s.samples()
                .iter()
                .filter(|(_, d)| d.is_random())
                .map(|(k, _)| k.clone())
                .collect()
        })
        .unwrap_or_default();
    let defaults = a.outputs.is_empty();
    let outputs = outputs_of(a);
    let mut all = Vec::new();
    let mut notes = Vec::new();
    for o in &outputs {
        match sobol_by_cell(f, &keys, o, a.rows.confidence, RESAMPLES) {
            Ok(r) => all.extend(r),
            Err(e) if defaults => notes.push(format!("{o}: {e:#}")),
            Err(e) => return Err(e),
        }
    }
    if let Some(p) = &a.figure {
        sobol_figure(&all, p)?;
    }
    if a.rows.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({"sobol": all, "notes": notes}))?
        );
        return Ok(());
    }
    crate::outln!(
        "first-order (S1, Saltelli 2010) and total (ST, Jansen) Sobol' indices with {} % bootstrap intervals ({RESAMPLES} resamples); design saltelli, {} rows",
        a.rows.confidence * 100.0,
        f.rows()
    );
    let e =
        |x: &tether_stats::Estimate| format!("{:.3} [{:.3}, {:.3}]", x.estimate, x.lower, x.upper);
    for c in &all {
        crate::outln!(
            "\ncell {}, {} (N = {} base rows)",
            c.cell,
            c.output,
            c.base_rows
        );
        crate::outln!(
            "  {:<36} {:<26} {:<26}",
            "input",
            "S1 [interval]",
            "ST [interval]"
        );
        for (k, i) in &c.indices {
            crate::outln!("  {:<36} {:<26} {:<26}", k, e(&i.first_order), e(&i.total));
        }
    }
    for n in &notes {
        crate::outln!("note: {n}");
    }
    print_figure_line(a.figure.as_deref())?;
    Ok(())
}

fn sobol_figure(all: &[CellSobol], path: &std::path::Path) -> Result<()> {
    let Some(first) = all.first() else {
        return Ok(());
    };
    let groups = short_names(first.indices.iter().map(|(k, _)| k.as_str()));
    let shades = [
        RGBColor(40, 40, 40),
        RGBColor(200, 200, 200),
        RGBColor(100, 100, 100),
        RGBColor(240, 240, 240),
    ];
    let mut series = Vec::new();
    for c in all.iter().filter(|c| c.cell == first.cell) {
        for (j, name) in ["S1", "ST"].iter().enumerate() {
            series.push(BarSeries {
                name: format!("{name} of {}", c.output),
                values: c
                    .indices
                    .iter()
                    .map(|(_, i)| {
                        let e = if j == 0 { i.first_order } else { i.total };
                        (e.estimate, e.lower, e.upper)
                    })
                    .collect(),
                fill: shades[series.len() % shades.len()],
            });
        }
    }
    plot::bars(
        path,
        &format!("Sobol' indices, cell {}", first.cell),
        "index",
        &groups,
        &series,
    )
}

/// Sobol' indices of one output in one sweep cell.
#[derive(Debug, Clone, Serialize)]
pub struct CellSobol {
    /// Sweep cell.
    pub cell: u64,
    /// Output column or event.
    pub output: String,
    /// Base rows N (the cell has N·(k+2) rows).
    pub base_rows: usize,
    /// (key, indices) per random key, in sorted key order.
    pub indices: Vec<(String, SobolIndex)>,
}

/// First-order and total Sobol' indices of `output` for each sweep cell of a frame whose cells
/// hold their rows in Saltelli layout over the `keys` (random keys, sorted), with `resamples`
/// bootstrap resamples (seeded by the cell id, so reruns print the same intervals).
pub fn sobol_by_cell(
    f: &Frame,
    keys: &[String],
    output: &str,
    confidence: f64,
    resamples: usize,
) -> Result<Vec<CellSobol>> {
    let mut warn = Vec::new();
    let y = output_values(f, output, &mut warn)?;
    let mut out = Vec::new();
    for (cell, rows) in f.cells()? {
        let v: Vec<f64> = rows.iter().filter_map(|&i| y[i]).collect();
        if v.len() != rows.len() {
            return Err(InputError(format!(
                "sensitivity: `{output}` has no value in {} of the {} rows of cell {cell}; Sobol' \
                 indices need every row (use an event such as `not completed`, or a column defined for every case)",
                rows.len() - v.len(),
                rows.len()
            ))
            .into());
        }
        let idx = sobol_indices(&v, keys.len(), confidence, resamples, cell)?;
        out.push(CellSobol {
            cell,
            output: output.to_string(),
            base_rows: v.len() / (keys.len() + 2),
            indices: keys.iter().cloned().zip(idx).collect(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::dataset::Cell;
    use crate::study::design::Dist;
    use crate::study::saltelli::Saltelli;

    #[test]
    fn sobol_g_function_by_cell_matches_analytic_indices() {
        // Sobol' g-function g = Π (|4x_i − 2| + a_i)/(1 + a_i) on U(0,1)^3 with a = (0, 1, 9):
        // V_i = (1/3)/(1 + a_i)², V = Π(1 + V_i) − 1, S_i = V_i/V, S_Ti = V_i Π_{j≠i}(1 + V_j)/V
        // (Saltelli et al. 2008, §3.6).
        let a = [0.0, 1.0, 9.0];
        let vi: Vec<f64> = a
            .iter()
            .map(|ai: &f64| (1.0 / 3.0) / (1.0 + ai).powi(2))
            .collect();
        let v = vi.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
        let keys: Vec<(String, Dist)> = (0..3)
            .map(|i| (format!("x{i}"), Dist::Uniform { lo: 0.0, hi: 1.0 }))
            .collect();
        let s = Saltelli::new(4, &keys).unwrap();
        let n = 2048u64 * 5;
        let g: Vec<f64> = (0..n)
            .map(|r| {
                s.unit_row(r)
                    .iter()
                    .zip(a)
                    .map(|(x, ai)| ((4.0 * x - 2.0).abs() + ai) / (1.0 + ai))
                    .product()
            })
            .collect();
        let f = Frame::from_columns(
            vec!["cell_id".into(), "replicate".into(), "g".into()],
            vec![
                (0..n).map(|_| Cell::U(0)).collect(),
                (0..n).map(Cell::U).collect(),
                g.iter().map(|x| Cell::F(x.to_bits())).collect(),
            ],
        );
        let names: Vec<String> = keys.iter().map(|k| k.0.clone()).collect();
        let res = sobol_by_cell(&f, &names, "g", 0.95, 200).unwrap();
        assert_eq!(res.len(), 1);
        assert_eq!(res[0].base_rows, 2048);
        for (i, (_, idx)) in res[0].indices.iter().enumerate() {
            let s1 = vi[i] / v;
            let st = vi[i]
                * (0..3)
                    .filter(|&j| j != i)
                    .map(|j| 1.0 + vi[j])
                    .product::<f64>()
                / v;
            assert!(
                (idx.first_order.estimate - s1).abs() < 0.04,
                "S1[{i}] {:?} vs {s1}",
                idx.first_order
            );
            assert!(
                (idx.total.estimate - st).abs() < 0.04,
                "ST[{i}] {:?} vs {st}",
                idx.total
            );
        }
    }
}
