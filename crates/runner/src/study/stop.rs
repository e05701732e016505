//! Sequential stopping: `[study] stop = { "P(not completed)" = { half_width = 0.005 } }` runs
//! whole parts until every target holds. The decision is a pure function of the rows so far
//! (case ids 0 … m−1, m a part boundary), so a rerun or a resume stops at the same case.
//!
//! Targets are quantities of the expression language ([`super::expr`]): `P(event)` (half-width
//! of the two-sided Wilson interval) or `mean(column)` (half-width of the Student t interval),
//! at `confidence` (default 0.95). The rule is refused for sweeps (parts run cell by cell, so
//! stopping would leave cells empty) and for Latin hypercubes (a prefix of an LHS is not
//! stratified); for Sobol' designs it is only consulted at boundaries m that are powers of two.
//!
//! The executor's hook: after parts 0 … p have all finished (in part order, whatever order
//! they finished in), call [`decide`] on the rows of those parts; on [`Decision::Stop`] start
//! no part > p, discard finished parts > p, and record m in the manifest.

use super::expr::{parse_term, Term};
use super::frame::Frame;
use crate::InputError;
use anyhow::Result;
use tether_stats::{means, proportions};

/// One target: the quantity and the half-width it must reach.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The quantity.
    pub term: Term,
    /// Target half-width (same unit as the quantity).
    pub half_width: f64,
    /// As written in the spec.
    pub text: String,
}

/// A validated stopping rule.
#[derive(Debug, Clone, PartialEq)]
pub struct StopRule {
    /// Every target must hold.
    pub targets: Vec<Target>,
    /// Confidence level of the intervals.
    pub confidence: f64,
}

/// What to do at a part boundary.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// Run the next part.
    Continue,
    /// Stop here; the reason lists each target's half-width.
    Stop(String),
}

fn bad(what: String) -> anyhow::Error {
    InputError(format!("[study] stop: {what}")).into()
}

/// Parses the `stop` table of `[study]` (see the module doc); `origin` names the spec file.
pub fn parse(table: &toml::Table, origin: &str) -> Result<StopRule> {
    let mut targets = Vec::new();
    let mut confidence = 0.95;
    for (key, v) in table {
        if key == "confidence" {
            confidence = v
                .as_float()
                .filter(|c| *c > 0.0 && *c < 1.0)
                .ok_or_else(|| {
                    bad(format!(
                        "{origin}: `confidence` = {v}: expected a level in (0, 1)"
                    ))
                })?;
            continue;
        }
        let term = parse_term(key)?;
        let t = v.as_table().ok_or_else(|| {
            bad(format!(
                "{origin}: `{key}` = {v}: expected {{ half_width = NUMBER }}"
            ))
        })?;
        if let Some(extra) = t.keys().find(|k| *k != "half_width") {
            return Err(bad(format!(
                "{origin}: `{key}`: unknown key `{extra}` (expected half_width)"
            )));
        }
        let hw = t
            .get("half_width")
            .and_then(|h| h.as_float().or(h.as_integer().map(|i| i as f64)))
            .filter(|h| *h > 0.0 && h.is_finite())
            .ok_or_else(|| {
                bad(format!(
                    "{origin}: `{key}`: expected half_width = a positive number"
                ))
            })?;
        targets.push(Target {
            term,
            half_width: hw,
            text: key.clone(),
        });
    }
    if targets.is_empty() {
        return Err(bad(format!(
            "{origin}: no target (e.g. \"P(not completed)\" = {{ half_width = 0.005 }})"
        )));
    }
    Ok(StopRule {
        targets,
        confidence,
    })
}

/// Checks the rule fits the study: one cell, not a Latin hypercube.
pub fn check_design(cells: u64, design: &str) -> Result<()> {
    if cells > 1 {
        return Err(bad(format!(
            "the study sweeps {cells} cells; sequential stopping needs a study without [sweep]"
        )));
    }
    if design == "latin_hypercube" {
        return Err(bad("a prefix of a Latin hypercube is not stratified: use design = \"monte_carlo\" or \"sobol\"".into()));
    }
    Ok(())
}

