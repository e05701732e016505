//! The writer thread of a run: collects finished cases by part, appends the rows of parts that
//! stay open for a while to their journals, keeps this process's leases alive (heartbeat), and
//! publishes each part as soon as all its rows are in: record, then trajectories, then the case
//! file (the commit point), then drops the journal and the lease. On a stop it journals every
//! finished row and gives its leases up, so the next worker continues at once.
//!
//! For a study with a stop rule the writer also owns the run's [`Boundaries`]: after each part
//! it publishes and on every tick it decides at the boundaries now complete on disk (or reads
//! another worker's decision); once stopped it lowers the claimer's last part, drops its open
//! parts beyond it (journal, lease), publishes none of them, and removes finished ones.
//!
//! A row computed by this run is held as its plain [`CaseRow`] until its part is journaled or
//! published (a one-row Arrow batch costs about 10 kB of buffers, a `CaseRow` well under one, so
//! an open part of 1024 cases holds about 1 MB, not 10); a row recovered from a journal stays the
//! one-row batch it was read as. A part is the concatenation of its rows in case-id order (runs of
//! held rows built as one batch): the same bytes whichever way each row came.

use super::claim::Claimed;
use super::dataset::{self, CaseRow};
use super::exec::CaseResult;
use super::integrity;
use super::journal::Journal;
use super::layout::{publish, Layout};
use super::lease;
use super::progress::Progress;
use super::spec::Study;
use super::stop::{discard_beyond, Boundaries};
use anyhow::{Context, Result};
use arrow_array::RecordBatch;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

/// A part open for this long gets its finished rows journaled.
const JOURNAL_AFTER: Duration = Duration::from_millis(500);
/// How often the writer wakes to journal, beat and look for a stop.
const TICK: Duration = Duration::from_millis(200);

/// What the worker threads send.
pub enum Msg {
    /// A part was claimed.
    Claimed(Claimed),
    /// A case finished.
    Case(Box<CaseResult>),
}

/// One finished row of an open part.
enum Held {
    /// Computed by this run.
    Row(Box<CaseRow>),
    /// Recovered from the part's journal.
    Batch(RecordBatch),
}

/// The rows `held` (in the order given) as record batches: each run of computed rows as one
/// batch, each recovered row as itself.
fn held_batches<'h>(
    study: &Study,
    held: impl Iterator<Item = &'h Held>,
) -> Result<Vec<RecordBatch>> {
    let mut out = Vec::new();
    let mut run: Vec<&CaseRow> = Vec::new();
    for h in held {
        match h {
            Held::Row(r) => run.push(r),
            Held::Batch(b) => {
                if !run.is_empty() {
                    out.push(dataset::cases_batch(study, &std::mem::take(&mut run))?);
                }
                out.push(b.clone());
            }
        }
    }
    if !run.is_empty() {
        out.push(dataset::cases_batch(study, &run)?);
    }
    Ok(out)
}

struct OpenPart {
    rows: BTreeMap<u64, Held>,
    trajs: BTreeMap<u64, RecordBatch>,
    unjournaled: Vec<u64>,
    journal: Option<Journal>,
    opened: Instant,
}

/// The writer's state.
pub struct Writer<'a> {
    layout: &'a Layout,
    study: &'a Study,
    progress: &'a Mutex<Progress>,
    open: BTreeMap<u64, OpenPart>,
    last_beat: Instant,
    /// The part boundaries (studies with a stop rule).
    pub boundaries: Option<Boundaries<'a>>,
    /// The last part of the study: lowered here on a stop, read by the claimer.
    last_part: &'a AtomicU64,
    /// Parts published by this run.
    pub parts_written: u64,
    /// Cases computed by this run.
    pub cases_run: u64,
}

impl<'a> Writer<'a> {
    /// A writer into `layout`, deciding at `boundaries` and lowering `last_part` on a stop.
    pub fn new(
        layout: &'a Layout,
        study: &'a Study,
        progress: &'a Mutex<Progress>,
        boundaries: Option<Boundaries<'a>>,
        last_part: &'a AtomicU64,
    ) -> Self {
        Writer {
            layout,
            study,
            progress,
            open: BTreeMap::new(),
            last_beat: Instant::now(),
            boundaries,
            last_part,
            parts_written: 0,
            cases_run: 0,
        }
    }

