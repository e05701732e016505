//! `manifest.json` and `runs/*.json`: provenance and a snapshot of the dataset's state.
//!
//! The manifest holds only what was true when it was written (`written_utc`): counts come from
//! the part records on disk, the status from those counts and the leases (`complete`; `running`
//! while a worker holds a live lease; else `interrupted`), the run history from `runs/`, one file
//! per invocation that ended (each written by its own process, so concurrent workers never lose
//! each other's records; a run killed by SIGKILL leaves none — its rows are in the journal).
//! Any worker may rewrite the manifest; a writer checks again after publishing and rewrites
//! while the dataset moved on meanwhile ([`refresh`]), so the last manifest standing is never
//! older than the last part or the last run record. If it cannot be written (disk full) the old one
//! is removed rather than left stale; `tether study status` is always the authority. A study
//! that stopped early (see `stop`) is `complete` with its parts 0 … p and carries the stop
//! record: m cases of the planned `cases_total`, and the targets' half-widths.

use super::exec::Shard;
use super::integrity::{scan, Check};
use super::layout::{publish, Layout, Owner};
use super::spec::Study;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::SystemTime;

/// One invocation of `tether study run` that ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// Start (UTC).
    pub started_utc: String,
    /// End (UTC).
    pub finished_utc: String,
    /// Host name.
    pub host: String,
    /// Process id.
    pub pid: u32,
    /// Worker threads.
    pub threads: usize,
    /// Static shard, if any.
    pub shard: Option<Shard>,
    /// Parts this invocation published.
    pub parts_written: u64,
    /// Cases this invocation ran.
    pub cases_run: u64,
    /// Wall time [s].
    pub wall_s: f64,
    /// Cases per second.
    pub cases_per_s: f64,
    /// `complete` (nothing left for it to do), `interrupted` (signal) or `error`.
    pub status: String,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Format tag.
    pub format: String,
    /// Engine and version of the writer.
    pub engine: String,
    /// Git revision of the writer's build.
    pub git_revision: String,
    /// Study name.
    pub study: String,
    /// The question it answers.
    pub description: String,
    /// SHA-256 of the canonical spec (`study.toml` below its header).
    pub spec_sha256: String,
    /// Study seed.
    pub seed: u64,
    /// Design.
    pub design: String,
    /// Cases of the whole study.
    pub cases_total: u64,
    /// Sweep cells.
    pub cells: u64,
    /// Replicates per cell.
    pub replicates: u64,
    /// Cases per part.
    pub cases_per_part: u64,
    /// Parts of the whole study.
    pub parts_total: u64,
    /// Finished parts on disk.
    pub parts_on_disk: u64,
    /// Cases on disk.
    pub cases_on_disk: u64,
    /// Rows on disk by outcome.
    pub outcomes: BTreeMap<String, u64>,
    /// Rows whose tension went slack.
    pub slack_cases: u64,
    /// Parts held by a live lease when written.
    pub parts_in_progress: u64,
    /// Files that fail the dataset checks (see `tether study status`).
    pub problems: u64,
    /// `complete`, `running` or `interrupted`.
    pub status: String,
    /// Where a study with a stop rule stopped (m = `stopped.cases` of `cases_total` planned)
    /// and why; absent while it has not (complete without it: the planned count was run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<super::stop::StopRecord>,
    /// When this snapshot was taken (UTC).
    pub written_utc: String,
    /// Every run that ended, oldest first.
    pub runs: Vec<RunRecord>,
}

