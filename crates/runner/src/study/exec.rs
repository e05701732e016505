//! `tether study run`: prepares the output directory (see `init`), then runs the parts of its
//! scope (the whole study, or a static `--shard`) on a rayon pool. Worker threads take case ids
//! from a shared claimer (see `claim`: parts are claimed with leases, so any number of processes
//! can work on one directory), a writer thread journals and publishes parts (see `writer`), and
//! the first Ctrl-C / SIGTERM stops the run within a fraction of a second: claiming stops, the
//! cases in flight are cancelled (within a step), finished rows are journaled, leases are
//! released, the run record and manifest are written and the run ends with an [`Interrupted`]
//! error, which the binary turns into exit status 128 + signal (a second signal exits at once).
//!
//! Exactly-once after any interruption: a part's rows are a pure function of the spec, a part
//! file is renamed into `cases/` only when complete, and a journal keeps the finished rows of a
//! part in progress; whoever claims the part next continues from them.
//!
//! A study with a `[study] stop` rule is decided at each part boundary by the writer (see
//! `stop` and `writer`); the run then ends at the stop, like any run whose scope is done.

use super::claim::{Claimer, Next, Scope, NOT_STOPPED};
use super::dataset::CaseRow;
use super::integrity::{scan, Check};
use super::layout::{clean_tmp, parse_part_file, Layout, Owner};
use super::lease;
use super::manifest::{self, RunRecord};
use super::progress::Progress;
use super::spec::Study;
use super::stop::{discard_beyond, Boundaries};
use super::writer::{Msg, Writer};
use crate::{InputError, Interrupted};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};
use tether_core::{RunOptions, Trajectory};

pub use super::manifest::utc;

/// Largest number of parts a study may have (the part cursor and `status` walk part numbers).
pub const MAX_PARTS: u64 = 1_000_000_000;

/// A static subset of the parts: part p belongs to shard `p mod count`.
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
}

/// Options of `tether study run`.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads.
    pub threads: usize,
    /// Static shard, if any.
    pub shard: Option<Shard>,
    /// Verify every finished part's checksum before joining.
    pub resume: bool,
    /// Remove what an earlier study wrote into the directory first.
    pub force: bool,
    /// No progress, no summary.
    pub quiet: bool,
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
    run_case_cancellable(study, id, force_traj, None)
}

/// [`run_case`] that stops within a step once `cancel` is set (its row then says "cancelled"
/// and must not be recorded). The wall-clock limit is `study.wall_limit_s`, by default
/// [`tether_core::DEFAULT_WALL_LIMIT_S`].
pub fn run_case_cancellable(
    study: &Study,
    id: u64,
    force_traj: bool,
    cancel: Option<Arc<AtomicBool>>,
) -> CaseResult {
    let inputs = study.case(id);
    let record = force_traj || study.retention().record(id);
    let opts = RunOptions {
        sample_interval_s: record.then(|| study.sample_interval_s()),
        wall_limit_s: Some(
            study
                .wall_limit_s()
                .unwrap_or(tether_core::DEFAULT_WALL_LIMIT_S),
        ),
        cancel,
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

/// SIGINT/SIGTERM: the first sets `stop` (and records which), a second exits at once.
struct Signals {
    stop: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
    ids: Vec<signal_hook::SigId>,
}

impl Signals {
    fn install() -> Result<Signals> {
        let stop = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        let mut ids = Vec::new();
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            ids.push(signal_hook::flag::register_conditional_shutdown(
                sig,
                128 + sig,
                Arc::clone(&stop),
            )?);
            ids.push(signal_hook::flag::register_usize(
                sig,
                Arc::clone(&signal),
                sig as usize,
            )?);
            ids.push(signal_hook::flag::register(sig, Arc::clone(&stop))?);
        }
        Ok(Signals { stop, signal, ids })
    }

    fn received(&self) -> Option<i32> {
        match self.signal.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

impl Drop for Signals {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

/// Panics of a case are caught and recorded in its row: keep them off the terminal.
fn quiet_case_panics() {
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !std::thread::current()
            .name()
            .is_some_and(|n| n.starts_with("tether-case"))
        {
            prev(info);
        }
    }));
}

/// What one invocation did.
struct Tally {
    started: SystemTime,
    t0: Instant,
    parts_written: u64,
    cases_run: u64,
}

/// What a run works with: the study, its directory and scope, and the shared state of the
/// worker threads and the writer.
struct Run<'a> {
    study: &'a Study,
    cfg: &'a RunConfig,
    layout: &'a Layout,
    scope: Scope,
    progress: &'a Mutex<Progress>,
    signals: &'a Signals,
    /// The last part of the study ([`NOT_STOPPED`] until a stop rule stops it).
    last_part: &'a AtomicU64,
}

