//! Work claiming: a worker owns a part while it holds `leases/part-N.lease`, a small JSON file
//! created exclusively (`O_CREAT|O_EXCL`, which the file system arbitrates — also NFS v3+).
//! The holder touches the file's modification time every heartbeat; a lease whose heartbeat is
//! older than the timeout is stale, and so is one whose holder is known dead (same machine, its
//! process gone). A stale lease is taken over: renamed to a name unique to the taker (only one
//! rename of it succeeds), checked to be the lease that was judged stale (else restored with a
//! hard link, which cannot replace a newer lease), removed, and claimed afresh.
//!
//! Rows are a pure function of the spec, so even two workers computing one part (a holder that
//! was judged dead but was not) write identical bytes: a lease saves work, it does not guard
//! correctness.

use super::layout::{Layout, Owner};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;
use std::time::{Duration, SystemTime};

/// Default lease timeout: a heartbeat older than this makes a lease stale.
pub const DEFAULT_TIMEOUT_S: f64 = 60.0;

/// The lease timeout: `TETHER_LEASE_TIMEOUT_S` if set to a positive number, else 60 s.
pub fn timeout() -> Duration {
    std::env::var("TETHER_LEASE_TIMEOUT_S")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0 && *v < 1e9)
        .map_or(
            Duration::from_secs_f64(DEFAULT_TIMEOUT_S),
            Duration::from_secs_f64,
        )
}

/// Heartbeat interval: a sixth of the timeout (at least 0.2 s).
pub fn heartbeat() -> Duration {
    (timeout() / 6).max(Duration::from_millis(200))
}

/// The content of a lease file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Lease {
    /// Part.
    pub part: u64,
    /// Holder.
    pub owner: Owner,
    /// When it was claimed (UTC).
    pub since_utc: String,
}

/// What a lease file says about its part.
#[derive(Debug, Clone)]
pub enum State {
    /// No lease.
    Free,
    /// Held by a live (or not provably dead) worker; age of its heartbeat.
    Live(Option<Lease>, Duration),
    /// Held by a dead worker or one whose heartbeat is older than the timeout.
    Stale(Option<Lease>, String),
}

fn read_lease(path: &Path) -> Option<Lease> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// The state of the lease of part `p`.
pub fn state(layout: &Layout, p: u64) -> State {
    state_of(&layout.lease(p), timeout())
}

/// The state of the lease file at `path`.
pub fn state_of(path: &Path, timeout: Duration) -> State {
    let Ok(meta) = std::fs::metadata(path) else {
        return State::Free;
    };
    let age = meta
        .modified()
        .ok()
        .and_then(|m| SystemTime::now().duration_since(m).ok())
        .unwrap_or_default();
    let lease = read_lease(path);
    if age > timeout {
        let why = format!("heartbeat {:.0} s old", age.as_secs_f64());
        return State::Stale(lease, why);
    }
    match &lease {
        Some(l) if l.owner.alive() == Some(false) => {
            let why = format!("holder {} is gone", l.owner.display());
            State::Stale(lease, why)
        }
        _ => State::Live(lease, age),
    }
}

/// Tries to claim part `p` for this process: Ok(true) when claimed.
pub fn claim(layout: &Layout, p: u64) -> Result<bool> {
    match state(layout, p) {
        State::Free => create(layout, p),
        State::Live(..) => Ok(false),
        State::Stale(judged, _) => take_over(layout, p, judged),
    }
}

fn create(layout: &Layout, p: u64) -> Result<bool> {
    let path = layout.lease(p);
    let lease = Lease {
        part: p,
        owner: Owner::me(),
        since_utc: super::manifest::utc(SystemTime::now()),
    };
    let mut f = match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&path)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => return Ok(false),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot create", path.display())),
    };
    let text = serde_json::to_string(&lease)? + "\n";
    if let Err(e) = f.write_all(text.as_bytes()) {
        // A lease without its text looks live to every worker until its heartbeat times out:
        // the file is ours (created exclusively an instant ago), so it goes.
        drop(f);
        let _ = std::fs::remove_file(&path);
        return Err(e).with_context(|| format!("{}: cannot write", path.display()));
    }
    Ok(true)
}

