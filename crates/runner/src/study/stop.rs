//! Sequential stopping: `[study] stop = { "P(not completed)" = { half_width = 0.005 } }` runs
//! whole parts until every target holds, and at most the planned `cases`. This file holds the
//! rule ([`parse`], [`check_design`], [`decide`]), the record of a stop (`DIR/stop.json`,
//! [`StopRecord`]) and the executor's view of the part boundaries ([`Boundaries`]).
//!
//! Targets are quantities of the expression language ([`super::expr`]): `P(event)` (half-width
//! of the two-sided Wilson interval) or `mean(column)` (half-width of the Student t interval),
//! at `confidence` (default 0.95). The rule is refused for sweeps (parts run cell by cell, so
//! stopping would leave cells empty), for Latin hypercubes (a prefix of an LHS is not
//! stratified) and for Saltelli designs (their rows are not a probability sample); for Sobol'
//! designs it is only consulted at boundaries m that are powers of two (so `cases_per_part`
//! must be one).
//!
//! The decision at the boundary after part p is a pure function of the rows of parts 0 … p
//! (case ids 0 … m−1), taken in part order whatever order the parts finished in, by whichever
//! worker first sees parts 0 … p all on disk: every worker, thread count, shard split or resume
//! history reaches the same first boundary that stops, so the same m and the same rows. The
//! boundary after the last planned part is never consulted (the study ends there anyway). On a
//! stop the deciding worker writes `stop.json` (identical bytes whoever writes it), then removes
//! any finished part beyond p; other workers see the record, claim nothing beyond p, drop
//! their open parts beyond it and remove any such part they publish in the meantime.

use super::dataset::{self, Cell};
use super::expr::{parse_term, Term};
use super::frame::Frame;
use super::integrity::PartRecord;
use super::layout::{parse_part_file, publish, sha256, Layout};
use super::lease;
use super::spec::Study;
use crate::InputError;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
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

fn bad(origin: &str, what: String) -> anyhow::Error {
    InputError(format!("{origin}: `study.stop`: {what}")).into()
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
                    bad(
                        origin,
                        format!("`confidence` = {v}: expected a level in (0, 1)"),
                    )
                })?;
            continue;
        }
        targets.push(parse_target(key, v, origin)?);
    }
    if targets.is_empty() {
        return Err(bad(
            origin,
            "no target (e.g. \"P(not completed)\" = { half_width = 0.005 })".into(),
        ));
    }
    Ok(StopRule {
        targets,
        confidence,
    })
}

fn parse_target(key: &str, v: &toml::Value, origin: &str) -> Result<Target> {
    let term = parse_term(key)?;
    let t = v.as_table().ok_or_else(|| {
        bad(
            origin,
            format!("`{key}` = {v}: expected {{ half_width = NUMBER }}"),
        )
    })?;
    if let Some(extra) = t.keys().find(|k| *k != "half_width") {
        return Err(bad(
            origin,
            format!("`{key}`: unknown key `{extra}` (expected half_width)"),
        ));
    }
    let hw = t
        .get("half_width")
        .and_then(|h| h.as_float().or(h.as_integer().map(|i| i as f64)))
        .filter(|h| *h > 0.0 && h.is_finite())
        .ok_or_else(|| {
            bad(
                origin,
                format!("`{key}`: expected half_width = a positive number"),
            )
        })?;
    Ok(Target {
        term,
        half_width: hw,
        text: key.to_string(),
    })
}

/// The rule as a canonical `stop` table (every key explicit, half-widths as floats).
pub fn to_table(rule: &StopRule) -> toml::Table {
    let mut t = toml::Table::new();
    for target in &rule.targets {
        let mut hw = toml::Table::new();
        hw.insert("half_width".into(), toml::Value::Float(target.half_width));
        t.insert(target.text.clone(), toml::Value::Table(hw));
    }
    t.insert("confidence".into(), toml::Value::Float(rule.confidence));
    t
}

/// Checks the rule fits the study: one cell, a design whose prefixes are probability samples,
/// and (Sobol') part boundaries that can fall on powers of two.
pub fn check_design(cells: u64, design: &str, cases_per_part: u64, origin: &str) -> Result<()> {
    if cells > 1 {
        return Err(bad(
            origin,
            format!(
                "the study sweeps {cells} cells; sequential stopping needs a study without [sweep]"
            ),
        ));
    }
    match design {
        "latin_hypercube" => Err(bad(origin, "a prefix of a Latin hypercube is not stratified: use design = \"monte_carlo\" or \"sobol\"".into())),
        "saltelli" => Err(bad(origin, "the rows of a Saltelli design are not a probability sample: use design = \"monte_carlo\" or \"sobol\"".into())),
        "sobol" if !cases_per_part.is_power_of_two() => Err(bad(origin, format!(
            "design = \"sobol\" is consulted only at powers of two cases, which parts of {cases_per_part} never end on: give study.cases_per_part as a power of two (e.g. {})",
            1u64 << cases_per_part.max(1).ilog2()
        ))),
        _ => Ok(()),
    }
}