/// The current half-width of one target over the rows of `f` (None: not yet computable).
fn half_width(t: &Target, f: &Frame, confidence: f64) -> Result<Option<f64>> {
    match &t.term {
        Term::Probability(e) => {
            let m = e.mask(f, &mut Vec::new())?;
            let k = m.iter().filter(|b| **b).count() as u64;
            if m.is_empty() {
                return Ok(None);
            }
            Ok(Some(
                proportions::wilson(k, m.len() as u64, confidence)?.half_width(),
            ))
        }
        Term::Mean(c) => {
            let v: Vec<f64> = f.numeric(c)?.into_iter().flatten().collect();
            if v.len() < 2 {
                return Ok(None);
            }
            Ok(Some(means::student_t(&v, confidence)?.half_width()))
        }
    }
}

/// Decides at the boundary after the rows of `f` (case ids 0 … rows−1, all present).
pub fn decide(rule: &StopRule, f: &Frame, design: &str) -> Result<Decision> {
    let m = f.rows() as u64;
    if design == "sobol" && !m.is_power_of_two() {
        return Ok(Decision::Continue);
    }
    let mut parts = Vec::new();
    for t in &rule.targets {
        match half_width(t, f, rule.confidence)? {
            Some(h) if h <= t.half_width => {
                parts.push(format!("{} half-width {h:.4e} <= {}", t.text, t.half_width))
            }
            _ => return Ok(Decision::Continue),
        }
    }
    Ok(Decision::Stop(format!(
        "after {m} cases: {}",
        parts.join("; ")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::dataset::Cell;

    fn frame(outcomes: &[&str]) -> Frame {
        Frame::from_columns(
            vec!["outcome".into()],
            vec![outcomes.iter().map(|s| Cell::S(s.to_string())).collect()],
        )
    }

    fn rule(hw: f64) -> StopRule {
        let t: toml::Table =
            toml::from_str(&format!("\"P(not completed)\" = {{ half_width = {hw} }}")).unwrap();
        parse(&t, "test").unwrap()
    }

    #[test]
    fn stops_exactly_when_the_wilson_half_width_reaches_the_target() {
        // 0 events in n: the Wilson interval is [0, z²/(n + z²)], half-width z²/(2(n + z²)),
        // z = 1.959964: 0.05 is reached from n = z²(1/(2·0.05) − 1) = 34.57, i.e. n = 35.
        let r = rule(0.05);
        assert_eq!(
            decide(&r, &frame(&["completed"; 34]), "monte_carlo").unwrap(),
            Decision::Continue
        );
        assert!(matches!(
            decide(&r, &frame(&["completed"; 35]), "monte_carlo").unwrap(),
            Decision::Stop(_)
        ));
        // A pure function of the rows: the same rows give the same decision.
        let rows = [["completed"; 40].as_slice(), &["slack"; 2]].concat();
        assert_eq!(
            decide(&r, &frame(&rows), "monte_carlo").unwrap(),
            decide(&r, &frame(&rows), "monte_carlo").unwrap()
        );
    }

    #[test]
    fn sobol_boundaries_only_at_powers_of_two_and_designs_refused() {
        let r = rule(0.05);
        assert_eq!(
            decide(&r, &frame(&["completed"; 40]), "sobol").unwrap(),
            Decision::Continue
        );
        assert!(matches!(
            decide(&r, &frame(&["completed"; 64]), "sobol").unwrap(),
            Decision::Stop(_)
        ));
        assert!(check_design(2, "monte_carlo").is_err());
        assert!(check_design(1, "latin_hypercube").is_err());
        assert!(check_design(1, "sobol").is_ok());
    }

    #[test]
    fn malformed_rules_are_refused() {
        for text in [
            "\"P(not completed)\" = 0.005",
            "\"P(not completed)\" = { half_width = -1.0 }",
            "\"P(not completed)\" = { halfwidth = 0.1 }",
            "\"P(not completed\" = { half_width = 0.1 }",
            "confidence = 0.95",
        ] {
            let t: toml::Table = toml::from_str(text).unwrap();
            assert!(parse(&t, "spec.toml").is_err(), "{text}");
        }
    }
}
