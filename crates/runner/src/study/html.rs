//! `tether study report DIR`: a self-contained HTML page (`DIR/report/index.html`, its PNG
//! figures beside it, inline CSS, no script, nothing fetched from the network) that answers
//! "what did this study find, and does it have enough cases?":
//!
//! - the provenance block (engine, revision, spec hash, seed, design, cases, times);
//! - outcome probabilities over all cases with Wilson intervals (`outcomes.png`);
//! - histogram and ECDF of each headline output split by outcome (`dist_<column>.png`);
//! - the running estimate of P(not completed) (Wilson band) and of the mean total impulse
//!   (Student t band) against the number of cases (`running.png`);
//! - Spearman rank correlations of every sampled input with every output (table, Fisher-z
//!   intervals) and scatters of the four strongest pairs (`scatter.png`);
//! - the summary table (every estimator with method and population);
//! - when `DIR/compare.json` exists (the history layout writes it), the verdict against the
//!   previous run and that run's distributions under this run's (`versus.png`).
//!
//! The page is written to a temporary folder and renamed into place, so a reader never sees a
//! half-written report.

use super::compare::Comparison;
use super::figures::{self, Bar, Running, Scatter, Series, Versus};
use super::frame::{Frame, COMPLETED, HEADLINE_OUTPUTS};
use super::summarize::{self, GroupSummary, CONFIDENCE};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Name of the comparison file a history run leaves in its directory.
pub const COMPARE_FILE: &str = "compare.json";

/// `tether study report` arguments.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Dataset directory.
    pub dir: PathBuf,
    /// Output folder; default DIR/report.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write a small PNG of the first headline output's distribution (README thumbnail).
    #[arg(long, value_name = "FILE.png")]
    pub thumbnail: Option<PathBuf>,
}