/// Runs the study's scope into `cfg.out`, together with any other workers there.
pub fn run_study(study: &Study, cfg: &RunConfig) -> Result<()> {
    if study.parts() > MAX_PARTS {
        return Err(InputError(format!(
            "study `{}`: {} cases in {} parts of {} cannot be run: at most {MAX_PARTS} parts (raise study.cases_per_part, or split the study)",
            study.name(),
            study.total(),
            study.parts(),
            study.cases_per_part()
        ))
        .into());
    }
    discard_beyond_a_stop(study, &Layout::new(&cfg.out));
    let (layout, _) = super::init::prepare(study, &cfg.out, cfg.force, cfg.resume)?;
    clean_tmp(&layout);
    let scope = Scope::new(study, cfg.shard);
    let mut boundaries = Boundaries::new(&layout, study);
    let last_part = AtomicU64::new(NOT_STOPPED);
    if let Some(rec) = boundaries
        .as_mut()
        .map(Boundaries::advance)
        .transpose()?
        .flatten()
    {
        last_part.store(rec.last_part, Ordering::SeqCst);
    }
    let progress = Mutex::new(progress_of(study, cfg, &layout, scope)?);
    let signals = Signals::install()?;
    quiet_case_panics();
    let mut tally = Tally {
        started: SystemTime::now(),
        t0: Instant::now(),
        parts_written: 0,
        cases_run: 0,
    };
    let run = Run {
        study,
        cfg,
        layout: &layout,
        scope,
        progress: &progress,
        signals: &signals,
        last_part: &last_part,
    };
    let res = execute(&run, &mut tally, boundaries);
    if let Ok(p) = progress.lock() {
        p.finish();
    }
    conclude(&run, &tally, res)
}

/// A directory of this spec that stopped keeps no part beyond its stop (a worker killed
/// between recording the stop and removing them leaves some; they would make it inconsistent).
fn discard_beyond_a_stop(study: &Study, layout: &Layout) {
    if let Ok(Some(rec)) = super::stop::read_record(layout, study) {
        discard_beyond(layout, rec.last_part);
    }
}

/// The progress display, starting from the rows of the scope already on disk.
fn progress_of(study: &Study, cfg: &RunConfig, layout: &Layout, scope: Scope) -> Result<Progress> {
    let before = scan(&layout.root, Check::Sizes)?;
    let mine = before.parts.iter().filter(|p| scope.contains(p.part));
    let (rows, slack, failed) = mine.fold((0, 0, 0), |(r, s, f), p| {
        (
            r + p.rows,
            s + p.slack,
            f + p.outcomes.get("failed").copied().unwrap_or(0),
        )
    });
    Ok(Progress::new(
        study.name(),
        scope.cases(study),
        rows,
        slack,
        failed,
        cfg.quiet,
    ))
}

/// Ends a run: the run record and manifest, then the report, the error, or (on a signal) an
/// [`Interrupted`] error carrying the exit status 128 + signal.
fn conclude(run: &Run, tally: &Tally, res: Result<Option<i32>>) -> Result<()> {
    let (study, cfg) = (run.study, run.cfg);
    let status = match &res {
        Ok(Some(_)) => "interrupted",
        Ok(None) => "complete",
        Err(_) => "error",
    };
    let m = finish(run, tally, status);
    match res {
        Err(e) => Err(e.context(format!(
            "study `{}`: writing {} failed; finished parts and journaled rows are kept: run the same command again to continue",
            study.name(),
            cfg.out.display()
        ))),
        Ok(Some(signal)) => {
            let shown = cfg.out.display();
            let message = match m {
                Ok(m) => format!(
                    "interrupted: {} of {} cases on disk in {shown}; run `tether study run SPEC --out {shown}` again to finish (any number of workers may)",
                    m.cases_on_disk, m.cases_total
                ),
                Err(e) => format!("interrupted; {shown}: {e:#}"),
            };
            Err(Interrupted { signal, message }.into())
        }
        Ok(None) => report(study, cfg, &m?, tally),
    }
}

/// The pool, the writer and the claimer; returns when the scope is done (None), on a signal
/// (Some(signal), as soon as the writer has journaled and released and the cases in flight are
/// cancelled), or on the first error.
fn execute(run: &Run, tally: &mut Tally, boundaries: Option<Boundaries>) -> Result<Option<i32>> {
    let threads = run.cfg.threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("tether-case-{i}"))
        .build()?;
    let claimer = Claimer::new(run.layout, run.study, run.scope, run.last_part);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let stop = &run.signals.stop;
    let (tx, rx) = mpsc::sync_channel::<Msg>(4 * threads + 64);
    std::thread::scope(|sc| {
        let writer = sc.spawn(|| {
            let mut w = Writer::new(
                run.layout,
                run.study,
                run.progress,
                boundaries,
                run.last_part,
            );
            let r = w.run(rx, stop);
            (r, w.parts_written, w.cases_run)
        });
        let (claimer, failure, study) = (&claimer, &failure, run.study);
        let workers = sc.spawn(move || {
            pool.scope(|s| {
                for _ in 0..threads {
                    let tx = tx.clone();
                    s.spawn(move |_| work(study, claimer, &tx, stop, failure));
                }
            });
            drop(tx);
        });
        let (r, parts, cases) = writer
            .join()
            .unwrap_or_else(|_| (Err(anyhow::anyhow!("the writer thread panicked")), 0, 0));
        tally.parts_written = parts;
        tally.cases_run = cases;
        let r = r.and_then(|()| match failure.lock().ok().and_then(|mut f| f.take()) {
            Some(e) => Err(e),
            None => Ok(()),
        });
        if r.is_err() {
            stop.store(true, Ordering::SeqCst);
        }
        if r.is_err() || run.signals.received().is_some() {
            claimer.close();
        }
        let _ = workers.join(); // `stop` cancels the cases in flight within a step
        r.map(|()| run.signals.received())
    })
}

