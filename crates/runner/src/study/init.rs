//! The output-directory policy of `tether study run`.
//!
//! - A new directory is built whole in a temporary sibling (`.NAME.tether-init.<host>.<pid>.<nonce>.<call>`:
//!   `study.toml` first, then the subfolders) and renamed into place — also over an existing
//!   empty directory — so no process ever sees a half-made one. A process that loses the race
//!   finds the winner's `study.toml`, checks that its spec hash is its own, and joins.
//! - An existing directory of the same spec is joined (any number of workers cooperate; see
//!   `lease`). Its finished parts are checked (sizes and records; with `--resume` also every
//!   checksum) and an inconsistent dataset is refused. Another spec's directory, or a non-empty
//!   directory without `study.toml`, is refused.
//! - `--force` removes only files this program wrote (recognised by their names and contents:
//!   part files carrying a spec hash, records, leases, journals, run records, the manifest and
//!   `study.toml`), leaves anything else in place, and refuses while another worker holds a
//!   live lease.

use super::design::Design;
use super::integrity::{refuse_problems, scan, Check};
use super::layout::{parse_part_file, Layout, Owner, SUBDIRS};
use super::lease;
use super::spec::Study;
use crate::InputError;
use anyhow::{Context, Result};
use std::path::Path;

/// What `prepare` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Joined {
    /// Created the directory.
    Created,
    /// Joined an existing directory of this study.
    Existing,
}

/// Makes `out` a dataset directory of `study` that this process may write into.
pub fn prepare(study: &Study, out: &Path, force: bool, resume: bool) -> Result<(Layout, Joined)> {
    let shown = out.display();
    if out.exists() && !out.is_dir() {
        return Err(InputError(format!("--out {shown}: exists and is not a directory")).into());
    }
    if force && out.is_dir() {
        force_clear(out)?;
        if !is_empty(out) {
            return init_in_place(study, out).map(|l| (l, Joined::Created));
        }
    }
    for _ in 0..3 {
        // Look at the contents before looking for study.toml: another process's directory
        // appears whole (renamed into place, study.toml inside), so one that is occupied at
        // the first look has its study.toml at the second, and only a directory that was
        // occupied without one is refused. (The other order refused a directory renamed
        // into place between the two looks.)
        let occupied = out.is_dir() && !is_empty(out);
        if out.join("study.toml").exists() {
            return join(study, out, resume).map(|l| (l, Joined::Existing));
        }
        if occupied {
            return Err(InputError(format!(
                "--out {shown}: exists, is not empty and holds no study.toml: use another --out, or --force to write into it (files it did not write are kept)"
            ))
            .into());
        }
        if init_by_rename(study, out)? {
            return Ok((Layout::new(out), Joined::Created));
        }
    }
    Err(InputError(format!(
        "--out {shown}: cannot be initialised (it keeps changing)"
    ))
    .into())
}

fn is_empty(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut r| r.next().is_none())
}

fn cannot_create(out: &Path, what: &Path, e: impl std::fmt::Display) -> anyhow::Error {
    InputError(format!(
        "--out {}: cannot create {}: {e}",
        out.display(),
        what.display()
    ))
    .into()
}

/// Builds the directory beside `out` and renames it into place; false if another process won.
fn init_by_rename(study: &Study, out: &Path) -> Result<bool> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => Path::new(".").to_path_buf(),
    };
    std::fs::create_dir_all(&parent).map_err(|e| cannot_create(out, &parent, e))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    // Unique per call, not only per process (threads of one process may race too).
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = parent.join(format!(".{name}.tether-init.{}.{call}", Owner::me().tag()));
    let built = build(study, &tmp);
    let res = built.and_then(|()| match std::fs::rename(&tmp, out) {
        Ok(()) => Ok(true),
        Err(_) if out.join("study.toml").exists() => Ok(false),
        Err(e) => Err(cannot_create(out, out, e)),
    });
    if tmp.exists() {
        let _ = std::fs::remove_dir_all(&tmp); // ours alone: built just now under a unique name
    }
    res
}

fn build(study: &Study, dir: &Path) -> Result<()> {
    std::fs::create_dir(dir).map_err(|e| cannot_create(dir, dir, e))?;
    super::layout::write_synced(&dir.join("study.toml"), study.study_toml().as_bytes())?;
    Layout::new(dir)
        .create_subdirs()
        .map_err(|e| cannot_create(dir, dir, e))
}