/// RFC 3339 UTC time of `t` (seconds precision).
pub fn utc(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (H. Hinnant).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// The manifest of the dataset as it is on disk now.
pub fn snapshot(layout: &Layout) -> Result<Manifest> {
    let s = scan(&layout.root, Check::Sizes)?;
    let study: &Study = &s.study;
    let mut outcomes = BTreeMap::new();
    for p in &s.parts {
        for (k, v) in &p.outcomes {
            *outcomes.entry(k.clone()).or_insert(0) += v;
        }
    }
    let live = s.leases.iter().filter(|l| l.stale.is_none()).count() as u64;
    let status = if s.complete() {
        "complete"
    } else if live > 0 {
        "running"
    } else {
        "interrupted"
    };
    Ok(Manifest {
        format: "tether-study/2".into(),
        engine: super::dataset::engine(),
        git_revision: super::dataset::git_revision(),
        study: study.name().into(),
        description: study.description().into(),
        spec_sha256: study.hash().into(),
        seed: study.seed(),
        design: study.design().as_str().into(),
        cases_total: study.total(),
        cells: study.cells(),
        replicates: study.replicates(),
        cases_per_part: study.cases_per_part(),
        parts_total: study.parts(),
        parts_on_disk: s.parts.len() as u64,
        cases_on_disk: s.rows(),
        outcomes,
        slack_cases: s.parts.iter().map(|p| p.slack).sum(),
        parts_in_progress: live,
        problems: s.problems.len() as u64,
        status: status.into(),
        stopped: s.stopped.clone(),
        written_utc: utc(SystemTime::now()),
        runs: runs(layout)?,
    })
}

fn runs(layout: &Layout) -> Result<Vec<RunRecord>> {
    let dir = layout.sub("runs");
    let mut out: Vec<RunRecord> = Vec::new();
    let rd = match std::fs::read_dir(&dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot list", dir.display())),
    };
    for e in rd.flatten() {
        if let Some(r) = std::fs::read_to_string(e.path())
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
        {
            out.push(r);
        }
    }
    out.sort_by(|a, b| (&a.started_utc, a.pid).cmp(&(&b.started_utc, b.pid)));
    Ok(out)
}

/// Writes this process's run record to `runs/`.
pub fn write_run(layout: &Layout, r: &RunRecord) -> Result<()> {
    let name = format!(
        "{}-{}.json",
        r.started_utc.replace(':', ""),
        Owner::me().tag()
    );
    let text = serde_json::to_string_pretty(r)? + "\n";
    publish(
        layout,
        "run record",
        &layout.sub("runs").join(name),
        text.as_bytes(),
    )
}

/// Most snapshots one [`refresh`] publishes while the dataset keeps changing under it (other
/// workers still running publish their own when they end).
const REFRESH_ROUNDS: usize = 4;

/// Writes a fresh snapshot to `manifest.json` (see the module doc); returns it. After
/// publishing it looks again and publishes again while the dataset has moved on: a worker
/// that took its snapshot before another's and published it after would otherwise leave the
/// older one standing (eight workers ending together: one run record missing from `runs`).
/// The last writer always makes that check, so the manifest left is the state after the
/// last run record and the last part.
pub fn refresh(layout: &Layout) -> Result<Manifest> {
    let res = (|| {
        let mut m = snapshot(layout)?;
        for _ in 0..REFRESH_ROUNDS {
            write(layout, &m)?;
            let again = snapshot(layout)?;
            if same_state(&again, &m)? {
                break;
            }
            m = again;
        }
        Ok(m)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(layout.manifest());
    }
    res
}

/// True when two snapshots differ at most in when they were taken (`written_utc`).
fn same_state(a: &Manifest, b: &Manifest) -> Result<bool> {
    let strip = |m: &Manifest| -> Result<serde_json::Value> {
        let mut v = serde_json::to_value(m)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("written_utc");
        }
        Ok(v)
    };
    Ok(strip(a)? == strip(b)?)
}

fn write(layout: &Layout, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m)? + "\n";
    publish(layout, "manifest", &layout.manifest(), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_formats() {
        assert_eq!(utc(SystemTime::UNIX_EPOCH), "1970-01-01T00:00:00Z");
        assert_eq!(
            utc(SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(951_782_400 + 3661)),
            "2000-02-29T01:01:01Z"
        );
    }
}