/// One worker thread: claim, run, send, until done or stopped. `stop` also cancels the case
/// in flight; a case that ends after it was set is not sent (it may be cut short, and is run
/// again by the next worker).
fn work(
    study: &Study,
    claimer: &Claimer,
    tx: &mpsc::SyncSender<Msg>,
    stop: &Arc<AtomicBool>,
    failure: &Mutex<Option<anyhow::Error>>,
) {
    while !stop.load(Ordering::SeqCst) {
        let next = claimer.next(&|c| {
            let _ = tx.send(Msg::Claimed(c));
        });
        match next {
            Ok(Next::Case(id)) => {
                let result = run_case_cancellable(study, id, false, Some(Arc::clone(stop)));
                if stop.load(Ordering::SeqCst) || tx.send(Msg::Case(Box::new(result))).is_err() {
                    break;
                }
            }
            Ok(Next::Wait) => {
                let t = Instant::now();
                while t.elapsed() < Duration::from_millis(300) && !stop.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
            Ok(Next::Done) => break,
            Err(e) => {
                if let Ok(mut f) = failure.lock() {
                    f.get_or_insert(e);
                }
                stop.store(true, Ordering::SeqCst);
                break;
            }
        }
    }
}

/// Cleans up, writes the run record and a fresh manifest.
fn finish(run: &Run, tally: &Tally, status: &str) -> Result<manifest::Manifest> {
    let (study, layout) = (run.study, run.layout);
    clean_tmp(layout);
    remove_leftovers(layout, study);
    let last = run.last_part.load(Ordering::SeqCst);
    if last != NOT_STOPPED {
        discard_beyond(layout, last); // published by another worker before it saw the stop
    }
    let wall = tally.t0.elapsed().as_secs_f64();
    let me = Owner::me();
    let record = RunRecord {
        started_utc: utc(tally.started),
        finished_utc: utc(SystemTime::now()),
        host: me.hostname.clone(),
        pid: me.pid,
        threads: run.cfg.threads,
        shard: run.cfg.shard,
        parts_written: tally.parts_written,
        cases_run: tally.cases_run,
        wall_s: wall,
        cases_per_s: if wall > 0.0 {
            tally.cases_run as f64 / wall
        } else {
            0.0
        },
        status: status.into(),
    };
    let written = manifest::write_run(layout, &record);
    let m = manifest::refresh(layout)?;
    written.map(|()| m)
}

/// Leases and journals of finished parts that nobody live holds (a worker killed between
/// publishing a part and cleaning up after it), and any lease this process still holds (the
/// writer has stopped: a part claimed in the last instant of a stop).
fn remove_leftovers(layout: &Layout, study: &Study) {
    for (sub, ext) in [("leases", "lease"), ("journal", "jnl")] {
        let Ok(rd) = std::fs::read_dir(layout.sub(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some(p) = parse_part_file(&name, ext).filter(|p| *p < study.parts()) else {
                continue;
            };
            let mine = lease::held(layout, p);
            let live_other = !mine && matches!(lease::state(layout, p), lease::State::Live(..));
            if (layout.cases(p).exists() && !live_other) || (ext == "lease" && mine) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn report(study: &Study, cfg: &RunConfig, m: &manifest::Manifest, t: &Tally) -> Result<()> {
    if cfg.quiet {
        return Ok(());
    }
    let by: Vec<String> = tether_core::Outcome::ALL
        .iter()
        .map(|o| o.as_str())
        .map(|o| format!("{o} {}", m.outcomes.get(o).copied().unwrap_or(0)))
        .collect();
    let shard = cfg
        .shard
        .map(|s| format!(" (shard {}/{} done)", s.index, s.count))
        .unwrap_or_default();
    crate::outln!(
        "study `{}`{shard}: {} of {} cases in {} ({})",
        study.name(),
        m.cases_on_disk,
        m.cases_total,
        cfg.out.display(),
        m.status
    );
    crate::outln!("  outcomes: {}; slack in {}", by.join(", "), m.slack_cases);
    if let Some(line) = super::stop::describe(study, m.stopped.as_ref(), m.status == "complete") {
        crate::outln!("  {line}");
    }
    let wall = t.t0.elapsed().as_secs_f64();
    crate::outln!(
        "  this run: {} cases in {wall:.1} s on {} threads = {:.1} cases/s",
        t.cases_run,
        cfg.threads,
        if wall > 0.0 {
            t.cases_run as f64 / wall
        } else {
            0.0
        }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses() {
        assert_eq!(
            Shard::parse("1/4", "--shard").unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert!(Shard::parse("4/4", "--shard").is_err());
        assert!(Shard::parse("0/0", "--shard").is_err());
        assert!(Shard::parse("x", "--shard").is_err());
    }
}
