//! Work-precision table of the integration methods on the three paper presets (docs/model.md
//! §7): for each method and tolerance (atol = rtol/100, the default ratio) the accepted steps,
//! the RHS evaluations of the whole run (stages, event functions, outputs), the best wall time
//! of three runs, and the relative errors in the end-event time (retrieval or slack) and the
//! total impulse against DOP853 at rtol 1e-12, atol 1e-14. A last table gives, per preset, the
//! cheapest setting of each method reaching 1e-4 in both, against dopri5 at rtol 1e-6 (the
//! default before exprk43 and the baseline of the performance targets).
//!
//! With `--figure PATH` it also draws the work-precision figure (PNG): per preset, the larger
//! of the two errors against the RHS evaluations, one line per method over its tolerances,
//! the 1e-4 target dashed and the default setting (the presets' own solver) circled.
//!
//! `cargo run --release -p tether-runner --example work_precision [-- --methods dopri5,adams]
//! [--figure docs/figures/work-precision.png]`
use std::path::PathBuf;
use std::time::Instant;
use tether_core::ode::Method;
use tether_core::{simulate, Params, Preset, RunOptions, Summary};
use tether_runner::study::plot::{log_log, Glyph, LogLog, LogPanel, LogSeries};

const PRESETS: [&str; 3] = ["paper-thrust", "paper-tension-only", "paper-fast"];
const RTOLS: [f64; 6] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8];
const TARGET: f64 = 1e-4;

struct Row {
    method: Method,
    rtol: f64,
    summary: Summary,
    wall_ms: f64,
    err_time: f64,
    err_impulse: f64,
}

fn run(preset: &str, method: Method, rtol: f64, atol: f64, reps: usize) -> (Summary, f64) {
    let mut p: Params = (Preset::by_name(preset).expect("preset").build)();
    p.solver.method = method;
    p.solver.rtol = rtol;
    p.solver.atol = atol;
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let (s, _) = simulate(&p, &RunOptions::default()).expect("valid parameters");
        best = best.min(t0.elapsed().as_secs_f64());
        out = Some(s);
    }
    (out.expect("reps >= 1"), 1e3 * best)
}

fn end_time(s: &Summary) -> f64 {
    s.retrieval_time_s.or(s.slack_time_s).unwrap_or(f64::NAN)
}

fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        (a - b).abs()
    } else {
        ((a - b) / b).abs()
    }
}

const NAMES: [(Method, &str); 5] = [
    (Method::Dopri5, "dopri5"),
    (Method::Dop853, "dop853"),
    (Method::Ark436, "ark436"),
    (Method::ExpRk43, "exprk43"),
    (Method::Adams, "adams"),
];

fn name(m: Method) -> &'static str {
    NAMES.iter().find(|(k, _)| *k == m).map_or("?", |(_, n)| n)
}

/// The value after `flag` on the command line, if given.
fn arg(flag: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1).cloned())
}

fn methods_from_args() -> Vec<Method> {
    let list = arg("--methods").unwrap_or_else(|| "dopri5,dop853,ark436,exprk43,adams".into());
    list.split(',')
        .map(|m| {
            NAMES
                .iter()
                .find(|(_, n)| *n == m)
                .map(|(k, _)| *k)
                .unwrap_or_else(|| panic!("unknown method {m}"))
        })
        .collect()
}

fn preset_rows(preset: &str, methods: &[Method]) -> Vec<Row> {
    let (reference, _) = run(preset, Method::Dop853, 1e-12, 1e-14, 1);
    println!(
        "\n#### {preset}: reference dop853 rtol 1e-12: {} at {:.6} s, impulse {:.4} N s\n",
        reference.outcome.as_str(),
        end_time(&reference),
        reference.total_impulse_n_s
    );
    println!("| method | rtol | outcome | steps | RHS evals | wall ms (best of 3) | rel. err time | rel. err impulse |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for &method in methods {
        for &rtol in &RTOLS {
            if method == Method::Ark436 && rtol < 1e-6 {
                continue; // 0.5–1.5 million evaluations: known to lose (see the text).
            }
            let (s, wall_ms) = run(preset, method, rtol, rtol / 100.0, 3);
            let row = Row {
                method,
                rtol,
                err_time: rel(end_time(&s), end_time(&reference)),
                err_impulse: rel(s.total_impulse_n_s, reference.total_impulse_n_s),
                summary: s,
                wall_ms,
            };
            println!(
                "| {} | {:.0e} | {} | {} | {} | {:.1} | {:.1e} | {:.1e} |",
                name(method),
                rtol,
                row.summary.outcome.as_str(),
                row.summary.steps,
                row.summary.rhs_evals,
                row.wall_ms,
                row.err_time,
                row.err_impulse
            );
            rows.push(row);
        }
    }
    rows
}