/// Axis label and scale of a column from its unit suffix (times in hours).
pub fn axis(column: &str) -> (String, f64) {
    const UNITS: &[(&str, &str, f64)] = &[
        ("_m3_per_s2", "m³/s²", 1.0),
        ("_m_per_s", "m/s", 1.0),
        ("_rad_per_s", "rad/s", 1.0),
        ("_kg_per_m", "kg/m", 1.0),
        ("_kg_m2", "kg·m²", 1.0),
        ("_per_s", "1/s", 1.0),
        ("_n_s", "N·s", 1.0),
        ("_pa_s", "Pa·s", 1.0),
        ("_pa", "Pa", 1.0),
        ("_rad", "rad", 1.0),
        ("_n", "N", 1.0),
        ("_m", "m", 1.0),
        ("_s", "h", 1.0 / 3600.0),
    ];
    let name = column.replace("__", ".");
    for (suffix, unit, scale) in UNITS {
        if let Some(stem) = name.strip_suffix(suffix) {
            return (format!("{} [{unit}]", stem.replace('_', " ")), *scale);
        }
    }
    (format!("{} [-]", name.replace('_', " ")), 1.0)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Values of `column` per outcome (outcomes without values left out), in plotted units.
fn split_by_outcome(t: &Frame, column: &str, outcomes: &[String], scale: f64) -> Vec<Series> {
    let o = t.outcome_of_rows();
    let col = t.reals(column);
    outcomes
        .iter()
        .enumerate()
        .map(|(i, name)| Series {
            label: name.clone(),
            colour: i,
            values: o
                .iter()
                .zip(&col)
                .filter(|(x, _)| *x == name)
                .filter_map(|(_, v)| v.map(|v| v * scale))
                .collect(),
        })
        .filter(|s| !s.values.is_empty())
        .collect()
}

/// An image tag with its size (the browser test checks every image decodes).
fn img(file: &str, size: (u32, u32), alt: &str) -> String {
    format!(
        "<img src=\"{file}\" width=\"{}\" height=\"{}\" alt=\"{}\">\n",
        size.0,
        size.1,
        esc(alt)
    )
}

const DIST_SIZE: (u32, u32) = (1100, 420);
const THUMB_SIZE: (u32, u32) = (640, 280);

/// Outcome bars and the distribution figures; returns their HTML.
fn outcome_figures(t: &Frame, g: &GroupSummary, out: &Path, outcomes: &[String]) -> Result<String> {
    let bars: Vec<Bar> = outcomes
        .iter()
        .filter_map(|o| g.probabilities.get(o).map(|p| (o, p)))
        .map(|(o, p)| Bar {
            label: o.clone(),
            count: p.count,
            estimate: p.estimate.estimate,
            lower: p.estimate.lower,
            upper: p.estimate.upper,
        })
        .collect();
    let size = (900, 420);
    let title = format!(
        "Outcomes of {} cases, {:.0} % Wilson intervals",
        g.cases,
        100.0 * CONFIDENCE
    );
    figures::outcome_bars(&out.join("outcomes.png"), size, &title, &bars)?;
    let mut html = format!("<h2>Outcomes</h2>\n{}", img("outcomes.png", size, &title));
    for column in HEADLINE_OUTPUTS
        .iter()
        .filter(|c| t.outputs().iter().any(|o| o == *c))
    {
        let (label, scale) = axis(column);
        let series = split_by_outcome(t, column, outcomes, scale);
        let file = format!("dist_{column}.png");
        let title = format!("{label}: histogram and ECDF by outcome");
        figures::distribution(&out.join(&file), DIST_SIZE, &title, &label, &series)?;
        write!(
            html,
            "<h2>{}</h2>\n{}",
            esc(&label),
            img(&file, DIST_SIZE, &title)
        )?;
    }
    Ok(html)
}

/// The convergence figure: running P(not completed) and running mean impulse.
fn running_figure(t: &Frame, out: &Path) -> Result<String> {
    let not_completed: Vec<bool> = t.outcome_of_rows().iter().map(|o| o != COMPLETED).collect();
    let p = tether_stats::running::running_proportion(&not_completed, CONFIDENCE)?;
    let impulse: Vec<f64> = t
        .output("total_impulse_n_s")
        .into_iter()
        .flatten()
        .collect();
    let m = tether_stats::running::running_mean(&impulse, CONFIDENCE).ok();
    let mut panels = vec![Running {
        y_label: "P(not completed) [-]".into(),
        estimate: &p,
        scale: 1.0,
    }];
    if let Some(m) = m.as_ref().filter(|m| !m.points.is_empty()) {
        panels.push(Running {
            y_label: "mean total impulse [N·s]".into(),
            estimate: m,
            scale: 1.0,
        });
    }
    let size = (900, 300 * panels.len() as u32 + 40);
    let title = "Running estimates against the number of cases";
    figures::running(&out.join("running.png"), size, title, &panels)?;
    let last = |r: &tether_stats::running::RunningEstimate| {
        r.points
            .last()
            .map(|q| (q.upper - q.lower) / 2.0)
            .unwrap_or(f64::NAN)
    };
    Ok(format!(
        "<h2>Enough cases?</h2>\n<p>Half-width of the {:.0} % interval after all cases: P(not completed) ± {:.4} (Wilson){}. Bands narrow as 1/√n: four times the cases halve them.</p>\n{}",
        100.0 * CONFIDENCE,
        last(&p),
        m.as_ref().map(|m| format!(", mean total impulse ± {:.3} N·s (Student t)", last(m))).unwrap_or_default(),
        img("running.png", size, title)
    ))
}

/// One Spearman correlation of an input with an output.
struct Pair {
    input: String,
    output: String,
    rho: tether_stats::sensitivity::Correlation,
}

/// Spearman ρ of every sampled input with every output, over the cases where both exist.
fn correlations(t: &Frame) -> Vec<Pair> {
    let mut out = Vec::new();
    for input in t.sampled_inputs() {
        let x = t.reals(&input);
        for output in t.outputs() {
            let y = t.reals(&output);
            let (xs, ys): (Vec<f64>, Vec<f64>) = x
                .iter()
                .zip(&y)
                .filter_map(|(a, b)| Some(((*a)?, (*b)?)))
                .unzip();
            if let Ok(rho) = tether_stats::sensitivity::spearman(&xs, &ys, CONFIDENCE) {
                out.push(Pair {
                    input: input.clone(),
                    output: output.clone(),
                    rho,
                });
            }
        }
    }
    out
}

/// The rank-correlation table and the scatters of the strongest pairs.
fn sensitivity_section(t: &Frame, out: &Path, outcomes: &[String]) -> Result<String> {
    let pairs = correlations(t);
    if pairs.is_empty() {
        return Ok(
            "<h2>Inputs and outputs</h2>\n<p>No sampled input varies: no rank correlations.</p>\n"
                .into(),
        );
    }
    let inputs = t.sampled_inputs();
    let outputs: Vec<String> = t
        .outputs()
        .into_iter()
        .filter(|o| pairs.iter().any(|p| &p.output == o))
        .collect();
    let mut html = format!(
        "<h2>Inputs and outputs</h2>\n<p>Spearman rank correlation ρ of each sampled input with each output over the cases where both exist ({:.0} % Fisher-z interval, Bonett–Wright standard error, in the cell's tooltip); darker cells are stronger.</p>\n<div class=\"wide\"><table class=\"rho\"><tr><th>input \\ output</th>",
        100.0 * CONFIDENCE
    );
    for o in &outputs {
        write!(html, "<th>{}</th>", esc(o))?;
    }
    html += "</tr>\n";
    for i in &inputs {
        write!(html, "<tr><th>{}</th>", esc(i))?;
        for o in &outputs {
            match pairs.iter().find(|p| &p.input == i && &p.output == o) {
                Some(p) => {
                    let c = p.rho.coefficient;
                    let shade = 255 - (c.estimate.abs().min(1.0) * 150.0) as u8;
                    write!(html, "<td style=\"background:rgb({shade},{shade},{shade})\" title=\"n {} [{:.3}, {:.3}] p {:.2e}\">{:+.2}</td>", c.n, c.lower, c.upper, p.rho.p_value, c.estimate)?;
                }
                None => html += "<td>-</td>",
            }
        }
        html += "</tr>\n";
    }
    html += "</table></div>\n";
    let mut strongest: Vec<&Pair> = pairs.iter().collect();
    strongest.sort_by(|a, b| {
        b.rho
            .coefficient
            .estimate
            .abs()
            .total_cmp(&a.rho.coefficient.estimate.abs())
    });
    let o = t.outcome_of_rows();
    let idx = |name: &str| outcomes.iter().position(|x| x == name).unwrap_or(0);
    let panels: Vec<Scatter> = distinct_pairs(&strongest, 4)
        .iter()
        .map(|p| {
            let ((xl, xs), (yl, ys)) = (axis(&p.input), axis(&p.output));
            let (x, y) = (t.reals(&p.input), t.reals(&p.output));
            let points = (0..t.rows())
                .filter_map(|r| Some((x[r]? * xs, y[r]? * ys, idx(&o[r]))))
                .collect();
            Scatter {
                x_label: xl,
                y_label: yl,
                title: format!("Spearman ρ = {:+.3}", p.rho.coefficient.estimate),
                points,
            }
        })
        .collect();
    let legend: Vec<(String, usize)> = outcomes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), i))
        .collect();
    let size = (1100, 380 * panels.len().div_ceil(2) as u32 + 40);
    let title = "The strongest input-output pairs (points by outcome)";
    figures::scatters(&out.join("scatter.png"), size, title, &panels, &legend)?;
    html += &img("scatter.png", size, title);
    Ok(html)
}

