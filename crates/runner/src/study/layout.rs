//! Where everything of a dataset directory lives, who a worker process is, and the one way files
//! are written: to a name unique to the writing process under `.tmp/`, synced, renamed into
//! place, and removed again if anything fails (so a full disk leaves no stray temporaries).
//!
//! Layout of `DIR/`:
//! - `study.toml` — the canonical spec as run (written first, before anything else exists);
//! - `manifest.json` — a snapshot of the dataset's state, rewritten by each run as it ends;
//! - `cases/part-NNNNNN.parquet` — part p holds case ids p·k … p·k+k−1 (only finished parts);
//! - `trajectories/part-NNNNNN.parquet` — the retained time histories of the same part;
//! - `parts/part-NNNNNN.json` — the part's record: spec hash, case ids, rows, SHA-256 of its files;
//! - `leases/part-NNNNNN.lease` — the claim of the worker computing the part (heartbeat: mtime);
//! - `journal/part-NNNNNN.jnl` — finished rows of a part in progress (append-only, checksummed);
//! - `runs/*.json` — one record per invocation that ended (cleanly or with an error);
//! - `stop.json` — where a study with a `[study] stop` rule stopped, and why (see `stop`);
//! - `.tmp/` — in-flight files, named `<host>-<machine>.<pid>.<nonce>.*` by the process that
//!   writes them.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The paths of a dataset directory.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The directory.
    pub root: PathBuf,
}

/// The subdirectories a study creates (and `--force` may remove when they are left empty).
pub const SUBDIRS: &[&str] = &[
    "cases",
    "trajectories",
    "parts",
    "leases",
    "journal",
    "runs",
    ".tmp",
];

impl Layout {
    /// Layout of `root`.
    pub fn new(root: &Path) -> Layout {
        Layout {
            root: root.to_path_buf(),
        }
    }
    /// `study.toml`.
    pub fn study_toml(&self) -> PathBuf {
        self.root.join("study.toml")
    }
    /// `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.root.join("manifest.json")
    }
    /// `stop.json`.
    pub fn stop(&self) -> PathBuf {
        self.root.join("stop.json")
    }
    /// A subdirectory.
    pub fn sub(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
    /// `cases/part-N.parquet`.
    pub fn cases(&self, p: u64) -> PathBuf {
        self.sub("cases").join(part_file(p, "parquet"))
    }
    /// `trajectories/part-N.parquet`.
    pub fn trajectories(&self, p: u64) -> PathBuf {
        self.sub("trajectories").join(part_file(p, "parquet"))
    }
    /// `parts/part-N.json`.
    pub fn record(&self, p: u64) -> PathBuf {
        self.sub("parts").join(part_file(p, "json"))
    }
    /// `leases/part-N.lease`.
    pub fn lease(&self, p: u64) -> PathBuf {
        self.sub("leases").join(part_file(p, "lease"))
    }
    /// `journal/part-N.jnl`.
    pub fn journal(&self, p: u64) -> PathBuf {
        self.sub("journal").join(part_file(p, "jnl"))
    }
    /// `.tmp/`.
    pub fn tmp(&self) -> PathBuf {
        self.sub(".tmp")
    }
    /// Creates the subdirectories (idempotent: every worker may do it).
    pub fn create_subdirs(&self) -> std::io::Result<()> {
        for s in SUBDIRS {
            std::fs::create_dir_all(self.sub(s))?;
        }
        Ok(())
    }
}

/// `part-NNNNNN.EXT`.
pub fn part_file(p: u64, ext: &str) -> String {
    format!("part-{p:06}.{ext}")
}

/// The part number of `part-NNNNNN.EXT` (None for any other name).
pub fn parse_part_file(name: &str, ext: &str) -> Option<u64> {
    let digits = name
        .strip_prefix("part-")?
        .strip_suffix(ext)?
        .strip_suffix('.')?;
    if digits.len() < 6 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let p: u64 = digits.parse().ok()?;
    (part_file(p, ext) == name).then_some(p)
}

/// Who a worker process is: enough to tell, on the same machine, whether it is still alive.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Owner {
    /// Host name (for people).
    pub hostname: String,
    /// Machine identity: host name, boot id and PID namespace (a PID means something only
    /// within one of these).
    pub host_id: String,
    /// Process id.
    pub pid: u32,
    /// Start time of the process in clock ticks since boot (guards against PID reuse).
    pub start_ticks: u64,
    /// Random number unique to this process.
    pub nonce: String,
}

