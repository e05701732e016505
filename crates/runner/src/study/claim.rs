//! Handing out case ids: the worker threads of a run share one [`Claimer`], which walks the
//! parts in scope (all parts, or those of a static `--shard`) in order, skips finished ones,
//! claims the next free or stale one with a lease, recovers the rows its journal already holds,
//! and hands out the remaining case ids of that part. Memory is independent of the study's size
//! (a cursor over part numbers, the ids of one part at a time).
//!
//! When nothing is claimable but some part is still held by a live worker (another process, or
//! this one's other threads), the answer is [`Next::Wait`]: the run waits for that part to be
//! finished or for its lease to go stale, so a run that returns has left its scope complete.
//!
//! A study that stopped early (see `stop`) ends at its last kept part: the claimer claims no
//! part beyond it and hands out no further id of a part beyond it that it had claimed.

use super::exec::Shard;
use super::journal::{self, Recovered};
use super::layout::Layout;
use super::lease;
use super::spec::Study;
use anyhow::{Context, Result};
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// The value of a claimer's `last_part` while the study has not stopped.
pub const NOT_STOPPED: u64 = u64::MAX;

/// The parts a run works on: `first + k·stride` for k < count.
#[derive(Debug, Clone, Copy)]
pub struct Scope {
    first: u64,
    stride: u64,
    count: u64,
}

impl Scope {
    /// Every part of the study, or those of a shard.
    pub fn new(study: &Study, shard: Option<Shard>) -> Scope {
        Scope::of(study.parts(), shard)
    }
    /// Every one of `parts` parts, or those of a shard.
    pub fn of(parts: u64, shard: Option<Shard>) -> Scope {
        match shard {
            None => Scope {
                first: 0,
                stride: 1,
                count: parts,
            },
            Some(s) => Scope {
                first: s.index,
                stride: s.count,
                count: if s.index < parts {
                    (parts - s.index - 1) / s.count + 1
                } else {
                    0
                },
            },
        }
    }
    /// Number of parts in scope.
    pub fn len(&self) -> u64 {
        self.count
    }
    /// True when the scope holds no part.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// Cases in scope.
    pub fn cases(&self, study: &Study) -> u64 {
        let (cpp, last) = (study.cases_per_part(), study.parts().saturating_sub(1));
        if self.count > 0 && self.contains(last) {
            // every part holds cpp cases but the last, which holds the rest
            (self.count - 1) * cpp + (study.total() - last * cpp)
        } else {
            self.count * cpp
        }
    }
    /// The k-th part.
    pub fn part(&self, k: u64) -> u64 {
        self.first + k * self.stride
    }
    /// True when part `p` is in scope.
    pub fn contains(&self, p: u64) -> bool {
        p >= self.first
            && (p - self.first).is_multiple_of(self.stride)
            && (p - self.first) / self.stride < self.count
    }
}

/// What a worker thread does next.
#[derive(Debug, PartialEq, Eq)]
pub enum Next {
    /// Run this case.
    Case(u64),
    /// Nothing to claim now; a live worker holds a part of the scope.
    Wait,
    /// Every part of the scope is finished.
    Done,
}

/// A part just claimed, with what its journal held.
pub struct Claimed {
    /// Part.
    pub part: u64,
    /// Rows and trajectories recovered from its journal.
    pub recovered: Recovered,
}

struct Current {
    part: u64,
    next_id: u64,
    end: u64,
    skip: BTreeSet<u64>,
}

struct Cursor {
    /// Scope index below which every part is known finished.
    low: u64,
    /// Next scope index to try.
    next: u64,
    /// A part seen held by a live lease during this pass.
    live_seen: bool,
    current: Option<Current>,
    /// No more claims (the run is stopping).
    closed: bool,
}

/// The shared claimer of a run.
pub struct Claimer<'a> {
    layout: &'a Layout,
    study: &'a Study,
    scope: Scope,
    cursor: Mutex<Cursor>,
    last_part: &'a AtomicU64,
}

