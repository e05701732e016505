//! `tether study check SPEC`: the spec in plain words — the question, the design and whether it
//! can be extended, the case count, each sweep axis and distribution — plus what the count will
//! buy before anything runs: an estimated run time on this machine from a short calibration run
//! of a few cases (`--pilot N`, spread over the design), and the half-widths of the intervals on
//! P(not completed) and on the mean total impulse that the replicates per cell will give (from
//! the pilot, and for P also the bound if no case fails and the worst case p = 0.5).
//! Warnings: a Sobol' replicate count that is not a power of two.

use super::design::{Design, Dist, Tail, Z_SCAN};
use super::rank::sig;
use super::spec::Study;
use anyhow::Result;
use std::fmt::Write as _;
use std::time::Instant;
use tether_core::RunOptions;
use tether_stats::planning::{mean_half_width, proportion_half_width};
use tether_stats::proportions::{upper_bound, zero_event_n, BoundMethod};

/// A number in its shortest round-trip form, in exponent form when very large or small.
fn num(x: f64) -> String {
    if x != 0.0 && !(1e-3..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A distribution in words.
pub fn describe(d: &Dist) -> String {
    match d {
        Dist::Fixed(v) => format!("fixed at {v}"),
        Dist::Uniform { lo, hi } => format!("uniform on [{}, {})", num(*lo), num(*hi)),
        Dist::Normal { mean, std, tail } => format!(
            "normal with mean {} and standard deviation {}{}",
            num(*mean),
            num(*std),
            tail_words(tail, |z| mean + std * z, "-inf")
        ),
        Dist::TruncatedNormal { mean, std, lo, hi } => format!(
            "normal with mean {} and standard deviation {}, truncated to [{}, {}]",
            num(*mean),
            num(*std),
            num(*lo),
            num(*hi)
        ),
        Dist::LogNormal { mu, sigma, tail } => format!(
            "lognormal: log-mean {mu}, log-standard deviation {sigma} (median {}){}",
            sig(mu.exp()),
            tail_words(tail, |z| (mu + sigma * z).exp(), "0")
        ),
        Dist::Choice { values, weights } => {
            let v: Vec<String> = values.iter().map(|x| x.to_string()).collect();
            let w: Vec<String> = weights.iter().map(|x| x.to_string()).collect();
            format!("one of [{}] with weights [{}]", v.join(", "), w.join(", "))
        }
    }
}

/// What an unbounded distribution does at the parameter's range, in words (`x(z)` maps a
/// standardised value to the parameter's; `bottom` is the distribution's own lower end).
fn tail_words(tail: &Tail, x: impl Fn(f64) -> f64, bottom: &str) -> String {
    let end = |z: f64, open: &str| match z.abs() >= Z_SCAN {
        true => open.to_string(),
        false => sig(x(z)),
    };
    match tail {
        Tail::Inside => String::new(),
        Tail::Fail { outside } => format!(
            "; on_invalid = \"fail\": {} of the draws ({} %) fall outside the parameter's valid range and run as failed cases",
            sig(*outside),
            sig(100.0 * outside)
        ),
        Tail::Truncate { lo_z, hi_z } => format!(
            "; truncated to the parameter's valid range [{}, {}] (sampled exactly, so no case fails for its range)",
            end(*lo_z, bottom),
            end(*hi_z, "inf")
        ),
    }
}

/// What the design is, whether it can be extended and what its intervals mean, in words.
fn design_words(s: &Study) -> String {
    match s.design() {
        Design::MonteCarlo => "independent draws; extendable: any prefix (more replicates keep rows 0..R unchanged); binomial and t intervals apply as printed".into(),
        Design::LatinHypercube => "one draw per equal-probability stratum; not extendable: changing the replicate count moves every stratum, so a resized LHS is a new study; the printed intervals treat rows as independent draws and are conservative (an LHS mean is at least as precise as a Monte Carlo mean of the same count)".into(),
        Design::Sobol if s.scramblings() > 1 => format!("{} independent Owen scramblings of one Sobol' point set, interleaved (replicate r is point r div {k} of scrambling r mod {k}); extendable by power-of-two prefixes ({k}·2^m replicates); error estimates from the spread of the {k} scrambling means (randomised QMC, Student t with {} degrees of freedom)", s.scramblings(), s.scramblings() - 1, k = s.scramblings()),
        Design::Sobol => "Owen-scrambled Sobol' points; extendable by power-of-two prefixes (balance holds at powers of two); binomial intervals over the points are not randomised-QMC error estimates: give `scramblings = K` for those".into(),
        Design::Saltelli => "Saltelli rows for Sobol' indices: N base points of a scrambled 2k-dimensional Sobol' sequence, k + 2 rows each (tether study sensitivity); not a probability sample of the inputs for P(...)".into(),
        Design::Table => "one case per row of the user's table of input values (copied into study.toml with the file's SHA-256); not extendable: the rows are the design; intervals treat the rows as independent draws, which holds only if the table was drawn that way".into(),
    }
}

/// The design's warnings.
pub fn warnings(s: &Study) -> Vec<String> {
    let mut w = Vec::new();
    let k = u64::from(s.scramblings());
    let per = s.replicates() / k;
    if s.design() == Design::Sobol && !per.is_power_of_two() {
        w.push(format!(
            "Sobol' design with {} replicates{}, not a power of two: the points are balanced only at 2^m (use {} or {})",
            s.replicates(),
            if k > 1 { format!(" ({per} per scrambling)") } else { String::new() },
            k * (per.next_power_of_two() / 2),
            k * per.next_power_of_two()
        ));
    }
    w
}

/// Pilot results: seconds per case and the pilot's outcomes and impulses.
struct Pilot {
    seconds_per_case: f64,
    not_completed: u64,
    cases: u64,
    impulse_sd_n_s: Option<f64>,
}

/// Runs `n` cases spread evenly over the study, one at a time, and times them.
fn pilot(s: &Study, n: u64) -> Option<Pilot> {
    if n == 0 {
        return None;
    }
    let total = s.total();
    let n = n.min(total);
    let opts = RunOptions {
        sample_interval_s: None,
        wall_limit_s: s.wall_limit_s(),
        cancel: None,
    };
    let start = Instant::now();
    let (mut bad, mut imp) = (0u64, Vec::new());
    for i in 0..n {
        let id = i * total / n;
        let summary = s
            .case(id)
            .params
            .ok()
            .and_then(|p| tether_core::simulate(&p, &opts).ok());
        match summary {
            Some((sm, _)) => {
                bad += u64::from(sm.outcome.as_str() != "completed");
                if sm.total_impulse_n_s.is_finite() {
                    imp.push(sm.total_impulse_n_s);
                }
            }
            None => bad += 1,
        }
    }
    let sd = (imp.len() >= 2).then(|| tether_stats::means::mean_variance(&imp).1.sqrt());
    Some(Pilot {
        seconds_per_case: start.elapsed().as_secs_f64() / n as f64,
        not_completed: bad,
        cases: n,
        impulse_sd_n_s: sd,
    })
}

fn precision(s: &Study, p: Option<&Pilot>, out: &mut String) -> Result<()> {
    let r = s.replicates();
    let wl = BoundMethod::Wilson;
    let _ = writeln!(out, "  precision per cell of {r} replicates (95 %):");
    let zero = upper_bound(0, r, 0.95, wl)?.upper;
    let _ = writeln!(
        out,
        "    P(not completed): if no case fails, the one-sided upper bound is {}; showing P <= 1 % needs {} failure-free replicates, P <= 5 % needs {}",
        sig(zero),
        zero_event_n(0.01, 0.95, wl)?,
        zero_event_n(0.05, 0.95, wl)?
    );
    let _ = writeln!(
        out,
        "    P(not completed): half-width at most {} (at p = 0.5)",
        sig(proportion_half_width(0.5, r, 0.95)?)
    );
    if let Some(p) = p {
        let ph = p.not_completed as f64 / p.cases as f64;
        let _ = writeln!(
            out,
            "    P(not completed): pilot {} of {} -> half-width about {} at p = {}",
            p.not_completed,
            p.cases,
            sig(proportion_half_width(ph, r, 0.95)?),
            sig(ph)
        );
        match (p.impulse_sd_n_s, r >= 2) {
            (Some(sd), true) => {
                let _ = writeln!(
                    out,
                    "    mean total impulse: pilot standard deviation {} N·s -> half-width about {} N·s (Student t; paired differences between cells are usually much tighter)",
                    sig(sd),
                    sig(mean_half_width(sd, r, 0.95)?)
                );
            }
            _ => {
                let _ = writeln!(
                    out,
                    "    mean total impulse: too few pilot values or replicates for an estimate"
                );
            }
        }
    }
    Ok(())
}

/// A stopping rule in words: its targets, where it is consulted and the most it runs.
fn stop_words(s: &Study, rule: &super::stop::StopRule) -> String {
    let targets: Vec<String> = rule
        .targets
        .iter()
        .map(|t| format!("{} half-width <= {}", t.text, num(t.half_width)))
        .collect();
    let when = match s.design() {
        Design::Sobol => "at part boundaries whose case count is a power of two".to_string(),
        _ => format!("after every part ({} cases)", s.cases_per_part()),
    };
    format!(
        "stop: once {} at {} % confidence, checked {when}; at most the {} planned cases",
        targets.join(" and "),
        num((100.0 * rule.confidence * 1e6).round() / 1e6),
        s.total()
    )
}

/// The whole `check` report.
pub fn report(s: &Study, origin: &str, pilot_cases: u64) -> Result<String> {
    let mut o = String::new();
    let _ = writeln!(o, "{origin}: study `{}` is valid", s.name());
    if !s.description().is_empty() {
        let _ = writeln!(
            o,
            "  question: {}",
            s.description()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let _ = writeln!(o, "  design: {}, seed {}", s.design().as_str(), s.seed());
    let _ = writeln!(o, "    {}", design_words(s));
    let _ = writeln!(
        o,
        "  cases: {} = {} cell(s) x {} replicate(s), in {} part(s) of {}",
        s.total(),
        s.cells(),
        s.replicates(),
        s.parts(),
        s.cases_per_part()
    );
    for (k, v) in s.axes() {
        let vals: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(o, "  swept  {k}: {}", vals.join(", "));
    }
    for (k, d) in s.samples() {
        let _ = writeln!(o, "  sample {k}: {}", describe(d));
    }
    if let Some(t) = s.table() {
        let _ = writeln!(
            o,
            "  table  {} rows of {} from {} (sha256 {})",
            t.rows.len(),
            t.keys.join(", "),
            t.source.as_deref().unwrap_or("the spec's [table]"),
            t.sha256.as_deref().unwrap_or("-")
        );
    }
    if let Some(rule) = s.stop() {
        let _ = writeln!(o, "  {}", stop_words(s, rule));
    }
    let cols: Vec<&str> = s.inputs().iter().map(|c| c.column.as_str()).collect();
    let _ = writeln!(o, "  input columns: {}", cols.join(", "));
    let p = pilot(s, pilot_cases);
    if let Some(p) = &p {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let _ = writeln!(
            o,
            "  estimated run time: {} s on {threads} thread(s) (calibration: {} cases at {} s each on this machine, now)",
            sig(p.seconds_per_case * s.total() as f64 / threads as f64),
            p.cases,
            sig(p.seconds_per_case)
        );
    }
    precision(s, p.as_ref(), &mut o)?;
    for w in warnings(s) {
        let _ = writeln!(o, "  warning: {w}");
    }
    let _ = writeln!(o, "  spec sha256 {}", s.hash());
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distributions_in_words() {
        assert_eq!(
            describe(&Dist::Uniform { lo: 0.0, hi: 2.0 }),
            "uniform on [0, 2)"
        );
        assert!(describe(&Dist::LogNormal {
            mu: 0.0,
            sigma: 0.4,
            tail: Tail::Inside,
        })
        .contains("median 1.000"));
    }

    #[test]
    fn a_stop_rule_is_stated_with_its_targets_and_budget() {
        let spec = "[study]\nseed = 1\ncases = 96\ncases_per_part = 4\nstop = { \"P(not completed)\" = { half_width = 0.05 }, \"mean(total_impulse_n_s)\" = { half_width = 500.0 }, confidence = 0.9 }\n[sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.2, hi = 0.0 }\n";
        let s = Study::from_text(spec, "t.toml", None, "t").unwrap();
        let r = report(&s, "t.toml", 0).unwrap();
        let line = r.lines().find(|l| l.trim_start().starts_with("stop:"));
        let line = line.unwrap_or_else(|| panic!("no stop line in {r}"));
        for part in [
            "P(not completed) half-width <= 0.05",
            "mean(total_impulse_n_s) half-width <= 500",
            "at 90 % confidence",
            "after every part (4 cases)",
            "at most the 96 planned cases",
        ] {
            assert!(line.contains(part), "{part:?} not in {line:?}");
        }
        // Without a rule there is no such line.
        let plain = spec.replace(
            "stop = { \"P(not completed)\" = { half_width = 0.05 }, \"mean(total_impulse_n_s)\" = { half_width = 500.0 }, confidence = 0.9 }\n",
            "",
        );
        let s = Study::from_text(&plain, "t.toml", None, "t").unwrap();
        assert!(!report(&s, "t.toml", 0).unwrap().contains("stop:"));
    }

    #[test]
    fn sobol_non_power_of_two_warns() {
        let spec = "[study]\nseed = 1\ndesign = \"sobol\"\ncases = 500\n[sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.2, hi = 0.0 }\n";
        let s = Study::from_text(spec, "t.toml", None, "t").unwrap();
        let w = warnings(&s);
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("use 256 or 512"), "{w:?}");
        let r = report(&s, "t.toml", 0).unwrap();
        assert!(r.contains("not a power of two"));
        // 0 of 500: the one-sided 95 % Wilson bound z²/(n + z²) = 2.70554/502.70554 = 0.005382.
        assert!(r.contains("upper bound is 0.005382"), "{r}");
    }
}
