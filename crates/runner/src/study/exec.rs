//! `tether study run`: prepares the output directory (refusing another study's directory or a
//! changed spec), fans the pending cases out over a rayon pool (workers take case ids in order
//! from a shared counter, so only about one part per thread is open at a time and memory stays
//! bounded), streams finished cases to a single writer thread that publishes each part as soon as
//! all its cases are done, shows progress, and stops cleanly on Ctrl-C / SIGTERM.
//!
//! Exactly-once after any interruption: a part file is renamed into `cases/` only when complete,
//! its contents depend on the spec alone, and `--resume` re-runs every part of the shard whose
//! file is missing. A part's trajectory file is published before its case file.

use super::dataset::{self, CaseRow};
use super::spec::Study;
use crate::InputError;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Instant, SystemTime};
use tether_core::{RunOptions, Trajectory};

/// A deterministic subset of the parts: part p belongs to shard `p mod count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based index.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(s: &str, origin: &str) -> Result<Shard> {
        let err = || {
            InputError(format!(
                "{origin} `{s}`: expected I/N with 0 <= I < N, e.g. 0/4"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| err())?,
            n.trim().parse().map_err(|_| err())?,
        );
        if count == 0 || index >= count {
            return Err(err().into());
        }
        Ok(Shard { index, count })
    }

    /// From `--shard`, else `SLURM_ARRAY_TASK_ID`/`SLURM_ARRAY_TASK_COUNT` (index taken relative
    /// to `SLURM_ARRAY_TASK_MIN` and `SLURM_ARRAY_TASK_STEP`), else `JOB_COMPLETION_INDEX` with
    /// the count in `TETHER_SHARD_COUNT` (Kubernetes does not export it).
    pub fn resolve(
        arg: Option<&str>,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Option<Shard>> {
        if let Some(a) = arg {
            return Shard::parse(a, "--shard").map(Some);
        }
        let num = |k: &str| -> Result<Option<u64>> {
            match env(k) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    InputError(format!(
                        "environment {k}={v:?}: expected a non-negative integer"
                    ))
                    .into()
                }),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                InputError("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into())
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let index = id.checked_sub(min).map(|d| d / step).ok_or_else(|| {
                InputError(format!(
                    "SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}"
                ))
            })?;
            return Shard::parse(&format!("{index}/{count}"), "SLURM array task").map(Some);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("TETHER_SHARD_COUNT")?.ok_or_else(|| {
                InputError(
                    "JOB_COMPLETION_INDEX is set: set TETHER_SHARD_COUNT to the Job's completions"
                        .into(),
                )
            })?;
            return Shard::parse(&format!("{index}/{count}"), "JOB_COMPLETION_INDEX").map(Some);
        }
        Ok(None)
    }

    /// True when part `p` belongs to this shard.
    pub fn owns(&self, p: u64) -> bool {
        p % self.count == self.index
    }

    fn tag(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// Options of `tether study run`.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads.
    pub threads: usize,
    /// Shard, if any.
    pub shard: Option<Shard>,
    /// Finish an interrupted run.
    pub resume: bool,
    /// Replace an existing directory.
    pub force: bool,
    /// No progress, no summary.
    pub quiet: bool,
}

/// One run (invocation) recorded in the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// Start (UTC).
    pub started_utc: String,
    /// End (UTC).
    pub finished_utc: Option<String>,
    /// Worker threads.
    pub threads: usize,
    /// Cases run by this invocation.
    pub cases_run: u64,
    /// Wall time [s].
    pub wall_s: f64,
    /// Cases per second.
    pub cases_per_s: f64,
    /// `running`, `complete`, `interrupted` or `error`.
    pub status: String,
}