    /// Runs until every sender is gone, or `stop` is set (then journals and releases).
    ///
    /// On an error it sets `stop` itself, and in both cases it goes on receiving until the
    /// workers are gone, giving up every part they still claim: a claim made after this writer
    /// had stopped would otherwise keep a live lease the run never releases (the manifest would
    /// call the study running, and the next worker would wait for the lease to go stale).
    pub fn run(&mut self, rx: mpsc::Receiver<Msg>, stop: &AtomicBool) -> Result<()> {
        let res = self.serve(&rx, stop);
        if res.is_err() || stop.load(Ordering::SeqCst) {
            stop.store(true, Ordering::SeqCst);
            self.abandon();
            for msg in rx.iter() {
                if let Msg::Claimed(c) = msg {
                    lease::release(self.layout, c.part);
                }
            }
        }
        res
    }

    fn serve(&mut self, rx: &mpsc::Receiver<Msg>, stop: &AtomicBool) -> Result<()> {
        let mut last_tick = Instant::now();
        loop {
            match rx.recv_timeout(TICK) {
                Ok(Msg::Claimed(c)) => self.claimed(c)?,
                Ok(Msg::Case(r)) => self.case(*r)?,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
            }
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            if last_tick.elapsed() >= TICK {
                last_tick = Instant::now();
                self.flush(false)?;
                self.beat();
                self.check_stop()?;
            }
        }
    }

    fn claimed(&mut self, c: Claimed) -> Result<()> {
        let n = c.recovered.rows.len() as u64;
        if let Ok(mut p) = self.progress.lock() {
            p.recovered(n);
        }
        let part = OpenPart {
            rows: c
                .recovered
                .rows
                .into_iter()
                .map(|(id, b)| (id, Held::Batch(b)))
                .collect(),
            trajs: c.recovered.trajs.into_iter().collect(),
            unjournaled: Vec::new(),
            journal: None,
            opened: Instant::now(),
        };
        self.open.insert(c.part, part);
        if c.part > self.last_part.load(Ordering::SeqCst) {
            self.drop_part(c.part); // claimed in the instant of a stop
            return Ok(());
        }
        self.close_if_full(c.part)
    }

    fn case(&mut self, r: CaseResult) -> Result<()> {
        self.cases_run += 1;
        if let Ok(mut p) = self.progress.lock() {
            p.update(&r.row);
        }
        let id = r.row.case_id;
        let part = id / self.study.cases_per_part();
        let traj = match r.traj {
            Some(t) => dataset::trajectory_batch(self.study, &[(id, t)])?,
            None => None,
        };
        let Some(open) = self.open.get_mut(&part) else {
            return Ok(()); // a part given up (stop); its row is dropped
        };
        open.rows.insert(id, Held::Row(Box::new(r.row)));
        if let Some(t) = traj {
            open.trajs.insert(id, t);
        }
        open.unjournaled.push(id);
        self.close_if_full(part)
    }

    fn close_if_full(&mut self, part: u64) -> Result<()> {
        let r = self.study.part_range(part);
        let full = self
            .open
            .get(&part)
            .is_some_and(|o| o.rows.len() as u64 == r.end - r.start);
        if !full {
            return Ok(());
        }
        if part > self.last_part.load(Ordering::SeqCst) {
            self.drop_part(part);
            return Ok(());
        }
        if let Some(open) = self.open.remove(&part) {
            self.publish_part(part, open)?;
            self.parts_written += 1;
        }
        self.check_stop()
    }

    /// Decides at the boundaries now complete on disk; on the first sight of a stop, drops the
    /// open parts beyond it and removes finished ones.
    fn check_stop(&mut self) -> Result<()> {
        let Some(b) = self.boundaries.as_mut() else {
            return Ok(());
        };
        let known = b.last_part();
        let Some(last) = b.advance()?.map(|r| r.last_part) else {
            return Ok(());
        };
        if known.is_some() {
            return Ok(());
        }
        self.last_part.store(last, Ordering::SeqCst);
        let beyond: Vec<u64> = self.open.range(last + 1..).map(|(p, _)| *p).collect();
        for part in beyond {
            self.drop_part(part);
        }
        discard_beyond(self.layout, last);
        Ok(())
    }