/// Checks every column the targets name exists among `columns` (the dataset's columns).
pub fn check_columns(rule: &StopRule, columns: &[String], origin: &str) -> Result<()> {
    let empty = Frame::from_columns(columns.to_vec(), vec![Vec::new(); columns.len()]);
    for t in &rule.targets {
        half_width(t, &empty, rule.confidence)
            .map_err(|e| bad(origin, format!("`{}`: {e:#}", t.text)))?;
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

/// `DIR/stop.json`: where a study stopped, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StopRecord {
    /// Format tag (`tether-stop/1`).
    pub format: String,
    /// SHA-256 of the canonical spec.
    pub spec_sha256: String,
    /// The last part kept: parts 0 … `last_part` hold the study's rows.
    pub last_part: u64,
    /// Cases kept (m, the stopping boundary).
    pub cases: u64,
    /// Cases planned (`study.cases`).
    pub cases_planned: u64,
    /// Each target's half-width at the boundary.
    pub reason: String,
}

const FORMAT: &str = "tether-stop/1";

/// The stop record of `layout`'s dataset: None when there is none; an error (naming the file)
/// when it does not belong to `study`.
pub fn read_record(layout: &Layout, study: &Study) -> Result<Option<StopRecord>> {
    let path = layout.stop();
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot read", path.display())),
    };
    let rec: StopRecord = serde_json::from_str(&text)
        .map_err(|e| InputError(format!("{}: not a stop record ({e})", path.display())))?;
    let fits = rec.format == FORMAT
        && rec.spec_sha256 == study.hash()
        && study.stop().is_some()
        && rec.last_part + 1 < study.parts()
        && rec.cases == study.part_range(rec.last_part).end
        && rec.cases_planned == study.total();
    if !fits {
        return Err(InputError(format!(
            "{}: a stop record of another spec (or edited): it does not fit study `{}` (spec sha256 {:.12}…)",
            path.display(),
            study.name(),
            study.hash()
        ))
        .into());
    }
    Ok(Some(rec))
}

/// The part boundaries of a run's dataset, evaluated in part order as parts appear on disk.
pub struct Boundaries<'a> {
    layout: &'a Layout,
    study: &'a Study,
    /// The next part whose boundary is to be evaluated.
    next: u64,
    /// The rows of parts 0 … next − 1, grown part by part.
    frame: Frame,
    stopped: Option<StopRecord>,
}

impl<'a> Boundaries<'a> {
    /// The boundaries of `study` in `layout` (None: the study has no stop rule).
    pub fn new(layout: &'a Layout, study: &'a Study) -> Option<Boundaries<'a>> {
        study.stop()?;
        let names: Vec<String> = dataset::cases_schema(study)
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let empty = vec![Vec::new(); names.len()];
        Some(Boundaries {
            layout,
            study,
            next: 0,
            frame: Frame::from_columns(names, empty),
            stopped: None,
        })
    }

    /// The stop, if any: read from `stop.json`, else decided at every boundary whose parts
    /// are now all on disk (in part order; a stop writes the record).
    pub fn advance(&mut self) -> Result<Option<&StopRecord>> {
        if self.stopped.is_none() {
            self.stopped = read_record(self.layout, self.study)?;
        }
        while self.stopped.is_none()
            && self.next + 1 < self.study.parts()
            && self.layout.cases(self.next).exists()
        {
            self.append_part(self.next)?;
            self.next += 1;
            self.evaluate()?;
        }
        Ok(self.stopped.as_ref())
    }

    /// The last part kept, once stopped.
    pub fn last_part(&self) -> Option<u64> {
        self.stopped.as_ref().map(|r| r.last_part)
    }

    /// Decides at the boundary after part `next − 1`; on a stop writes the record.
    fn evaluate(&mut self) -> Result<()> {
        let Some(rule) = self.study.stop() else {
            return Ok(());
        };
        if let Decision::Stop(reason) = decide(rule, &self.frame, self.study.design().as_str())? {
            let last = self.next - 1;
            let rec = StopRecord {
                format: FORMAT.into(),
                spec_sha256: self.study.hash().into(),
                last_part: last,
                cases: self.study.part_range(last).end,
                cases_planned: self.study.total(),
                reason,
            };
            let text = serde_json::to_string_pretty(&rec)? + "\n";
            publish(
                self.layout,
                "stop record",
                &self.layout.stop(),
                text.as_bytes(),
            )?;
            self.stopped = Some(rec);
        }
        Ok(())
    }

    /// Appends the rows of finished part `p`, checked against its record's checksum.
    fn append_part(&mut self, p: u64) -> Result<()> {
        let path = self.layout.cases(p);
        let what = || format!("{}: cannot read for the stopping rule", path.display());
        let rec_path = self.layout.record(p);
        let rec: PartRecord = serde_json::from_str(
            &std::fs::read_to_string(&rec_path)
                .with_context(|| format!("{}: cannot read", rec_path.display()))?,
        )
        .with_context(|| format!("{}: not a part record", rec_path.display()))?;
        let bytes = std::fs::read(&path).with_context(what)?;
        if sha256(&bytes) != rec.cases_sha256 {
            return Err(InputError(format!(
                "{}: checksum differs from its record: the stopping rule cannot use it (run `tether study status` on the directory)",
                path.display()
            ))
            .into());
        }
        let batches = dataset::read_bytes(bytes.into(), &path.display().to_string())?;
        let mut rows: Vec<Vec<Cell>> = batches.iter().flat_map(dataset::batch_rows).collect();
        rows.sort();
        for row in rows {
            self.frame.push_row(row);
        }
        Ok(())
    }
}