/// `manifest.json`: provenance and counts of a dataset (or of one shard of it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Format tag.
    pub format: String,
    /// Engine and version.
    pub engine: String,
    /// Git revision of the build.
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
    /// Shard (null: the whole study).
    pub shard: Option<Shard>,
    /// Cases of this shard.
    pub cases_in_shard: u64,
    /// Cases of this shard on disk.
    pub cases_on_disk: u64,
    /// Count of rows by outcome (this shard, on disk).
    pub outcomes: BTreeMap<String, u64>,
    /// Rows whose tension went slack.
    pub slack_cases: u64,
    /// `running`, `complete`, `interrupted` or `error`.
    pub status: String,
    /// First start (UTC).
    pub started_utc: String,
    /// Last end (UTC).
    pub finished_utc: Option<String>,
    /// Every invocation, oldest first.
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

fn manifest_name(shard: Option<Shard>) -> String {
    match shard {
        None => "manifest.json".into(),
        Some(s) => format!("manifest-{}.json", s.tag()),
    }
}

/// Result of one case: its row and the retained time history.
pub struct CaseResult {
    /// The row.
    pub row: CaseRow,
    /// Retained trajectory.
    pub traj: Option<Trajectory>,
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".into()
    }
}

/// Runs case `id` of a study; `force_traj` records its history whatever the retention policy.
/// Panics are caught: the case becomes a `failed` row.
pub fn run_case(study: &Study, id: u64, force_traj: bool) -> CaseResult {
    let inputs = study.case(id);
    let record = force_traj || study.retention().record(id);
    let opts = RunOptions {
        sample_interval_s: record.then(|| study.sample_interval_s()),
        wall_limit_s: study.wall_limit_s(),
    };
    let (summary, traj, error) = match &inputs.params {
        Err(e) => (None, None, Some(format!("invalid parameters: {e}"))),
        Ok(p) => match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            tether_core::simulate(p, &opts)
        })) {
            Ok(Ok((s, t))) => {
                let e = s.error.clone();
                (Some(s), t, e)
            }
            Ok(Err(e)) => (None, None, Some(e.to_string())),
            Err(p) => (
                None,
                None,
                Some(format!("panic: {}", panic_text(p.as_ref()))),
            ),
        },
    };
    let row = CaseRow {
        case_id: id,
        cell: inputs.cell,
        replicate: inputs.replicate,
        values: inputs.values,
        summary,
        error,
    };
    let keep = force_traj || study.retention().keep(id, !row.completed(), row.slack());
    CaseResult {
        traj: traj.filter(|_| keep),
        row,
    }
}

/// Outcome counts of the parts of a shard on disk: (rows, by outcome, slack).
fn count_on_disk(dir: &Path, shard: Option<Shard>) -> Result<(u64, BTreeMap<String, u64>, u64)> {
    let mut rows = 0;
    let mut by = BTreeMap::new();
    let mut slack = 0;
    for (p, path) in dataset::list_parts(&dir.join("cases"))? {
        if shard.is_some_and(|s| !s.owns(p)) {
            continue;
        }
        for b in dataset::read_file(&path, Some(&["outcome", "slack"]))? {
            rows += b.num_rows() as u64;
            for r in dataset::batch_rows(&b) {
                if let Some(dataset::Cell::S(o)) = r.first() {
                    *by.entry(o.clone()).or_insert(0) += 1;
                }
                if r.get(1) == Some(&dataset::Cell::B(true)) {
                    slack += 1;
                }
            }
        }
    }
    Ok((rows, by, slack))
}

/// Existing `study.toml` of a directory, parsed.
pub fn existing_study(dir: &Path) -> Result<Option<Study>> {
    let path = dir.join("study.toml");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    Study::from_text(&text, &path.display().to_string(), None, "study").map(Some)
}