/// `--force` into a directory that keeps files not written by a study.
fn init_in_place(study: &Study, out: &Path) -> Result<Layout> {
    let layout = Layout::new(out);
    layout
        .create_subdirs()
        .map_err(|e| cannot_create(out, out, e))?;
    super::layout::publish(
        &layout,
        "study.toml",
        &layout.study_toml(),
        study.study_toml().as_bytes(),
    )?;
    Ok(layout)
}

/// Why two specs of the same design cannot share a directory, in plain words, where the
/// difference is one users make on purpose: a resized Latin hypercube, a changed table file, a
/// resized Monte Carlo or Sobol' study. Empty otherwise.
fn why_different(old: &Study, new: &Study) -> String {
    let (n0, n1) = (old.replicates(), new.replicates());
    let resized = old.design() == new.design() && n0 != n1;
    match new.design() {
        Design::LatinHypercube if resized => format!(
            ". It is a Latin hypercube of {n0} replicates and this one has {n1}: a Latin hypercube puts one point in each of N equal-probability strata, so a new count moves every stratum and none of the old rows belongs to the new design. An LHS study cannot be extended or resized; run the new count as a new study"
        ),
        Design::Table => match (old.table().and_then(|t| t.sha256.as_deref()), new.table().and_then(|t| t.sha256.as_deref())) {
            (Some(a), Some(b)) if a != b => format!(
                ". The table file changed (sha256 {} then, {} now): a table study's rows are its design and cannot be extended; run the new table as a new study",
                &a[..16.min(a.len())],
                &b[..16.min(b.len())]
            ),
            _ => String::new(),
        },
        Design::MonteCarlo | Design::Sobol if resized && old.scramblings() == new.scramblings() => format!(
            ". It has {n0} replicates and this one {n1}: the first rows of a {} study do not depend on the count, but a directory holds one spec; run the new count into a new --out (its first {} replicates per cell repeat these rows)",
            new.design().as_str(),
            n0.min(n1)
        ),
        _ => String::new(),
    }
}

fn join(study: &Study, out: &Path, resume: bool) -> Result<Layout> {
    let shown = out.display();
    let old = super::exec::existing_study(out).map_err(|e| {
        InputError(format!(
            "--out {shown}: its study.toml cannot be read ({e:#}): use another --out, or --force to replace it"
        ))
    })?;
    let Some(old) = old else {
        return Err(InputError(format!("--out {shown}: its study.toml vanished")).into());
    };
    if old.hash() != study.hash() {
        return Err(InputError(format!(
            "--out {shown}: holds another study: it was started from a different spec (`{}`, spec sha256 {}; this spec: {}){}: use another --out, or --force to replace it",
            old.name(),
            &old.hash()[..16],
            &study.hash()[..16],
            why_different(&old, study)
        ))
        .into());
    }
    let layout = Layout::new(out);
    layout
        .create_subdirs()
        .map_err(|e| cannot_create(out, out, e))?;
    let probe = layout.tmp().join(format!("{}.probe", Owner::me().tag()));
    std::fs::write(&probe, b"")
        .map_err(|e| InputError(format!("--out {shown}: not writable: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    let check = if resume {
        Check::Checksums
    } else {
        Check::Sizes
    };
    refuse_problems(&scan(out, check)?)?;
    Ok(layout)
}

/// `--force`: removes what a study wrote, refusing while another worker is live.
fn force_clear(out: &Path) -> Result<()> {
    let layout = Layout::new(out);
    for (p, path) in files(&layout, "leases", "lease") {
        if let lease::State::Live(l, age) = lease::state_of(&path, lease::timeout()) {
            if !lease::held(&layout, p) {
                return Err(InputError(format!(
                    "--force refused: {} holds a live lease on part {p} of {} (heartbeat {:.0} s ago): stop that worker first, or wait until its lease is stale ({:.0} s)",
                    l.map_or("a worker".into(), |l| l.owner.display()),
                    out.display(),
                    age.as_secs_f64(),
                    lease::timeout().as_secs_f64()
                ))
                .into());
            }
        }
    }
    let mut kept = Vec::new();
    for (sub, ext) in [
        ("cases", "parquet"),
        ("trajectories", "parquet"),
        ("parts", "json"),
        ("leases", "lease"),
        ("journal", "jnl"),
    ] {
        for (_, path) in files(&layout, sub, ext) {
            if ours(sub, &path) {
                remove(&path)?;
            }
        }
    }
    for dir in ["runs", ".tmp"] {
        for e in std::fs::read_dir(layout.sub(dir))
            .into_iter()
            .flatten()
            .flatten()
        {
            if ours(dir, &e.path()) {
                remove(&e.path())?;
            }
        }
    }
    for top in ["study.toml", "manifest.json", "stop.json"] {
        let p = out.join(top);
        if p.exists() && ours(top, &p) {
            remove(&p)?;
        }
    }
    for sub in SUBDIRS {
        let d = layout.sub(sub);
        if d.is_dir() && std::fs::remove_dir(&d).is_err() {
            kept.push(d.display().to_string());
        }
    }
    if !kept.is_empty() {
        eprintln!(
            "--force: kept files this program did not write, in {}",
            kept.join(", ")
        );
    }
    Ok(())
}

fn remove(path: &Path) -> Result<()> {
    std::fs::remove_file(path).with_context(|| format!("{}: cannot remove", path.display()))
}

/// The part files (by name) of a subfolder.
fn files(layout: &Layout, sub: &str, ext: &str) -> Vec<(u64, std::path::PathBuf)> {
    std::fs::read_dir(layout.sub(sub))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            parse_part_file(&name, ext).map(|p| (p, e.path()))
        })
        .collect()
}