impl<'a> Claimer<'a> {
    /// A claimer over `scope`, up to part `last_part` ([`NOT_STOPPED`]: every part; the
    /// writer lowers it when the study stops).
    pub fn new(
        layout: &'a Layout,
        study: &'a Study,
        scope: Scope,
        last_part: &'a AtomicU64,
    ) -> Claimer<'a> {
        Claimer {
            layout,
            study,
            scope,
            last_part,
            cursor: Mutex::new(Cursor {
                low: 0,
                next: 0,
                live_seen: false,
                current: None,
                closed: false,
            }),
        }
    }

    /// The next case id; `on_claim` is called (under the claimer's lock, so before any id of
    /// the part is handed out) for every part claimed.
    pub fn next(&self, on_claim: &dyn Fn(Claimed)) -> Result<Next> {
        let mut c = self
            .cursor
            .lock()
            .map_err(|_| anyhow::anyhow!("claimer poisoned"))?;
        loop {
            if c.closed {
                return Ok(Next::Done);
            }
            let last = self.last_part.load(Ordering::SeqCst);
            if let Some(cur) = c.current.as_mut() {
                while cur.part <= last && cur.next_id < cur.end {
                    let id = cur.next_id;
                    cur.next_id += 1;
                    if !cur.skip.contains(&id) {
                        return Ok(Next::Case(id));
                    }
                }
                c.current = None;
            }
            match self.claim_next(&mut c)? {
                Some(claimed) => {
                    let range = self.study.part_range(claimed.part);
                    let skip = claimed.recovered.rows.iter().map(|r| r.0).collect();
                    c.current = Some(Current {
                        part: claimed.part,
                        next_id: range.start,
                        end: range.end,
                        skip,
                    });
                    on_claim(claimed);
                }
                None if c.live_seen => {
                    c.live_seen = false;
                    c.next = c.low;
                    return Ok(Next::Wait);
                }
                None => return Ok(Next::Done),
            }
        }
    }

    /// Stops claiming: waits for a claim in progress, then every call answers [`Next::Done`].
    pub fn close(&self) {
        if let Ok(mut c) = self.cursor.lock() {
            c.closed = true;
        }
    }

    /// Walks on from the cursor to the next part it can claim.
    fn claim_next(&self, c: &mut Cursor) -> Result<Option<Claimed>> {
        while c.next < self.scope.len() {
            let k = c.next;
            let p = self.scope.part(k);
            if p > self.last_part.load(Ordering::SeqCst) {
                break; // the study stopped before part p
            }
            c.next += 1;
            if self.layout.cases(p).exists() {
                if k == c.low {
                    c.low += 1;
                }
                continue;
            }
            let r = self.study.part_range(p);
            let what = || format!("part {p} (case ids {}..{})", r.start, r.end);
            if !lease::claim(self.layout, p).with_context(|| format!("{}: cannot claim", what()))? {
                c.live_seen = true;
                continue;
            }
            if self.layout.cases(p).exists() {
                lease::release(self.layout, p); // finished between the look and the claim
                continue;
            }
            let schema = super::dataset::cases_schema(self.study);
            let recovered = journal::recover(&self.layout.journal(p), r.clone(), &schema)
                .with_context(|| format!("{}: cannot recover its journal", what()))?;
            return Ok(Some(Claimed { part: p, recovered }));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_scopes_partition_the_parts() {
        let s = |index, count, parts| Scope::of(parts, Some(Shard { index, count }));
        for parts in [1u64, 5, 7, 12] {
            for n in 1..5u64 {
                let mut seen = vec![0; parts as usize];
                for i in 0..n {
                    let sc = s(i, n, parts);
                    for k in 0..sc.len() {
                        let p = sc.part(k);
                        assert!(p < parts && p % n == i && sc.contains(p));
                        seen[p as usize] += 1;
                    }
                }
                assert!(
                    seen.iter().all(|&c| c == 1),
                    "{parts} parts, {n} shards: {seen:?}"
                );
            }
        }
    }
}