fn clear(dir: &Path) -> Result<()> {
    for sub in ["cases", "trajectories", ".tmp"] {
        let p = dir.join(sub);
        if p.exists() {
            std::fs::remove_dir_all(&p)
                .with_context(|| format!("{}: cannot remove", p.display()))?;
        }
    }
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let n = e.file_name().to_string_lossy().to_string();
        if n == "study.toml" || (n.starts_with("manifest") && n.ends_with(".json")) {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

/// Checks (and with `--force` clears) the output directory; returns the previous manifest to
/// extend when resuming.
fn prepare(study: &Study, cfg: &RunConfig) -> Result<Option<Manifest>> {
    let out = &cfg.out;
    let shown = out.display();
    if out.exists() && !out.is_dir() {
        return Err(InputError(format!("--out {shown}: exists and is not a directory")).into());
    }
    let mut previous = None;
    if out.is_dir() {
        let nonempty = std::fs::read_dir(out)
            .map(|mut r| r.next().is_some())
            .unwrap_or(false);
        let existing = existing_study(out);
        match existing {
            Ok(Some(old)) if old.hash() == study.hash() => {
                if cfg.force {
                    clear(out)?;
                } else {
                    let mine = dataset::list_parts(&out.join("cases"))?
                        .into_iter()
                        .any(|(p, _)| cfg.shard.map_or(true, |s| s.owns(p)));
                    if mine && !cfg.resume {
                        return Err(InputError(format!(
                            "--out {shown}: already holds results of this study: add --resume to finish it, or --force to start over"
                        ))
                        .into());
                    }
                    if cfg.resume {
                        let m = out.join(manifest_name(cfg.shard));
                        previous = std::fs::read_to_string(&m)
                            .ok()
                            .and_then(|t| serde_json::from_str::<Manifest>(&t).ok());
                    }
                }
            }
            Ok(Some(old)) => {
                if cfg.force {
                    clear(out)?;
                } else if cfg.resume {
                    return Err(InputError(format!(
                        "--resume refused: {shown} was started from a different spec (study `{}`, spec sha256 {}; this spec: {}); use another --out, or --force to start over",
                        old.name(),
                        &old.hash()[..16],
                        &study.hash()[..16]
                    ))
                    .into());
                } else {
                    return Err(InputError(format!(
                        "--out {shown}: holds another study (`{}`, spec sha256 {}; this spec: {}): use another --out, or --force to replace it",
                        old.name(),
                        &old.hash()[..16],
                        &study.hash()[..16]
                    ))
                    .into());
                }
            }
            Ok(None) if nonempty && !cfg.force => {
                return Err(InputError(format!("--out {shown}: exists, is not empty and holds no study.toml: use another --out, or --force to write into it")).into());
            }
            Ok(None) => {
                if cfg.force {
                    clear(out)?;
                }
            }
            Err(e) => {
                if cfg.force {
                    clear(out)?;
                } else {
                    return Err(InputError(format!("--out {shown}: its study.toml cannot be read ({e:#}): use another --out, or --force to replace it")).into());
                }
            }
        }
    }
    for sub in ["cases", ".tmp"] {
        let p = out.join(sub);
        std::fs::create_dir_all(&p).map_err(|e| {
            InputError(format!("--out {shown}: cannot create {}: {e}", p.display()))
        })?;
    }
    let probe = out
        .join(".tmp")
        .join(format!(".probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| InputError(format!("--out {shown}: not writable: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    // Stale temporary files of this shard (an earlier run killed mid-write).
    let prefix = tmp_prefix(cfg.shard);
    if let Ok(rd) = std::fs::read_dir(out.join(".tmp")) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let st = out.join("study.toml");
    if !st.exists() {
        dataset::publish(
            &out.join(".tmp"),
            &format!("{prefix}study.toml"),
            &st,
            study.study_toml().as_bytes(),
        )?;
    }
    Ok(previous)
}

fn tmp_prefix(shard: Option<Shard>) -> String {
    match shard {
        None => "all.".into(),
        Some(s) => format!("{}.", s.tag()),
    }
}

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    name: String,
    total: u64,
    done_before: u64,
    done: u64,
    slack: u64,
    failed: u64,
    start: Instant,
    last: Instant,
    every: f64,
}

impl Progress {
    fn new(name: &str, total: u64, done_before: u64, slack: u64, failed: u64, quiet: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        let bar = (!quiet && tty).then(|| {
            let b = indicatif::ProgressBar::new(total);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} {msg}",
            ) {
                b.set_style(style);
            }
            b.set_prefix(name.to_string());
            b.set_position(done_before);
            b
        });
        let every = std::env::var("TETHER_PROGRESS_SECONDS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(10.0);
        let now = Instant::now();
        Progress {
            bar,
            plain: !quiet && !tty,
            name: name.into(),
            total,
            done_before,
            done: done_before,
            slack,
            failed,
            start: now,
            last: now,
            every,
        }
    }

    fn text(&self) -> String {
        let el = self.start.elapsed().as_secs_f64();
        let ran = self.done - self.done_before;
        let rate = if el > 0.0 { ran as f64 / el } else { 0.0 };
        let eta = if rate > 0.0 {
            format!("{:.0} s", (self.total - self.done) as f64 / rate)
        } else {
            "-".into()
        };
        format!(
            "{rate:.1} cases/s, ETA {eta}, slack {}, failed {}",
            self.slack, self.failed
        )
    }

    fn update(&mut self, row: &CaseRow) {
        self.done += 1;
        self.slack += u64::from(row.slack());
        self.failed += u64::from(row.failed());
        if let Some(b) = &self.bar {
            b.set_position(self.done);
            b.set_message(self.text());
        } else if self.plain && self.last.elapsed().as_secs_f64() >= self.every {
            self.last = Instant::now();
            self.line();
        }
    }

    fn line(&self) {
        let pct = if self.total > 0 {
            100.0 * self.done as f64 / self.total as f64
        } else {
            100.0
        };
        eprintln!(
            "[{}] {}/{} cases ({pct:.1}%), {}",
            self.name,
            self.done,
            self.total,
            self.text()
        );
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.set_message(self.text());
            b.finish();
        } else if self.plain {
            self.line();
        }
    }
}

struct OpenPart {
    rows: Vec<CaseRow>,
    trajs: Vec<(u64, Trajectory)>,
}

fn write_part(
    study: &Study,
    out: &Path,
    shard: Option<Shard>,
    part: u64,
    mut open: OpenPart,
) -> Result<()> {
    open.rows.sort_by_key(|r| r.case_id);
    open.trajs.sort_by_key(|t| t.0);
    let meta = dataset::provenance(study, part);
    let tmp = out.join(".tmp");
    let name = dataset::part_name(part);
    let prefix = tmp_prefix(shard);
    if let Some(b) = dataset::trajectory_batch(study, &open.trajs)? {
        let dir = out.join("trajectories");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        dataset::publish(
            &tmp,
            &format!("{prefix}traj.{name}"),
            &dir.join(&name),
            &dataset::parquet_bytes(&b, &meta)?,
        )?;
    }
    let b = dataset::cases_batch(study, &open.rows)?;
    dataset::publish(
        &tmp,
        &format!("{prefix}{name}"),
        &out.join("cases").join(&name),
        &dataset::parquet_bytes(&b, &meta)?,
    )
}

fn write_manifest(out: &Path, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m)? + "\n";
    let name = manifest_name(m.shard);
    dataset::publish(
        &out.join(".tmp"),
        &format!("{}{name}", tmp_prefix(m.shard)),
        &out.join(&name),
        text.as_bytes(),
    )
}

