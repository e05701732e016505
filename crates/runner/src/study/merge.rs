//! `tether study merge OUT DIR...`: combines datasets of one study written to separate
//! directories (static shards on machines without a shared file system, say). Every input is
//! fully verified first (records, sizes, checksums; incomplete inputs are fine), all must hold
//! the same spec, a part present in several must be byte-identical in all, and OUT (created
//! like a run's directory, or an existing dataset of the same study, itself verified) receives
//! each part it lacks with the same publishing order and checks as a run. A study with a stop
//! rule is then decided at OUT's part boundaries like a run (the same stop, whatever the split),
//! and parts beyond its stop are removed. Exit 0 when the merge is done (it says whether OUT is
//! complete), 2 on any inconsistency (naming the files).

use super::integrity::{open_verified, PartRecord, Scan};
use super::layout::{publish, sha256, Layout};
use crate::InputError;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// Runs the merge.
pub fn run(out: &Path, dirs: &[std::path::PathBuf]) -> Result<()> {
    if dirs.is_empty() {
        return Err(
            InputError("merge: name at least one dataset directory to merge".into()).into(),
        );
    }
    let out_abs = std::fs::canonicalize(out).ok();
    let mut sources = Vec::new();
    for d in dirs {
        if out_abs.is_some() && std::fs::canonicalize(d).ok() == out_abs {
            return Err(InputError(format!(
                "merge: {} is both the output and an input",
                d.display()
            ))
            .into());
        }
        sources.push(open_verified(d, true)?);
    }
    let study = &sources[0].study;
    for s in &sources[1..] {
        if s.study.hash() != study.hash() {
            return Err(InputError(format!(
                "merge: {} holds study `{}` (spec sha256 {}…), {} holds `{}` ({}…): only datasets of one spec can be merged",
                s.layout.root.display(),
                s.study.name(),
                &s.study.hash()[..12],
                sources[0].layout.root.display(),
                study.name(),
                &study.hash()[..12]
            ))
            .into());
        }
    }
    let wanted = union(&sources)?;
    let (layout, _) = super::init::prepare(study, out, false, true)?;
    let have = open_verified(out, true)?;
    let mut copied = 0;
    for (p, (src, rec)) in &wanted {
        if let Some(mine) = have.parts.iter().find(|r| r.part == *p) {
            same_part(&have, mine, src, rec)?;
            continue;
        }
        copy_part(src, &layout, rec)?;
        copied += 1;
    }
    super::stop::settle(&layout, study)?;
    let m = super::manifest::refresh(&layout)?;
    crate::outln!(
        "merged {} dataset(s) into {}: {copied} part(s) copied; {} of {} parts ({} of {} cases), {}",
        sources.len(),
        out.display(),
        m.parts_on_disk,
        m.parts_total,
        m.cases_on_disk,
        m.cases_total,
        if m.status == "complete" {
            "complete".to_string()
        } else {
            format!("incomplete: see `tether study status {}`", out.display())
        }
    );
    if let Some(t) = super::stop::describe(study, m.stopped.as_ref(), m.status == "complete") {
        crate::outln!("  {t}");
    }
    Ok(())
}

/// Every part of the inputs, from the first input that has it; a part that differs between
/// inputs is refused.
fn union(sources: &[Scan]) -> Result<BTreeMap<u64, (&Scan, &PartRecord)>> {
    let mut all: BTreeMap<u64, (&Scan, &PartRecord)> = BTreeMap::new();
    for s in sources {
        for r in &s.parts {
            match all.get(&r.part) {
                Some((first, fr)) => same_part(first, fr, s, r)?,
                None => {
                    all.insert(r.part, (s, r));
                }
            }
        }
    }
    Ok(all)
}

fn same_part(a: &Scan, ra: &PartRecord, b: &Scan, rb: &PartRecord) -> Result<()> {
    if ra.cases_sha256 == rb.cases_sha256 && ra.trajectories_sha256 == rb.trajectories_sha256 {
        return Ok(());
    }
    Err(InputError(format!(
        "merge: part {} differs between {} and {} (sha256 {}… vs {}…): rows of one spec are identical in every run, so one was made by another engine version or edited; remove one of them",
        ra.part,
        a.layout.cases(ra.part).display(),
        b.layout.cases(rb.part).display(),
        &ra.cases_sha256[..12],
        &rb.cases_sha256[..12]
    ))
    .into())
}

/// Reads a file and checks it against its recorded checksum.
fn read_checked(path: &Path, sha: &str) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    if sha256(&bytes) != sha {
        return Err(InputError(format!(
            "{}: changed while being merged (checksum differs from its record)",
            path.display()
        ))
        .into());
    }
    Ok(bytes)
}

fn copy_part(src: &Scan, out: &Layout, rec: &PartRecord) -> Result<()> {
    let p = rec.part;
    let what = format!("part {p}");
    let cases = read_checked(&src.layout.cases(p), &rec.cases_sha256)?;
    let traj = match &rec.trajectories_sha256 {
        Some(sha) => Some(read_checked(&src.layout.trajectories(p), sha)?),
        None => None,
    };
    let text = serde_json::to_string_pretty(rec)? + "\n";
    publish(out, &what, &out.record(p), text.as_bytes())?;
    if let Some(t) = &traj {
        publish(out, &what, &out.trajectories(p), t)?;
    }
    publish(out, &what, &out.cases(p), &cases)
}
