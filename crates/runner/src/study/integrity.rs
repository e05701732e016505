//! The dataset checks itself. Every finished part has a record `parts/part-N.json` written just
//! before its files are published: spec hash, part number, case ids, row count, outcome counts
//! and the SHA-256 and size of its case and trajectory files. [`scan`] compares what is on disk
//! with `study.toml` and these records and lists every problem — a file that is not a part, a
//! part beyond the study's last, a part written by another spec, a copy under another number, a
//! wrong row count, a size or checksum that differs (bit rot, truncation, an edit) — naming the
//! file and what to do. [`open_verified`] is what every reader calls (resume, summarize, rerun,
//! merge): it refuses an inconsistent dataset (exit 2) and an incomplete one (exit 3) unless
//! incompleteness is allowed.

use super::dataset;
use super::exec::existing_study;
use super::layout::{parse_part_file, sha256_file, Layout};
use super::lease;
use super::spec::Study;
use crate::{Incomplete, InputError};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The record of a finished part (`parts/part-N.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartRecord {
    /// Format tag.
    pub format: String,
    /// Study name.
    pub study: String,
    /// SHA-256 of the canonical spec.
    pub spec_sha256: String,
    /// Part number.
    pub part: u64,
    /// Case ids [first, end).
    pub case_ids: [u64; 2],
    /// Rows of the case file.
    pub rows: u64,
    /// Rows by outcome.
    pub outcomes: BTreeMap<String, u64>,
    /// Rows whose tension went slack.
    pub slack: u64,
    /// SHA-256 of `cases/part-N.parquet`.
    pub cases_sha256: String,
    /// Its size [bytes].
    pub cases_bytes: u64,
    /// SHA-256 of `trajectories/part-N.parquet` (None: the part retained no trajectory).
    pub trajectories_sha256: Option<String>,
    /// Its size [bytes].
    pub trajectories_bytes: Option<u64>,
}

/// How thoroughly files are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// Records, names, spec hashes, case ids, row counts and sizes (no file is read whole).
    Sizes,
    /// Also the SHA-256 of every file.
    Checksums,
}

/// Something wrong with a file of the dataset.
#[derive(Debug, Clone, Serialize)]
pub struct Problem {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    pub what: String,
    /// What to do.
    pub fix: String,
}

/// A lease found in `leases/`.
#[derive(Debug, Clone, Serialize)]
pub struct LeaseInfo {
    /// Part.
    pub part: u64,
    /// `host:pid` of the holder (unknown if the file is unreadable).
    pub holder: String,
    /// Live, or why it is stale.
    pub stale: Option<String>,
    /// Age of the heartbeat [s] (live leases).
    pub heartbeat_age_s: Option<f64>,
}

/// What [`scan`] found.
#[derive(Debug)]
pub struct Scan {
    /// The dataset directory.
    pub layout: Layout,
    /// Its study.
    pub study: Study,
    /// Finished parts that passed the checks, in part order.
    pub parts: Vec<PartRecord>,
    /// Parts of the study not on disk.
    pub missing: u64,
    /// The first few of them.
    pub missing_first: Vec<u64>,
    /// Inconsistencies.
    pub problems: Vec<Problem>,
    /// Leases (parts in progress or abandoned).
    pub leases: Vec<LeaseInfo>,
    /// Journals of parts in progress: (part, bytes).
    pub journals: Vec<(u64, u64)>,
    /// Where the study stopped (`stop.json`): parts beyond its last part are not expected.
    pub stopped: Option<super::stop::StopRecord>,
}

/// A dataset that passed [`open_verified`].
pub type VerifiedDataset = Scan;

impl Scan {
    /// Rows of the finished parts.
    pub fn rows(&self) -> u64 {
        self.parts.iter().map(|p| p.rows).sum()
    }
    /// True when every part is on disk and nothing is inconsistent.
    pub fn complete(&self) -> bool {
        self.missing == 0 && self.problems.is_empty()
    }
    /// SHA-256 over the parts' file checksums in part order: equal for two datasets exactly
    /// when their part files are byte-identical.
    pub fn content_sha256(&self) -> String {
        let mut s = String::new();
        for p in &self.parts {
            s.push_str(&format!(
                "{} {} {}\n",
                p.part,
                p.cases_sha256,
                p.trajectories_sha256.as_deref().unwrap_or("-")
            ));
        }
        super::layout::sha256(s.as_bytes())
    }
    /// The cases file of each finished part.
    pub fn case_files(&self) -> Vec<(u64, PathBuf)> {
        self.parts
            .iter()
            .map(|p| (p.part, self.layout.cases(p.part)))
            .collect()
    }
}

/// Reads `DIR/study.toml` (InputError if there is none).
pub fn read_study(dir: &Path) -> Result<Study> {
    if !dir.is_dir() {
        return Err(InputError(format!("{}: not a directory", dir.display())).into());
    }
    existing_study(dir)
        .map_err(|e| InputError(format!("{}: {e:#}", dir.display())))?
        .ok_or_else(|| {
            InputError(format!(
                "{}: no study.toml: not a study dataset",
                dir.display()
            ))
            .into()
        })
}

/// Checks the dataset in `dir`.
pub fn scan(dir: &Path, check: Check) -> Result<Scan> {
    let study = read_study(dir)?;
    let layout = Layout::new(dir);
    let mut problems = Vec::new();
    let mut parts = Vec::new();
    for (name, path) in entries(&layout.sub("cases"))? {
        match classify(&study, &name) {
            Err(p) => problems.push(problem(&path, p.0, p.1)),
            Ok(p) => match check_part(&layout, &study, p, check) {
                Ok(rec) => parts.push(rec),
                Err(pr) => problems.push(pr),
            },
        }
    }
    check_folder(
        &layout,
        &study,
        "trajectories",
        "parquet",
        &parts,
        &mut problems,
    )?;
    check_folder(&layout, &study, "parts", "json", &parts, &mut problems)?;
    parts.sort_by_key(|r| r.part);
    let stopped = stop_record(&layout, &study, &mut parts, &mut problems);
    let expected = stopped.as_ref().map_or(study.parts(), |r| r.last_part + 1);
    let (missing, missing_first) = gaps(expected, &parts);
    Ok(Scan {
        stopped,
        leases: leases(&layout)?,
        journals: journals(&layout)?,
        layout,
        study,
        parts,
        missing,
        missing_first,
        problems,
    })
}

/// The dataset in `dir`, fully checked (checksums): refused if inconsistent (exit 2) or, unless
/// `allow_incomplete`, if parts are missing (exit 3).
pub fn open_verified(dir: &Path, allow_incomplete: bool) -> Result<VerifiedDataset> {
    let s = scan(dir, Check::Checksums)?;
    refuse_problems(&s)?;
    if s.missing > 0 && !allow_incomplete {
        return Err(Incomplete(format!(
            "{}: incomplete: {} of {} parts ({} of {} cases) on disk, missing parts {}: finish it with `tether study run {}/study.toml --out {}` (or pass --allow-incomplete)",
            dir.display(),
            s.parts.len(),
            s.study.parts(),
            s.rows(),
            s.study.total(),
            preview(&s.missing_first, s.missing),
            dir.display(),
            dir.display()
        ))
        .into());
    }
    Ok(s)
}

/// An InputError naming every problem of the scan (if any).
pub fn refuse_problems(s: &Scan) -> Result<()> {
    if s.problems.is_empty() {
        return Ok(());
    }
    let mut msg = format!(
        "{}: inconsistent dataset ({} problem(s)):",
        s.layout.root.display(),
        s.problems.len()
    );
    for p in s.problems.iter().take(10) {
        msg.push_str(&format!("\n  {}: {}; {}", p.path.display(), p.what, p.fix));
    }
    if s.problems.len() > 10 {
        msg.push_str(&format!("\n  … and {} more", s.problems.len() - 10));
    }
    Err(InputError(msg).into())
}

/// `3, 4, 9 …` for the first missing parts.
pub fn preview(first: &[u64], total: u64) -> String {
    let mut s: Vec<String> = first.iter().map(|p| p.to_string()).collect();
    if total > first.len() as u64 {
        s.push("…".into());
    }
    s.join(", ")
}

fn problem(path: &Path, what: String, fix: String) -> Problem {
    Problem {
        path: path.to_path_buf(),
        what,
        fix,
    }
}

/// The entries of a folder, sorted by name (none if it does not exist).
fn entries(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot list", dir.display())),
    };
    let mut out = Vec::new();
    for e in rd {
        let e = e.with_context(|| format!("{}: cannot list", dir.display()))?;
        out.push((e.file_name().to_string_lossy().to_string(), e.path()));
    }
    out.sort();
    Ok(out)
}

const REMOVE: &str = "move it out of the dataset";

/// The part number of a file of `cases/`, or why it is not one of this study's parts.
fn classify(study: &Study, name: &str) -> Result<u64, (String, String)> {
    let Some(p) = parse_part_file(name, "parquet") else {
        return Err((
            "foreign file: not a part file of a study".into(),
            REMOVE.into(),
        ));
    };
    if p >= study.parts() {
        return Err((
            format!(
                "extra part: study `{}` has parts 0 to {} only",
                study.name(),
                study.parts().saturating_sub(1)
            ),
            format!("{REMOVE} (a copy under another number?)"),
        ));
    }
    Ok(p)
}

fn check_part(layout: &Layout, study: &Study, p: u64, check: Check) -> Result<PartRecord, Problem> {
    let path = layout.cases(p);
    let bad = |what: String, fix: &str| problem(&path, what, fix.to_string());
    let rerun = "remove it and finish the study with `tether study run … --resume` (the part is recomputed)";
    let meta =
        footer(&path).map_err(|e| bad(format!("not a readable Parquet file ({e:#})"), rerun))?;
    let get = |k: &str| meta.get(k).map(String::as_str).unwrap_or("");
    if get("tether.spec_sha256") != study.hash() {
        return Err(bad(
            format!(
                "foreign part: written by another spec (sha256 {}…; this study: {}…)",
                get("tether.spec_sha256").get(..12).unwrap_or("none"),
                &study.hash()[..12]
            ),
            REMOVE,
        ));
    }
    if get("tether.part") != p.to_string() {
        return Err(bad(
            format!(
                "duplicate part: holds part {} (case ids {}), not part {p}",
                get("tether.part"),
                get("tether.case_ids")
            ),
            &format!("{REMOVE} (a copy under another number)"),
        ));
    }
    let rec_path = layout.record(p);
    let rec: PartRecord = std::fs::read_to_string(&rec_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            bad(
                format!(
                    "no valid part record {}: not written by a run of this directory",
                    rec_path.display()
                ),
                "remove it (it is recomputed), or combine datasets with `tether study merge`",
            )
        })?;
    let range = study.part_range(p);
    if rec.spec_sha256 != study.hash() || rec.part != p || rec.case_ids != [range.start, range.end]
    {
        return Err(bad(
            format!(
                "its record {} belongs to another part or spec",
                rec_path.display()
            ),
            rerun,
        ));
    }
    if rec.rows != range.end - range.start {
        return Err(bad(
            format!(
                "{} rows recorded, {} expected",
                rec.rows,
                range.end - range.start
            ),
            rerun,
        ));
    }
    verify_file(&path, &rec.cases_sha256, rec.cases_bytes, check).map_err(|w| bad(w, rerun))?;
    if let (Some(sha), Some(n)) = (&rec.trajectories_sha256, rec.trajectories_bytes) {
        let t = layout.trajectories(p);
        verify_file(&t, sha, n, check).map_err(|w| problem(&t, w, rerun.into()))?;
    }
    Ok(rec)
}

/// Compares a file with its recorded size (and checksum).
fn verify_file(path: &Path, sha: &str, bytes: u64, check: Check) -> Result<(), String> {
    let size = std::fs::metadata(path)
        .map_err(|e| format!("cannot be read ({e})"))?
        .len();
    if size != bytes {
        return Err(format!(
            "{size} bytes, {bytes} recorded when it was written: truncated or corrupt"
        ));
    }
    if check == Check::Checksums {
        let (got, _) = sha256_file(path).map_err(|e| format!("{e:#}"))?;
        if got != sha {
            return Err(format!(
                "content checksum differs from the one recorded when it was written (sha256 {}…, recorded {}…): the file is corrupt",
                &got[..12],
                sha.get(..12).unwrap_or("")
            ));
        }
    }
    Ok(())
}

/// The key-value metadata of a Parquet file's footer.
pub fn footer(path: &Path) -> Result<BTreeMap<String, String>> {
    let f = std::fs::File::open(path)?;
    let b = super::dataset::guarded(&path.display().to_string(), || {
        Ok(parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)?)
    })?;
    Ok(b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default())
}

/// Checks `trajectories/` or `parts/`: only part files of this study's parts; a trajectory file
/// of a finished part must be the recorded one (checked with the part).
fn check_folder(
    layout: &Layout,
    study: &Study,
    folder: &str,
    ext: &str,
    done: &[PartRecord],
    problems: &mut Vec<Problem>,
) -> Result<()> {
    for (name, path) in entries(&layout.sub(folder))? {
        match parse_part_file(&name, ext) {
            Some(p) if p < study.parts() => {
                let finished = done.iter().find(|r| r.part == p);
                if folder == "trajectories"
                    && finished.is_some_and(|r| r.trajectories_sha256.is_none())
                {
                    problems.push(problem(
                        &path,
                        "extra trajectory file: its part's record lists none".into(),
                        REMOVE.into(),
                    ));
                }
            }
            _ => problems.push(problem(
                &path,
                format!("foreign file in {folder}/: not a part file of this study"),
                REMOVE.into(),
            )),
        }
    }
    Ok(())
}

/// The stop record, if valid; finished parts beyond it are taken out of `parts` as problems
/// (a worker removes them; they exist only between a stop and its clean-up).
fn stop_record(
    layout: &Layout,
    study: &Study,
    parts: &mut Vec<PartRecord>,
    problems: &mut Vec<Problem>,
) -> Option<super::stop::StopRecord> {
    let rec = match super::stop::read_record(layout, study) {
        Ok(r) => r?,
        Err(e) => {
            problems.push(problem(&layout.stop(), format!("{e:#}"), REMOVE.into()));
            return None;
        }
    };
    for r in parts.iter().filter(|r| r.part > rec.last_part) {
        problems.push(problem(
            &layout.cases(r.part),
            format!(
                "beyond the stop after part {} ({} cases)",
                rec.last_part, rec.cases
            ),
            "run `tether study run` into the directory once more (it removes it), or remove it"
                .into(),
        ));
    }
    parts.retain(|r| r.part <= rec.last_part);
    Some(rec)
}

/// Count and first few of the parts not on disk (of the first `expected`).
fn gaps(expected: u64, parts: &[PartRecord]) -> (u64, Vec<u64>) {
    let missing = expected - parts.len() as u64;
    let mut first = Vec::new();
    let mut expect = 0;
    for r in parts.iter().map(|r| r.part).chain([expected]) {
        while expect < r && first.len() < 10 {
            first.push(expect);
            expect += 1;
        }
        expect = r + 1;
        if first.len() >= 10 {
            break;
        }
    }
    (missing, first)
}

fn leases(layout: &Layout) -> Result<Vec<LeaseInfo>> {
    let mut out = Vec::new();
    for (name, path) in entries(&layout.sub("leases"))? {
        let Some(part) = parse_part_file(&name, "lease") else {
            continue;
        };
        let (holder, stale, age) = match lease::state_of(&path, lease::timeout()) {
            lease::State::Free => continue,
            lease::State::Live(l, age) => (l, None, Some(age.as_secs_f64())),
            lease::State::Stale(l, why) => (l, Some(why), None),
        };
        out.push(LeaseInfo {
            part,
            holder: holder.map_or("unknown".into(), |l| l.owner.display()),
            stale,
            heartbeat_age_s: age,
        });
    }
    Ok(out)
}

fn journals(layout: &Layout) -> Result<Vec<(u64, u64)>> {
    let mut out = Vec::new();
    for (name, path) in entries(&layout.sub("journal"))? {
        if let Some(p) = parse_part_file(&name, "jnl") {
            out.push((p, std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0)));
        }
    }
    Ok(out)
}

/// The record of a part about to be published (its files already written to bytes).
pub fn record(
    study: &Study,
    p: u64,
    cases: &[u8],
    traj: Option<&[u8]>,
    batch: &arrow_array::RecordBatch,
) -> PartRecord {
    let r = study.part_range(p);
    let (outcomes, slack) = tally(batch);
    PartRecord {
        format: "tether-part/1".into(),
        study: study.name().into(),
        spec_sha256: study.hash().into(),
        part: p,
        case_ids: [r.start, r.end],
        rows: batch.num_rows() as u64,
        outcomes,
        slack,
        cases_sha256: super::layout::sha256(cases),
        cases_bytes: cases.len() as u64,
        trajectories_sha256: traj.map(super::layout::sha256),
        trajectories_bytes: traj.map(|t| t.len() as u64),
    }
}

/// Rows by outcome and slack rows of a cases batch.
fn tally(b: &arrow_array::RecordBatch) -> (BTreeMap<String, u64>, u64) {
    let mut by = BTreeMap::new();
    let mut slack = 0;
    let schema = b.schema();
    let (o, s) = (
        schema.index_of("outcome").ok(),
        schema.index_of("slack").ok(),
    );
    for i in 0..b.num_rows() {
        if let Some(dataset::Cell::S(v)) = o.map(|o| dataset::cell(b.column(o).as_ref(), i)) {
            *by.entry(v).or_insert(0) += 1;
        }
        if s.map(|s| dataset::cell(b.column(s).as_ref(), i)) == Some(dataset::Cell::B(true)) {
            slack += 1;
        }
    }
    (by, slack)
}