/// How each method is drawn: glyph and ink (the default's method darkest).
fn style(m: Method) -> (Glyph, plotters::style::RGBColor) {
    use plotters::style::RGBColor;
    match m {
        Method::Dopri5 => (Glyph::Circle, RGBColor(110, 110, 110)),
        Method::Dop853 => (Glyph::Square, RGBColor(150, 150, 150)),
        Method::Ark436 => (Glyph::Triangle, RGBColor(170, 170, 170)),
        Method::ExpRk43 => (Glyph::Diamond, RGBColor(0, 0, 0)),
        Method::Adams => (Glyph::Cross, RGBColor(90, 90, 90)),
    }
}

/// One panel of the figure: each method's (RHS evaluations, larger error) over its
/// tolerances, and the default setting circled.
fn panel(preset: &str, rows: &[Row], methods: &[Method]) -> LogPanel {
    let worst = |r: &Row| r.err_time.max(r.err_impulse);
    let series = methods
        .iter()
        .map(|&m| {
            let (glyph, ink) = style(m);
            LogSeries {
                name: name(m).to_string(),
                points: rows
                    .iter()
                    .filter(|r| r.method == m)
                    .map(|r| (r.summary.rhs_evals as f64, worst(r)))
                    .collect(),
                glyph,
                ink,
            }
        })
        .collect();
    // The default (the presets' own solver) and the former default, as the table runs them
    // (atol = rtol/100, which is the defaults' ratio to rounding).
    let default = (Preset::by_name(preset).expect("preset").build)().solver;
    let marked = [
        (default.method, default.rtol, default.atol, "default"),
        (Method::Dopri5, 1e-6, 1e-8, "before"),
    ];
    let highlights = marked
        .iter()
        .filter_map(|&(m, rtol, atol, what)| {
            let r = rows.iter().find(|r| {
                r.method == m && r.rtol == rtol && (r.rtol / 100.0 - atol).abs() <= 1e-9 * atol
            })?;
            let label = format!("{what}: {} {:.0e}", name(m), rtol);
            Some(((r.summary.rhs_evals as f64, worst(r)), label))
        })
        .collect();
    LogPanel {
        title: preset.to_string(),
        series,
        highlights,
    }
}

fn main() {
    let methods = methods_from_args();
    let figure = arg("--figure").map(PathBuf::from);
    let mut best_lines = Vec::new();
    let mut panels = Vec::new();
    for preset in PRESETS {
        let rows = preset_rows(preset, &methods);
        panels.push(panel(preset, &rows, &methods));
        let (baseline, baseline_ms) = run(preset, Method::Dopri5, 1e-6, 1e-8, 3);
        for &m in &methods {
            let best = rows
                .iter()
                .filter(|r| r.method == m && r.err_time <= TARGET && r.err_impulse <= TARGET)
                .min_by_key(|r| r.summary.rhs_evals);
            if let Some(r) = best {
                best_lines.push(format!(
                    "| {preset} | {} | {:.0e} | {} | {:.1} | {:.1e} | {:.1e} | {:.2} | {:.2} |",
                    name(m),
                    r.rtol,
                    r.summary.rhs_evals,
                    r.wall_ms,
                    r.err_time,
                    r.err_impulse,
                    baseline.rhs_evals as f64 / r.summary.rhs_evals as f64,
                    baseline_ms / r.wall_ms
                ));
            }
        }
    }
    println!("\n#### Cheapest setting reaching {TARGET:.0e} in time and impulse\n");
    println!("| preset | method | rtol | RHS evals | wall ms | err time | err impulse | RHS ratio vs dopri5 1e-6 | wall ratio vs dopri5 1e-6 |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for l in best_lines {
        println!("{l}");
    }
    if let Some(path) = figure {
        let fig = LogLog {
            title: "Work-precision on the paper presets (nu = 2, atol = rtol/100)",
            x_label: "RHS evaluations per retrieval",
            y_label: "larger rel. error, end time or impulse",
            panels,
            reference: Some((TARGET, format!("target {TARGET:.0e}"))),
        };
        if let Err(e) = log_log(&path, &fig) {
            eprintln!("work_precision: {}: {e:#}", path.display());
            std::process::exit(1);
        }
    }
}