/// Runs (or resumes) a study into `cfg.out`.
pub fn run_study(study: &Study, cfg: &RunConfig) -> Result<()> {
    let previous = prepare(study, cfg)?;
    let out = cfg.out.clone();
    let started = SystemTime::now();
    let owned: Vec<u64> = (0..study.parts())
        .filter(|p| cfg.shard.map_or(true, |s| s.owns(*p)))
        .collect();
    let done_parts: std::collections::HashSet<u64> = dataset::list_parts(&out.join("cases"))?
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    let pending: Vec<u64> = owned
        .iter()
        .filter(|p| !done_parts.contains(p))
        .flat_map(|p| study.part_range(*p))
        .collect();
    let cases_in_shard: u64 = owned
        .iter()
        .map(|p| {
            let r = study.part_range(*p);
            r.end - r.start
        })
        .sum();
    let (on_disk, outcomes, slack) = count_on_disk(&out, cfg.shard)?;

    let mut manifest = previous.unwrap_or_else(|| Manifest {
        format: "tether-study/1".into(),
        engine: dataset::engine(),
        git_revision: dataset::git_revision(),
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
        shard: cfg.shard,
        cases_in_shard,
        cases_on_disk: on_disk,
        outcomes: outcomes.clone(),
        slack_cases: slack,
        status: "running".into(),
        started_utc: utc(started),
        finished_utc: None,
        runs: Vec::new(),
    });
    manifest.engine = dataset::engine();
    manifest.git_revision = dataset::git_revision();
    manifest.status = "running".into();
    manifest.runs.push(RunRecord {
        started_utc: utc(started),
        finished_utc: None,
        threads: cfg.threads,
        cases_run: 0,
        wall_s: 0.0,
        cases_per_s: 0.0,
        status: "running".into(),
    });
    write_manifest(&out, &manifest)?;

    // Signals: the first Ctrl-C / SIGTERM stops cleanly, a second one exits at once.
    let stop = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    let mut sig_ids = Vec::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        sig_ids.push(signal_hook::flag::register_conditional_shutdown(
            sig,
            128 + sig,
            Arc::clone(&stop),
        )?);
        sig_ids.push(signal_hook::flag::register_usize(
            sig,
            Arc::clone(&signal),
            sig as usize,
        )?);
        sig_ids.push(signal_hook::flag::register(sig, Arc::clone(&stop))?);
    }
    // Panics of a case are caught and recorded in its row: keep them off the terminal.
    let prev_hook = Arc::new(std::panic::take_hook());
    {
        let prev = Arc::clone(&prev_hook);
        std::panic::set_hook(Box::new(move |info| {
            if !std::thread::current()
                .name()
                .is_some_and(|n| n.starts_with("tether-case"))
            {
                prev(info);
            }
        }));
    }

    let failed_before = outcomes.get("failed").copied().unwrap_or(0);
    let progress = Mutex::new(Progress::new(
        study.name(),
        cases_in_shard,
        on_disk,
        slack,
        failed_before,
        cfg.quiet,
    ));
    let write_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let t0 = Instant::now();
    let ran = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .thread_name(|i| format!("tether-case-{i}"))
        .build()?;
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::sync_channel::<CaseResult>(4 * cfg.threads + 64);
    std::thread::scope(|sc| {
        let writer = sc.spawn(|| {
            let mut open: HashMap<u64, OpenPart> = HashMap::new();
            for res in rx {
                ran.fetch_add(1, Ordering::Relaxed);
                if let Ok(mut p) = progress.lock() {
                    p.update(&res.row);
                }
                let part = res.row.case_id / study.cases_per_part();
                let entry = open.entry(part).or_insert_with(|| OpenPart {
                    rows: Vec::new(),
                    trajs: Vec::new(),
                });
                if let Some(t) = res.traj {
                    entry.trajs.push((res.row.case_id, t));
                }
                entry.rows.push(res.row);
                let r = study.part_range(part);
                if entry.rows.len() as u64 == r.end - r.start {
                    if let Some(full) = open.remove(&part) {
                        if let Err(e) = write_part(study, &out, cfg.shard, part, full) {
                            stop.store(true, Ordering::SeqCst);
                            if let Ok(mut we) = write_error.lock() {
                                we.get_or_insert(e);
                            }
                        }
                    }
                }
            }
        });
        pool.scope(|s| {
            for _ in 0..cfg.threads {
                let tx = tx.clone();
                let (next, pending, stop) = (&next, &pending, &stop);
                s.spawn(move |_| loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&id) = pending.get(i) else { break };
                    if tx.send(run_case(study, id, false)).is_err() {
                        break;
                    }
                });
            }
        });
        drop(tx);
        let _ = writer.join();
    });
    let _ = std::panic::take_hook();
    if let Ok(h) = Arc::try_unwrap(prev_hook) {
        std::panic::set_hook(h);
    }
    for id in sig_ids {
        signal_hook::low_level::unregister(id);
    }
    if let Ok(p) = progress.lock() {
        p.finish();
    }

    let wall = t0.elapsed().as_secs_f64();
    let ran = ran.load(Ordering::Relaxed) as u64;
    let (on_disk, outcomes, slack) = count_on_disk(&out, cfg.shard)?;
    let write_error = write_error.into_inner().ok().flatten();
    let status = if write_error.is_some() {
        "error"
    } else if on_disk == cases_in_shard {
        "complete"
    } else {
        "interrupted"
    };
    let finished = utc(SystemTime::now());
    manifest.cases_on_disk = on_disk;
    manifest.outcomes = outcomes.clone();
    manifest.slack_cases = slack;
    manifest.status = status.into();
    manifest.finished_utc = Some(finished.clone());
    if let Some(r) = manifest.runs.last_mut() {
        *r = RunRecord {
            started_utc: r.started_utc.clone(),
            finished_utc: Some(finished),
            threads: cfg.threads,
            cases_run: ran,
            wall_s: wall,
            cases_per_s: if wall > 0.0 { ran as f64 / wall } else { 0.0 },
            status: status.into(),
        };
    }
    write_manifest(&out, &manifest)?;
    if let Some(e) = write_error {
        return Err(e.context(format!(
            "study `{}`: writing {} failed; finished parts are kept, finish with --resume",
            study.name(),
            out.display()
        )));
    }
    let rerun_hint = || {
        let mut parts = format!("tether study run SPEC --out {} --resume", out.display());
        if let Some(s) = cfg.shard {
            parts.push_str(&format!(" --shard {}/{}", s.index, s.count));
        }
        parts
    };
    if status == "interrupted" {
        eprintln!(
            "interrupted: {on_disk} of {cases_in_shard} cases on disk in {}; finish with `{}`",
            out.display(),
            rerun_hint()
        );
        // 128 + the signal, as a shell reports a process stopped by it.
        let sig = signal.load(Ordering::SeqCst);
        std::process::exit(
            128 + if sig == 0 {
                signal_hook::consts::SIGINT
            } else {
                sig as i32
            },
        );
    }
    if !cfg.quiet {
        let by: Vec<String> = tether_core::Outcome::ALL
            .iter()
            .map(|o| o.as_str())
            .map(|o| format!("{o} {}", outcomes.get(o).copied().unwrap_or(0)))
            .collect();
        let shard = cfg
            .shard
            .map(|s| format!(" (shard {}/{})", s.index, s.count))
            .unwrap_or_default();
        crate::outln!(
            "study `{}`{shard}: {on_disk} cases in {}",
            study.name(),
            out.display()
        );
        crate::outln!("  outcomes: {}; slack in {slack}", by.join(", "));
        crate::outln!(
            "  this run: {ran} cases in {wall:.1} s on {} threads = {:.1} cases/s",
            cfg.threads,
            if wall > 0.0 { ran as f64 / wall } else { 0.0 }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_from_environment() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(Shard::resolve(None, &env(&[])).unwrap(), None);
        assert_eq!(
            Shard::resolve(Some("1/4"), &env(&[("SLURM_ARRAY_TASK_ID", "3")])).unwrap(),
            Some(Shard { index: 1, count: 4 })
        );
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ]);
        assert_eq!(
            Shard::resolve(None, &slurm).unwrap(),
            Some(Shard { index: 2, count: 4 })
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "0"), ("TETHER_SHARD_COUNT", "2")]);
        assert_eq!(
            Shard::resolve(None, &k8s).unwrap(),
            Some(Shard { index: 0, count: 2 })
        );
        assert!(Shard::resolve(None, &env(&[("JOB_COMPLETION_INDEX", "0")])).is_err());
        assert!(Shard::parse("4/4", "--shard").is_err());
        assert!(Shard::parse("x", "--shard").is_err());
    }

    #[test]
    fn utc_formats() {
        assert_eq!(utc(SystemTime::UNIX_EPOCH), "1970-01-01T00:00:00Z");
        assert_eq!(
            utc(SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(951_782_400 + 3661)),
            "2000-02-29T01:01:01Z"
        );
    }
}
