//! Progress of `tether study run` on stderr: an indicatif bar on a terminal, else a plain line
//! every `TETHER_PROGRESS_SECONDS` (default 10 s); nothing with `--quiet`.

use super::dataset::CaseRow;
use std::io::IsTerminal;
use std::time::Instant;

/// Progress of a run: a bar on a terminal, else a line every `TETHER_PROGRESS_SECONDS` (10 s).
pub struct Progress {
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
    /// Starts: `total` cases in scope, `done_before` already on disk.
    pub fn new(
        name: &str,
        total: u64,
        done_before: u64,
        slack: u64,
        failed: u64,
        quiet: bool,
    ) -> Self {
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
            format!(
                "{:.0} s",
                self.total.saturating_sub(self.done) as f64 / rate
            )
        } else {
            "-".into()
        };
        format!(
            "{rate:.1} cases/s, ETA {eta}, slack {}, failed {}",
            self.slack, self.failed
        )
    }

    /// One more finished case.
    pub fn update(&mut self, row: &CaseRow) {
        self.add(1, u64::from(row.slack()), u64::from(row.failed()));
    }

    /// `n` more finished cases (rows recovered from a journal count as done before this run).
    pub fn add(&mut self, n: u64, slack: u64, failed: u64) {
        self.done += n;
        self.slack += slack;
        self.failed += failed;
        if let Some(b) = &self.bar {
            b.set_position(self.done);
            b.set_message(self.text());
        } else if self.plain && self.last.elapsed().as_secs_f64() >= self.every {
            self.last = Instant::now();
            self.line();
        }
    }

    /// Rows found already finished (from a journal): not counted in this run's rate.
    pub fn recovered(&mut self, n: u64) {
        self.done_before += n;
        self.add(n, 0, 0);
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

    /// Final line.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.set_message(self.text());
            b.finish();
        } else if self.plain {
            self.line();
        }
    }
}