fn read_trim(path: &str) -> Option<String> {
    std::fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

/// Field 22 (start time) of `/proc/PID/stat`.
fn start_ticks(pid: &str) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is parenthesised and may hold spaces: count after its end.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

impl Owner {
    /// This process.
    pub fn me() -> Owner {
        static ME: std::sync::OnceLock<Owner> = std::sync::OnceLock::new();
        ME.get_or_init(|| {
            let hostname = read_trim("/proc/sys/kernel/hostname")
                .or_else(|| std::env::var("HOSTNAME").ok())
                .unwrap_or_else(|| "unknown-host".into());
            let boot = read_trim("/proc/sys/kernel/random/boot_id").unwrap_or_default();
            let pidns = std::fs::read_link("/proc/self/ns/pid")
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            Owner {
                host_id: format!("{hostname}/{boot}/{pidns}"),
                hostname,
                pid: std::process::id(),
                start_ticks: start_ticks("self").unwrap_or(0),
                nonce: format!("{:016x}", rand::random::<u64>()),
            }
        })
        .clone()
    }

    /// `host.pid.nonce`: the prefix of this process's temporary files.
    pub fn tag(&self) -> String {
        let host: String = self
            .hostname
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("{host}.{}.{}", self.pid, self.nonce)
    }

    /// `host:pid`, for messages.
    pub fn display(&self) -> String {
        format!("{}:{}", self.hostname, self.pid)
    }

    /// Some(false) when this owner is known to be dead (same machine, and its process is gone
    /// or its PID now belongs to another process); None when that cannot be told from here.
    pub fn alive(&self) -> Option<bool> {
        if self.host_id != Owner::me().host_id || self.start_ticks == 0 {
            return None;
        }
        Some(start_ticks(&self.pid.to_string()) == Some(self.start_ticks))
    }
}

/// Writes `bytes` to `.tmp/<owner tag>.<what>` and renames it to `dest`; on any failure the
/// temporary file is removed and the error names `what`.
pub fn publish(layout: &Layout, what: &str, dest: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = layout
        .tmp()
        .join(format!("{}.{}", Owner::me().tag(), dest_name(dest)));
    crate::atomic::write_via(&tmp, dest, |t| crate::atomic::write_bytes(t, bytes))
        .with_context(|| format!("{what}: cannot write {}", dest.display()))
}

fn dest_name(dest: &Path) -> String {
    dest.file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "file".into())
}

/// Creates `path`, writes `bytes` and syncs it.
pub fn write_synced(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = std::fs::File::create(path)
        .with_context(|| format!("{}: cannot create", path.display()))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Removes this process's leftovers in `.tmp/` and those of dead processes of this machine.
pub fn clean_tmp(layout: &Layout) {
    let me = Owner::me();
    let Ok(rd) = std::fs::read_dir(layout.tmp()) else {
        return;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let mut f = name.splitn(4, '.');
        let (Some(host), Some(pid), Some(_nonce)) = (f.next(), f.next(), f.next()) else {
            continue;
        };
        let mine = name.starts_with(&me.tag());
        let same_host = host == me.tag().split('.').next().unwrap_or("");
        // The host field carries a hash of the machine identity (boot id, PID namespace), so
        // on a match the PID is meaningful.
        let dead = same_host
            && pid
                .parse::<u32>()
                .is_ok_and(|p| !Path::new(&format!("/proc/{p}")).exists());
        if mine || dead {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// SHA-256 of a file, hex, with its size in bytes.
pub fn sha256_file(path: &Path) -> Result<(String, u64)> {
    use sha2::Digest;
    let mut f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = std::io::Read::read(&mut f, &mut buf)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((hex(&h.finalize()), n))
}

/// SHA-256 of bytes, hex.
pub fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex(&sha2::Sha256::digest(bytes))
}

/// Lower-case hex.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_file_names_round_trip_and_reject_lookalikes() {
        assert_eq!(part_file(7, "parquet"), "part-000007.parquet");
        assert_eq!(parse_part_file("part-000007.parquet", "parquet"), Some(7));
        assert_eq!(
            parse_part_file("part-1234567.parquet", "parquet"),
            Some(1_234_567)
        );
        for bad in [
            "part-7.parquet",
            "part-0000007.parquet",
            "part-000007.parquet.bak",
            "part-000007 (1).parquet",
            "part-+00007.parquet",
        ] {
            assert_eq!(parse_part_file(bad, "parquet"), None, "{bad}");
        }
    }

    #[test]
    fn this_process_is_alive_and_a_dead_pid_is_not() {
        let me = Owner::me();
        assert_eq!(me.alive(), Some(true));
        let mut gone = me.clone();
        gone.start_ticks += 1; // same PID, another process start: PID reuse
        assert_eq!(gone.alive(), Some(false));
        let mut remote = me;
        remote.host_id = "elsewhere".into();
        assert_eq!(remote.alive(), None);
    }
}