    /// Gives an open part up for good (the study stopped before it): its rows, journal and lease.
    fn drop_part(&mut self, part: u64) {
        if let Some(open) = self.open.remove(&part) {
            drop(open.journal);
        }
        if lease::held(self.layout, part) {
            let _ = std::fs::remove_file(self.layout.journal(part));
        }
        lease::release(self.layout, part);
    }

    fn publish_part(&self, part: u64, open: OpenPart) -> Result<()> {
        let r = self.study.part_range(part);
        let what = format!("part {part} (case ids {}..{})", r.start, r.end);
        let schema = dataset::cases_schema(self.study);
        let batch = held_batches(self.study, open.rows.values())
            .and_then(|b| Ok(arrow_select::concat::concat_batches(&schema, &b)?))
            .with_context(|| format!("{what}: cannot assemble"))?;
        let meta = dataset::provenance(self.study, part);
        let cases = dataset::parquet_bytes(&batch, &meta)?;
        let traj = match open.trajs.values().next() {
            None => None,
            Some(first) => {
                let b = arrow_select::concat::concat_batches(&first.schema(), open.trajs.values())
                    .with_context(|| format!("{what}: cannot assemble its trajectories"))?;
                Some(dataset::parquet_bytes(&b, &meta)?)
            }
        };
        let rec = integrity::record(self.study, part, &cases, traj.as_deref(), &batch);
        let rec_text = serde_json::to_string_pretty(&rec)? + "\n";
        let l = self.layout;
        publish(l, &what, &l.record(part), rec_text.as_bytes())?;
        let files = traj
            .as_ref()
            .map_or(Ok(()), |t| publish(l, &what, &l.trajectories(part), t))
            .and_then(|()| publish(l, &what, &l.cases(part), &cases));
        if files.is_err() {
            // Nothing of an unpublished part stays behind (its journal does).
            let _ = std::fs::remove_file(l.trajectories(part));
            let _ = std::fs::remove_file(l.record(part));
        }
        files?;
        drop(open.journal);
        let _ = std::fs::remove_file(l.journal(part));
        lease::release(l, part);
        Ok(())
    }

    /// Appends unjournaled rows of parts open long enough (all of them with `all`).
    fn flush(&mut self, all: bool) -> Result<()> {
        let schema = dataset::cases_schema(self.study);
        for (&part, open) in self.open.iter_mut() {
            if open.unjournaled.is_empty() || (!all && open.opened.elapsed() < JOURNAL_AFTER) {
                continue;
            }
            let ids = std::mem::take(&mut open.unjournaled);
            let held = held_batches(self.study, ids.iter().filter_map(|i| open.rows.get(i)))?;
            let rows = arrow_select::concat::concat_batches(&schema, &held)?;
            let trajs: Vec<&RecordBatch> = ids.iter().filter_map(|i| open.trajs.get(i)).collect();
            let traj = match trajs.first() {
                Some(f) => Some(arrow_select::concat::concat_batches(
                    &f.schema(),
                    trajs.iter().copied(),
                )?),
                None => None,
            };
            let journal = match open.journal.as_mut() {
                Some(j) => j,
                None => open
                    .journal
                    .insert(Journal::open(&self.layout.journal(part))?),
            };
            journal
                .append(&rows, traj.as_ref())
                .with_context(|| format!("part {part}: cannot journal its finished rows"))?;
        }
        Ok(())
    }

    fn beat(&mut self) {
        if self.last_beat.elapsed() < lease::heartbeat() {
            return;
        }
        self.last_beat = Instant::now();
        for &part in self.open.keys() {
            if !lease::touch(self.layout, part) {
                eprintln!(
                    "warning: the lease of part {part} was taken over by another worker (this one was thought dead); both compute the same rows"
                );
            }
        }
    }