/// Up to `k` of the pairs (sorted strongest first), each with an input and an output not shown
/// yet — so four panels show four relations, not one input against four similar outputs —
/// filled up with the next strongest when there are fewer such pairs.
fn distinct_pairs<'a>(sorted: &[&'a Pair], k: usize) -> Vec<&'a Pair> {
    let mut picked: Vec<&Pair> = Vec::new();
    for p in sorted {
        if picked.len() < k
            && !picked
                .iter()
                .any(|q| q.input == p.input || q.output == p.output)
        {
            picked.push(p);
        }
    }
    for p in sorted {
        if picked.len() < k && !picked.iter().any(|q| std::ptr::eq(*q, *p)) {
            picked.push(p);
        }
    }
    picked
}

fn provenance_block(t: &Frame) -> String {
    let p = &t.provenance;
    let rows = [
        ("dataset", p.dataset.clone()),
        ("study", p.study.clone()),
        ("engine", p.engine.join(" | ")),
        ("git revision", p.git_revision.join(" | ")),
        ("spec sha256", p.spec_sha256.clone()),
        ("seed", p.seed.clone()),
        ("design", p.design.clone()),
        (
            "cases",
            format!(
                "{} on disk{}",
                p.cases_on_disk,
                p.cases_total
                    .map(|n| format!(" of {n}"))
                    .unwrap_or_default()
            ),
        ),
        ("status", p.status.join(", ")),
        ("started (UTC)", p.started_utc.clone().unwrap_or_default()),
        ("finished (UTC)", p.finished_utc.clone().unwrap_or_default()),
    ];
    let mut s = String::from("<h2>Provenance</h2>\n<table class=\"prov\">\n");
    for (k, v) in rows {
        let _ = writeln!(s, "<tr><th>{k}</th><td><code>{}</code></td></tr>", esc(&v));
    }
    s + "</table>\n"
}