/// What the stop rule of `study` did, in words: stopped at m of N planned cases and why, ran all
/// N (`complete` without a stop), or not yet stopped. None for a study without a rule.
pub fn describe(study: &Study, stopped: Option<&StopRecord>, complete: bool) -> Option<String> {
    study.stop()?;
    Some(match stopped {
        Some(r) => format!(
            "stopped at {} of {} planned cases, {}",
            r.cases, r.cases_planned, r.reason
        ),
        None if complete => format!(
            "ran all {} planned cases: the stop targets were not met at any earlier part boundary",
            study.total()
        ),
        None => "not stopped: the stop targets were not met at any part boundary so far".into(),
    })
}

/// Removes every finished part beyond `last` (case file first: it is the commit point), and
/// the journals and leases of parts beyond it that no other live worker holds.
pub fn discard_beyond(layout: &Layout, last: u64) {
    for (sub, ext) in [
        ("cases", "parquet"),
        ("trajectories", "parquet"),
        ("parts", "json"),
        ("journal", "jnl"),
        ("leases", "lease"),
    ] {
        let Ok(rd) = std::fs::read_dir(layout.sub(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some(p) = parse_part_file(&name, ext).filter(|p| *p > last) else {
                continue;
            };
            let mine = lease::held(layout, p);
            let live_other = !mine && matches!(lease::state(layout, p), lease::State::Live(..));
            if !(matches!(sub, "journal" | "leases") && live_other) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Settles the stop of a dataset written by someone else (`merge`): decides at every boundary
/// and removes what lies beyond a stop. Returns the record, if stopped.
pub fn settle(layout: &Layout, study: &Study) -> Result<Option<StopRecord>> {
    let Some(mut b) = Boundaries::new(layout, study) else {
        return Ok(None);
    };
    let rec = b.advance()?.cloned();
    if let Some(r) = &rec {
        discard_beyond(layout, r.last_part);
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// True when `n` completed rows stop the rule at `hw` under `design`.
    fn stops_after(hw: f64, n: usize, design: &str) -> bool {
        matches!(
            decide(&rule(hw), &frame(&vec!["completed"; n]), design).unwrap(),
            Decision::Stop(_)
        )
    }

    #[test]
    fn stops_exactly_when_the_wilson_half_width_reaches_the_target() {
        // 0 events in n: the Wilson interval is [0, z²/(n + z²)], half-width z²/(2(n + z²)),
        // z = 1.959964: 0.05 is reached from n = z²(1/(2·0.05) − 1) = 34.57, i.e. n = 35.
        assert!(!stops_after(0.05, 34, "monte_carlo"));
        assert!(stops_after(0.05, 35, "monte_carlo"));
        // A pure function of the rows: the same rows give the same decision.
        let r = rule(0.05);
        let rows = [["completed"; 40].as_slice(), &["slack"; 2]].concat();
        assert_eq!(
            decide(&r, &frame(&rows), "monte_carlo").unwrap(),
            decide(&r, &frame(&rows), "monte_carlo").unwrap()
        );
    }

    #[test]
    fn sobol_boundaries_only_at_powers_of_two_and_designs_refused() {
        assert!(!stops_after(0.05, 40, "sobol"));
        assert!(stops_after(0.05, 64, "sobol"));
        assert!(check_design(2, "monte_carlo", 10, "t").is_err());
        assert!(check_design(1, "latin_hypercube", 10, "t").is_err());
        assert!(check_design(1, "saltelli", 16, "t").is_err());
        assert!(check_design(1, "sobol", 16, "t").is_ok());
        assert!(
            check_design(1, "sobol", 10, "t").is_err(),
            "10·k is never 2^j"
        );
        assert!(check_design(1, "monte_carlo", 10, "t").is_ok());
    }

    #[test]
    fn the_canonical_table_parses_back_to_the_same_rule() {
        let r = rule(0.01);
        assert_eq!(parse(&to_table(&r), "canonical").unwrap(), r);
    }

    #[test]
    fn targets_naming_no_column_are_refused() {
        let t: toml::Table = toml::from_str("\"mean(nope_s)\" = { half_width = 1.0 }").unwrap();
        let r = parse(&t, "spec.toml").unwrap();
        let cols = ["outcome".to_string(), "total_impulse_n_s".to_string()];
        assert!(check_columns(&r, &cols, "spec.toml").is_err());
        assert!(check_columns(&rule(0.1), &cols, "spec.toml").is_ok());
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