fn take_over(layout: &Layout, p: u64, judged: Option<Lease>) -> Result<bool> {
    let path = layout.lease(p);
    let grave = layout
        .tmp()
        .join(format!("{}.stale-lease-{p}", Owner::me().tag()));
    if std::fs::rename(&path, &grave).is_err() {
        return Ok(false); // another worker took it over first
    }
    let taken = read_lease(&grave);
    let same = match (&taken, &judged) {
        (Some(a), Some(b)) => a.owner == b.owner,
        (None, None) => true,
        _ => false,
    };
    if !same {
        // A newer lease was renamed away: put it back unless yet another one exists by now.
        let _ = std::fs::hard_link(&grave, &path);
        let _ = std::fs::remove_file(&grave);
        return Ok(false);
    }
    let _ = std::fs::remove_file(&grave);
    create(layout, p)
}

/// True when this process holds the lease of part `p`.
pub fn held(layout: &Layout, p: u64) -> bool {
    read_lease(&layout.lease(p)).is_some_and(|l| l.owner == Owner::me())
}

/// Heartbeat: touches the lease of part `p` if this process holds it; false if it does not.
pub fn touch(layout: &Layout, p: u64) -> bool {
    if !held(layout, p) {
        return false;
    }
    std::fs::OpenOptions::new()
        .write(true)
        .open(layout.lease(p))
        .and_then(|f| f.set_modified(SystemTime::now()))
        .is_ok()
}

/// Gives the lease of part `p` up (only if this process holds it).
pub fn release(layout: &Layout, p: u64) {
    if held(layout, p) {
        let _ = std::fs::remove_file(layout.lease(p));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn claim_is_exclusive_and_a_dead_holders_lease_is_taken_over() {
        let t = tempfile::tempdir().unwrap();
        let layout = Layout::new(t.path());
        layout.create_subdirs().unwrap();
        assert!(claim(&layout, 3).unwrap());
        assert!(
            !claim(&layout, 3).unwrap(),
            "a live lease of our own is not claimed twice"
        );
        assert!(matches!(state(&layout, 3), State::Live(Some(_), _)));
        assert!(touch(&layout, 3));
        // A lease written by a process of this machine that no longer exists.
        let mut dead = Owner::me();
        dead.start_ticks += 1;
        let lease = Lease {
            part: 4,
            owner: dead,
            since_utc: "x".into(),
        };
        std::fs::write(layout.lease(4), serde_json::to_string(&lease).unwrap()).unwrap();
        assert!(matches!(state(&layout, 4), State::Stale(..)));
        assert!(!touch(&layout, 4), "not ours");
        assert!(claim(&layout, 4).unwrap());
        assert!(held(&layout, 4));
        // A lease of another machine is live until its heartbeat is older than the timeout.
        let mut remote = Owner::me();
        remote.host_id = "elsewhere".into();
        let lease = Lease {
            part: 5,
            owner: remote,
            since_utc: "x".into(),
        };
        let path = layout.lease(5);
        std::fs::write(&path, serde_json::to_string(&lease).unwrap()).unwrap();
        assert!(!claim(&layout, 5).unwrap());
        let old = SystemTime::now() - Duration::from_secs(3600);
        std::fs::File::options()
            .write(true)
            .open(&path)
            .unwrap()
            .set_modified(old)
            .unwrap();
        assert!(matches!(state_of(&path, timeout()), State::Stale(..)));
        assert!(claim(&layout, 5).unwrap());
        release(&layout, 3);
        assert!(matches!(state(&layout, 3), State::Free));
        let left: Vec<_> = std::fs::read_dir(layout.tmp()).unwrap().collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn a_claim_on_a_full_disk_fails_and_leaves_no_lease() {
        let t = tempfile::tempdir().unwrap();
        let disk = t.path().join("disk");
        std::fs::create_dir(&disk).unwrap();
        // A one-page file system (needs root; skipped elsewhere).
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=4k", "tmpfs"])
            .arg(&disk)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|st| st.success());
        if !mounted {
            eprintln!("skipped: cannot mount a small tmpfs (not root)");
            return;
        }
        let layout = Layout::new(&disk);
        let made = layout.create_subdirs();
        // Fill the page: the lease's inode can still be created, its text cannot be written.
        let filled = std::fs::write(disk.join("filler"), vec![0_u8; 4096]);
        let claimed = claim(&layout, 2).map_err(|e| format!("{e:#}"));
        let (path, lease_left) = (layout.lease(2), layout.lease(2).exists());
        let _ = std::process::Command::new("umount").arg(&disk).status();
        made.unwrap();
        filled.unwrap();
        let err = claimed.expect_err("a lease that cannot be written is not a claim");
        assert!(err.contains(&format!("{}", path.display())), "{err}");
        assert!(err.contains("No space left"), "{err}");
        // An empty lease would look live to every worker (and make the manifest say
        // `running`) until its heartbeat timed out.
        assert!(!lease_left, "an empty lease was left behind");
    }
}