    /// Journals every finished row and gives every lease up.
    pub fn abandon(&mut self) {
        let _ = self.flush(true);
        for (part, open) in std::mem::take(&mut self.open) {
            drop(open.journal);
            lease::release(self.layout, part);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::exec::run_case;
    use crate::study::journal::Recovered;

    /// A part claimed after the writer has stopped (the window between a writer's error and
    /// the workers seeing `stop`) has its lease released before the writer returns.
    #[test]
    fn a_claim_that_arrives_after_a_stop_is_given_up() {
        let spec = "[study]\nname = \"late\"\nseed = 1\ncases = 8\ncases_per_part = 4\n\
                    [sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.2, hi = 0.0 }\n";
        let study = Study::from_text(spec, "test", None, "late").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let layout = Layout::new(dir.path());
        layout.create_subdirs().unwrap();
        let progress = Mutex::new(Progress::new("late", 8, 0, 0, 0, true));
        let last_part = AtomicU64::new(super::super::claim::NOT_STOPPED);
        let stop = AtomicBool::new(true);
        assert!(lease::claim(&layout, 1).unwrap());
        let (tx, rx) = mpsc::sync_channel::<Msg>(4);
        let late = std::thread::spawn(move || {
            // Later than the writer's first tick, at which it sees `stop` and returns.
            std::thread::sleep(TICK + Duration::from_millis(150));
            let recovered = Recovered {
                rows: Vec::new(),
                trajs: Vec::new(),
                dropped_bytes: 0,
            };
            let _ = tx.send(Msg::Claimed(Claimed { part: 1, recovered }));
        });
        let mut w = Writer::new(&layout, &study, &progress, None, &last_part);
        w.run(rx, &stop).unwrap();
        late.join().unwrap();
        assert!(
            matches!(lease::state(&layout, 1), lease::State::Free),
            "the late claim's lease is still held"
        );
    }

    /// A part assembled from one-row batches is byte for byte the part built from all its rows
    /// at once (how parts were written before rows were kept as batches).
    #[test]
    fn parts_from_row_batches_equal_parts_from_rows() {
        let spec = r#"
[study]
name = "bytes"
seed = 3
cases = 5
cases_per_part = 5
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 600.0
[sample]
"initial.alpha_rad" = { dist = "normal", mean = -0.1, std = 0.03 }
"tether.modes" = { dist = "choice", values = [2, 3] }
[trajectories]
first = 3
sample_interval_s = 100
"#;
        let study = Study::from_text(spec, "test", None, "bytes").unwrap();
        let results: Vec<CaseResult> = (0..5).map(|i| run_case(&study, i, false)).collect();
        let meta = dataset::provenance(&study, 0);
        let rows: Vec<_> = results.iter().map(|r| r.row.clone()).collect();
        let direct = dataset::parquet_bytes(
            &dataset::cases_batch(&study, &rows.iter().collect::<Vec<_>>()).unwrap(),
            &meta,
        );
        let trajs: Vec<(u64, tether_core::Trajectory)> = results
            .iter()
            .filter_map(|r| r.traj.clone().map(|t| (r.row.case_id, t)))
            .collect();
        assert_eq!(trajs.len(), 3);
        let direct_traj = dataset::trajectory_batch(&study, &trajs).unwrap().unwrap();
        let direct_traj = dataset::parquet_bytes(&direct_traj, &meta).unwrap();

        let one: Vec<RecordBatch> = rows
            .iter()
            .map(|r| dataset::cases_batch(&study, &[r]).unwrap())
            .collect();
        let joined =
            arrow_select::concat::concat_batches(&dataset::cases_schema(&study), &one).unwrap();
        assert_eq!(
            dataset::parquet_bytes(&joined, &meta).unwrap(),
            direct.unwrap()
        );
        let per_case: Vec<RecordBatch> = trajs
            .iter()
            .map(|t| {
                dataset::trajectory_batch(&study, std::slice::from_ref(t))
                    .unwrap()
                    .unwrap()
            })
            .collect();
        let joined =
            arrow_select::concat::concat_batches(&per_case[0].schema(), &per_case).unwrap();
        assert_eq!(dataset::parquet_bytes(&joined, &meta).unwrap(), direct_traj);
    }
}
