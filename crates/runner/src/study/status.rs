//! `tether study status DIR [--json]`: is the dataset complete? Checks every part (records,
//! sizes, checksums), and lists missing parts, parts in progress (live leases, with the rows
//! their journals hold), stale leases, and files that do not belong. Exit 0 when complete, 3
//! when consistent but incomplete, 2 when inconsistent (a file to remove or recompute). The
//! `content_sha256` is a checksum of all part files: two datasets with equal ones hold
//! byte-identical parts. A study with a stop rule that stopped is complete with the parts up to
//! its stop; status says at how many of the planned cases it stopped, and why.

use super::integrity::{scan, Check, Scan};
use super::journal;
use crate::{Incomplete, InputError};
use anyhow::Result;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

/// Rows held by the journal of part `p` (read only; a torn tail is not counted).
fn journal_rows(s: &Scan, p: u64) -> u64 {
    if p >= s.study.parts() {
        return 0;
    }
    let schema = super::dataset::cases_schema(&s.study);
    journal::read(&s.layout.journal(p), s.study.part_range(p), &schema, false)
        .map_or(0, |r| r.rows.len() as u64)
}

/// Rows finished in `dir`: in part files plus in journals (sizes checked, not checksums).
pub fn rows_done(dir: &Path) -> Result<u64> {
    let s = scan(dir, Check::Sizes)?;
    let journaled: u64 = s.journals.iter().map(|(p, _)| journal_rows(&s, *p)).sum();
    Ok(s.rows() + journaled)
}

/// The status as JSON.
pub fn to_json(s: &Scan) -> serde_json::Value {
    let mut outcomes: BTreeMap<String, u64> = BTreeMap::new();
    for p in &s.parts {
        for (k, v) in &p.outcomes {
            *outcomes.entry(k.clone()).or_insert(0) += v;
        }
    }
    let journals: Vec<_> = s
        .journals
        .iter()
        .map(|(p, bytes)| json!({"part": p, "bytes": bytes, "rows": journal_rows(s, *p)}))
        .collect();
    let (live, stale): (Vec<_>, Vec<_>) = s.leases.iter().partition(|l| l.stale.is_none());
    json!({
        "dataset": s.layout.root.display().to_string(),
        "study": s.study.name(),
        "spec_sha256": s.study.hash(),
        "status": state(s),
        "parts_total": s.study.parts(),
        "parts_on_disk": s.parts.len(),
        "cases_total": s.study.total(),
        "cases_on_disk": s.rows(),
        "outcomes": outcomes,
        "missing_parts": s.missing,
        "missing_first": s.missing_first,
        "in_progress": live,
        "stale_leases": stale,
        "journals": journals,
        "journaled_rows": s.journals.iter().map(|(p, _)| journal_rows(s, *p)).sum::<u64>(),
        "problems": s.problems,
        "content_sha256": s.content_sha256(),
        "stopped": s.stopped,
        "stop": stop_text(s),
    })
}

/// What the stop rule did, in words (None without a rule).
fn stop_text(s: &Scan) -> Option<String> {
    super::stop::describe(&s.study, s.stopped.as_ref(), s.missing == 0)
}

fn state(s: &Scan) -> &'static str {
    if !s.problems.is_empty() {
        "inconsistent"
    } else if s.missing > 0 {
        "incomplete"
    } else {
        "complete"
    }
}

/// Runs `tether study status`.
pub fn run(dir: &Path, as_json: bool) -> Result<()> {
    let s = scan(dir, Check::Checksums)?;
    if as_json {
        crate::outln!("{}", serde_json::to_string_pretty(&to_json(&s))?);
    } else {
        print_text(&s)?;
    }
    match state(&s) {
        "complete" => Ok(()),
        "incomplete" => Err(Incomplete(format!(
            "{}: incomplete ({} of {} parts missing)",
            dir.display(),
            s.missing,
            s.study.parts()
        ))
        .into()),
        _ => Err(InputError(format!(
            "{}: inconsistent ({} file(s) to deal with, listed above)",
            dir.display(),
            s.problems.len()
        ))
        .into()),
    }
}

fn print_text(s: &Scan) -> Result<()> {
    let st = &s.study;
    crate::outln!(
        "{}: study `{}` (spec sha256 {}…), {} cases in {} parts of {}",
        s.layout.root.display(),
        st.name(),
        &st.hash()[..16],
        st.total(),
        st.parts(),
        st.cases_per_part()
    );
    crate::outln!(
        "  finished: {} of {} parts ({} cases), checksums verified",
        s.parts.len(),
        st.parts(),
        s.rows()
    );
    if let Some(t) = stop_text(s) {
        crate::outln!("  stop rule: {t}");
    }
    if s.missing > 0 {
        crate::outln!(
            "  missing:  {} parts: {}",
            s.missing,
            super::integrity::preview(&s.missing_first, s.missing)
        );
    }
    for l in &s.leases {
        match (&l.stale, l.heartbeat_age_s) {
            (None, age) => crate::outln!(
                "  in progress: part {} by {} (heartbeat {:.0} s ago), {} rows journaled",
                l.part,
                l.holder,
                age.unwrap_or(0.0),
                journal_rows(s, l.part)
            ),
            (Some(why), _) => crate::outln!(
                "  stale lease: part {} by {} ({why}): the next worker takes it over, {} rows journaled",
                l.part,
                l.holder,
                journal_rows(s, l.part)
            ),
        }
    }
    for (p, _) in &s.journals {
        if !s.leases.iter().any(|l| l.part == *p) {
            crate::outln!(
                "  journal: part {p}, {} rows (no worker holds it: the next one continues from them)",
                journal_rows(s, *p)
            );
        }
    }
    for p in &s.problems {
        crate::outln!("  problem: {}: {}; {}", p.path.display(), p.what, p.fix);
    }
    crate::outln!("  content sha256 {}", s.content_sha256());
    crate::outln!("status: {}", state(s));
    Ok(())
}