/// The comparison section, when the run directory holds a comparison with the previous run.
fn comparison_section(t: &Frame, out: &Path) -> Result<String> {
    let path = t.dir.join(COMPARE_FILE);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(String::new());
    };
    let c: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a comparison", path.display()))?;
    let regressions: Vec<String> = c["regressions"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|r| r.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let baseline_dir = c["baseline"]["dataset"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    let identical = c["rows"]["bit_identical"].as_bool() == Some(true);
    let mut html = format!(
        "<h2>Against the previous run</h2>\n<p>Baseline <code>{}</code>: ",
        esc(&baseline_dir)
    );
    html += &if identical {
        "same spec and seed, rows bit-identical.".to_string()
    } else if regressions.is_empty() {
        "no regression.".to_string()
    } else {
        format!(
            "<b>REGRESSION</b></p>\n<ul>{}</ul>\n<p>",
            regressions
                .iter()
                .map(|r| format!("<li>{}</li>", esc(r)))
                .collect::<String>()
        )
    };
    html += "</p>\n";
    let Ok(base) = Frame::load(Path::new(&baseline_dir)) else {
        return Ok(
            html + "<p>(The baseline dataset is no longer readable: no distribution figure.)</p>\n"
        );
    };
    let rows: Vec<Versus> = HEADLINE_OUTPUTS
        .iter()
        .filter(|c| t.outputs().iter().any(|o| o == *c) && base.outputs().iter().any(|o| o == *c))
        .map(|c| {
            let (label, scale) = axis(c);
            let vals = |t: &Frame| {
                t.reals(c)
                    .into_iter()
                    .flatten()
                    .map(|v| v * scale)
                    .collect()
            };
            Versus {
                x_label: label,
                baseline: Series {
                    label: "previous run".into(),
                    colour: 4,
                    values: vals(&base),
                },
                candidate: Series {
                    label: "this run".into(),
                    colour: 0,
                    values: vals(t),
                },
            }
        })
        .collect();
    if !rows.is_empty() {
        let size = (1100, 360 * rows.len() as u32 + 40);
        let title = "Previous run (light, dashed) under this run (black)";
        figures::versus(&out.join("versus.png"), size, title, &rows)?;
        html += &img("versus.png", size, title);
    }
    Ok(html)
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1140px;margin:1em auto;color:#111;padding:0 1em}\
img{display:block;max-width:100%;height:auto;margin:0.5em 0;border:1px solid #ddd}\
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}\
table.rho td{text-align:right}.wide{overflow-x:auto}code{font-size:0.95em}";

/// Writes the report of `dir` into `out` (replacing it); returns the page's path.
pub fn write_report(dir: &Path, out: &Path, thumbnail: Option<&Path>) -> Result<PathBuf> {
    figures::register_font()?;
    let t = Frame::load(dir)?;
    let tmp = out.with_file_name(format!(
        ".{}.tmp",
        out.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default()
    ));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)
            .with_context(|| format!("{}: cannot remove", tmp.display()))?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
    let outcomes = t.outcomes();
    let g = summarize::headline_summary(&t)?;
    let name = esc(&t.provenance.study);
    let mut html = format!("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>tether study report: {name}</title><style>{STYLE}</style></head><body>\n<h1>Study <code>{name}</code>: {} cases</h1>\n", t.rows());
    if let Some(s) = &t.study {
        if !s.description().is_empty() {
            writeln!(html, "<p>{}</p>", esc(s.description()))?;
        }
    }
    html += &comparison_section(&t, &tmp)?;
    html += &outcome_figures(&t, &g, &tmp, &outcomes)?;
    html += &running_figure(&t, &tmp)?;
    html += &sensitivity_section(&t, &tmp, &outcomes)?;
    html += "<h2>Summary</h2>\n<p>Probabilities over all cases (failed counted as an outcome, Wilson intervals); means with Student t intervals (run <code>tether study summarize DIR --bca</code> for BCa bootstrap intervals, better for skewed outputs); quantiles with exact order-statistic intervals (\"not attainable\" when the sample is too small for the level).</p>\n";
    if let Some(note) = summarize::design_note(&t)? {
        writeln!(html, "<p class=\"note\">Design: {}.</p>", esc(&note))?;
    }
    html += &summarize::to_html(std::slice::from_ref(&g));
    html += &provenance_block(&t);
    html += "</body></html>\n";
    std::fs::write(tmp.join("index.html"), html)
        .with_context(|| format!("{}: cannot write", tmp.display()))?;
    if out.exists() {
        std::fs::remove_dir_all(out)
            .with_context(|| format!("{}: cannot replace", out.display()))?;
    }
    std::fs::rename(&tmp, out)
        .with_context(|| format!("{}: cannot rename into place", out.display()))?;
    if let Some(path) = thumbnail {
        write_thumbnail(&t, &outcomes, path)?;
    }
    Ok(out.join("index.html"))
}

/// A small distribution figure of the first headline output (the README's thumbnail).
fn write_thumbnail(t: &Frame, outcomes: &[String], path: &Path) -> Result<()> {
    let Some(column) = HEADLINE_OUTPUTS
        .iter()
        .rev()
        .find(|c| t.outputs().iter().any(|o| o == *c))
    else {
        return Ok(());
    };
    let (label, scale) = axis(column);
    let series = split_by_outcome(t, column, outcomes, scale);
    let title = format!("{} cases: {label} by outcome", t.rows());
    figures::distribution(path, THUMB_SIZE, &title, &label, &series)
}

/// After `tether study run`: writes DIR/report and prints where it is.
pub fn write_and_announce(dir: &Path) -> Result<()> {
    let page = write_report(dir, &dir.join("report"), None)?;
    crate::outln!("  report: {}", page.display());
    Ok(())
}

/// `tether study report DIR [--out OUT] [--thumbnail FILE]`.
pub fn run(a: &ReportArgs) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report"));
    let page = write_report(&a.dir, &out, a.thumbnail.as_deref())?;
    crate::outln!("{}", page.display());
    Ok(())
}

/// A comparison as the JSON file the report reads.
pub fn comparison_json(c: &Comparison) -> Result<String> {
    Ok(serde_json::to_string_pretty(c)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_carry_units_from_the_suffix() {
        assert_eq!(
            axis("total_impulse_n_s"),
            ("total impulse [N·s]".into(), 1.0)
        );
        assert_eq!(axis("retrieval_time_s").0, "retrieval time [h]");
        assert_eq!(axis("initial__alpha_rad").0, "initial.alpha [rad]");
        assert_eq!(
            axis("control__retrieval_rate_per_s").0,
            "control.retrieval rate [1/s]"
        );
        assert_eq!(axis("tether__damping_pa_s").0, "tether.damping [Pa·s]");
        assert_eq!(
            axis("environment__density_scale").0,
            "environment.density scale [-]"
        );
    }
}