/// True when `path` (in folder `kind`) was written by this program, judged by its content.
fn ours(kind: &str, path: &Path) -> bool {
    let text = || std::fs::read_to_string(path).unwrap_or_default();
    let json = || serde_json::from_str::<serde_json::Value>(&text()).ok();
    match kind {
        "cases" | "trajectories" => {
            super::integrity::footer(path).is_ok_and(|m| m.contains_key("tether.spec_sha256"))
        }
        "parts" => json().is_some_and(|v| v["format"] == "tether-part/1"),
        "leases" => serde_json::from_str::<lease::Lease>(&text()).is_ok(),
        "journal" => std::fs::read(path).is_ok_and(|b| b.is_empty() || b.starts_with(b"TJR1")),
        "runs" => json().is_some_and(|v| v.get("cases_run").is_some()),
        ".tmp" => {
            let n = path.file_name().map(|n| n.to_string_lossy().to_string());
            n.is_some_and(|n| {
                let f: Vec<&str> = n.splitn(4, '.').collect();
                f.len() == 4 && f[1].bytes().all(|b| b.is_ascii_digit()) && f[2].len() == 16
            })
        }
        "manifest.json" => json().is_some_and(|v| {
            v["format"]
                .as_str()
                .is_some_and(|f| f.starts_with("tether-study/"))
        }),
        "stop.json" => json().is_some_and(|v| v["format"] == "tether-stop/1"),
        "study.toml" => {
            let t = text();
            t.contains("# tether study `") && t.contains("# spec sha256 ")
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Many processes (here threads) preparing one new directory at once all succeed: one
    /// creates it, every other joins it; none refuses it as foreign.
    #[test]
    fn simultaneous_starts_all_create_or_join() {
        let spec = "[study]\nname = \"race\"\nseed = 1\ncases = 4\n\
                    [sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.2, hi = 0.0 }\n";
        let study = Study::from_text(spec, "test", None, "race").unwrap();
        let dir = tempfile::tempdir().unwrap();
        for round in 0..40 {
            let out = dir.path().join(format!("d{round}"));
            let results: Vec<Result<Joined>> = std::thread::scope(|sc| {
                let handles: Vec<_> = (0..8)
                    .map(|_| sc.spawn(|| prepare(&study, &out, false, false).map(|(_, j)| j)))
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            let created = results
                .iter()
                .filter(|r| matches!(r, Ok(Joined::Created)))
                .count();
            for r in &results {
                assert!(r.is_ok(), "round {round}: {:#}", r.as_ref().unwrap_err());
            }
            assert_eq!(created, 1, "round {round}: {results:?}");
        }
    }
}
