//! Many workers into one dataset directory, from the outside: 8 processes started together, 20
//! SIGKILLs of a study whose parts hold slow cases (progress after every restart), SIGTERM
//! within a second whatever the case durations, a flipped bit / a foreign part / a duplicate
//! part / a foreign file each refused with exit 2 naming the file, `--force` refused while
//! another worker is live (and never deleting files it did not write), `status` of an
//! incomplete dataset (exit 3), and `merge` of two static shards. Every final dataset is
//! compared with a one-process run of the same spec, part file by part file, byte for byte.
//! (The same scenarios on a real Slurm cluster: scripts/slurm/test.sh.) The helpers that start
//! and inspect workers are shared with `stopping`.

use crate::run_refused;
pub(crate) use crate::{bin, run, run_ok, s, write_spec};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tether_runner::study::dataset::list_parts;

/// 10 km retrievals, tens of ms each, 4 per part.
const QUICK: &str = r#"
[study]
name = "quick"
seed = 5
cases = 40
cases_per_part = 4

[base.set]
"initial.length_m" = 10000.0

[sample]
"initial.alpha_rad" = { dist = "truncated_normal", mean = -0.1, std = 0.02, lo = -0.2, hi = 0.0 }
"initial.beta_rad" = { dist = "truncated_normal", mean = 0.1, std = 0.02, lo = 0.0, hi = 0.2 }

[trajectories]
first = 3
sample_interval_s = 200
"#;

/// Slow cases (a 0.1 s step cap: about 1e5 steps each, a few tenths of a second) in parts of 16,
/// so a part takes several seconds on one thread.
const SLOW: &str = r#"
[study]
name = "slowparts"
seed = 9
cases = 48
cases_per_part = 16

[base.set]
"initial.length_m" = 10000.0
"solver.max_step_s" = 0.1

[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.15, hi = -0.05 }
"#;

pub(crate) fn spawn(spec: &Path, out: &Path, threads: &str) -> Child {
    Command::new(bin())
        .args([
            "study",
            "run",
            s(spec),
            "--out",
            s(out),
            "--threads",
            threads,
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `(part number, bytes)` of every case and trajectory part file and part record.
pub(crate) fn files(dir: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["cases", "trajectories"] {
        for (p, path) in list_parts(&dir.join(sub)).unwrap() {
            out.push((sub.to_string(), p, std::fs::read(path).unwrap()));
        }
    }
    for e in std::fs::read_dir(dir.join("parts")).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().to_string();
        out.push((name, 0, std::fs::read(e.path()).unwrap()));
    }
    out.sort();
    out
}

pub(crate) fn status(dir: &Path) -> (Option<i32>, serde_json::Value) {
    let o = run(&["study", "status", s(dir), "--json"]);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o.status.code(), v)
}

/// Rows finished: in part files plus in journals (read in this process: polling must not load
/// the machine).
pub(crate) fn progress(dir: &Path) -> u64 {
    tether_runner::study::status::rows_done(dir).unwrap_or(0)
}

pub(crate) fn wait_for(what: &str, limit_s: u64, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(
            t0.elapsed() < Duration::from_secs(limit_s),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn leases(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("leases")).map_or(0, |r| r.count())
}

pub(crate) fn assert_clean(dir: &Path) {
    for sub in ["leases", "journal", ".tmp"] {
        let left: Vec<_> = std::fs::read_dir(dir.join(sub)).unwrap().collect();
        assert!(left.is_empty(), "{sub}/ not empty: {left:?}");
    }
}

#[test]
fn eight_processes_started_together_write_the_one_process_bytes() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "quick.toml", QUICK);
    let one = t.path().join("one");
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&one),
        "--threads",
        "1",
        "--quiet",
    ]);
    let shared = t.path().join("shared");
    let children: Vec<Child> = (0..8).map(|_| spawn(&spec, &shared, "1")).collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(files(&one), files(&shared));
    let (code, v) = status(&shared);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["content_sha256"], status(&one).1["content_sha256"]);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(shared.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "complete");
    assert_eq!(m["cases_on_disk"], 40);
    assert_eq!(m["runs"].as_array().unwrap().len(), 8);
    let written: u64 = m["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["parts_written"].as_u64().unwrap())
        .sum();
    assert_eq!(written, 10, "every part written once: {m}");
    assert_clean(&shared);
    // No initialisation leftovers beside the directory.
    let beside: Vec<String> = std::fs::read_dir(t.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains("tether-init"))
        .collect();
    assert!(beside.is_empty(), "{beside:?}");
}

#[test]
fn twenty_sigkills_each_make_progress_and_the_rows_are_the_one_process_rows() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "slow.toml", SLOW);
    let one = t.path().join("one");
    let reference = std::thread::scope(|sc| {
        let h = sc.spawn(|| {
            run_ok(&[
                "study",
                "run",
                s(&spec),
                "--out",
                s(&one),
                "--threads",
                "1",
                "--quiet",
            ])
        });
        let killed = t.path().join("killed");
        let mut last = 0;
        for i in 0..20 {
            let mut c = spawn(&spec, &killed, "1");
            // Kill as soon as this process has finished a row, and at the latest after 6 s:
            // a part of 16 such cases takes far longer, so before journals no kill ever
            // made progress.
            let t0 = Instant::now();
            while progress(&killed) <= last && t0.elapsed() < Duration::from_secs(6) {
                std::thread::sleep(Duration::from_millis(100));
            }
            c.kill().unwrap();
            c.wait().unwrap();
            let now = progress(&killed);
            assert!(
                now > last,
                "kill {i}: no progress ({now} rows after {last})"
            );
            assert!(
                now < 40,
                "kill {i}: the study finished before it was killed"
            );
            last = now;
        }
        h.join().unwrap();
        killed
    });
    let killed = reference;
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&killed),
        "--threads",
        "2",
        "--quiet",
    ]);
    assert_eq!(files(&one), files(&killed));
    assert_eq!(status(&killed).0, Some(0));
    assert_clean(&killed);
}

#[test]
fn sigterm_stops_within_a_second_keeping_finished_rows() {
    let t = tempfile::tempdir().unwrap();
    // Cases of a second or more: the run must not wait for them.
    let spec = write_spec(
        t.path(),
        "slower.toml",
        &SLOW.replace(
            "\"solver.max_step_s\" = 0.1",
            "\"solver.max_step_s\" = 0.02",
        ),
    );
    let out = t.path().join("out");
    let c = spawn(&spec, &out, "2");
    wait_for("a lease", 30, || leases(&out) > 0);
    std::thread::sleep(Duration::from_millis(300));
    let t0 = Instant::now();
    let st = Command::new("kill")
        .args(["-TERM", &c.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = c.wait_with_output().unwrap();
    let took = t0.elapsed();
    assert_eq!(
        o.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(took < Duration::from_secs(1), "SIGTERM took {took:?}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "interrupted", "{m}");
    assert_eq!(m["parts_in_progress"], 0, "leases released: {m}");
    assert_eq!(leases(&out), 0);
    let left: Vec<_> = std::fs::read_dir(out.join(".tmp")).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
}

fn flip_bit(path: &Path, at: usize) {
    let mut b = std::fs::read(path).unwrap();
    b[at] ^= 0x10;
    std::fs::write(path, b).unwrap();
}

/// Every reader refuses the dataset with exit 2 and a message naming `file`.
fn refused(dir: &Path, spec: &Path, file: &str) {
    let cases = [
        vec!["study", "status", s(dir)],
        vec!["study", "summarize", s(dir)],
        vec!["study", "rerun", s(dir), "--case", "0"],
        vec![
            "study",
            "run",
            s(spec),
            "--out",
            s(dir),
            "--resume",
            "--quiet",
        ],
    ];
    for args in cases {
        let o = run(&args);
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(o.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.contains(file), "{args:?}: expected {file} in: {text}");
        assert!(!text.contains("panicked"), "{text}");
    }
}

#[test]
fn flipped_bit_foreign_part_duplicate_part_and_foreign_file_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "quick.toml",
        &QUICK.replace("cases = 40", "cases = 12"),
    );
    let other = write_spec(
        t.path(),
        "other.toml",
        &QUICK
            .replace("cases = 40", "cases = 12")
            .replace("seed = 5", "seed = 6"),
    );
    let good = t.path().join("good");
    let foreign = t.path().join("foreign");
    run_ok(&["study", "run", s(&spec), "--out", s(&good), "--quiet"]);
    run_ok(&["study", "run", s(&other), "--out", s(&foreign), "--quiet"]);
    let fresh = |name: &str| {
        let d = t.path().join(name);
        let o = Command::new("cp")
            .args(["-r", s(&good), s(&d)])
            .status()
            .unwrap();
        assert!(o.success());
        d
    };
    // One flipped bit in the middle of a part (its data pages).
    let d = fresh("flipped");
    let part = d.join("cases/part-000001.parquet");
    let len = std::fs::metadata(&part).unwrap().len() as usize;
    flip_bit(&part, len / 2);
    refused(&d, &spec, "part-000001.parquet");
    // A part of another study (seed) copied in, with and without its record.
    let d = fresh("foreign-part");
    std::fs::copy(
        foreign.join("cases/part-000002.parquet"),
        d.join("cases/part-000002.parquet"),
    )
    .unwrap();
    refused(&d, &spec, "part-000002.parquet");
    std::fs::copy(
        foreign.join("parts/part-000002.json"),
        d.join("parts/part-000002.json"),
    )
    .unwrap();
    refused(&d, &spec, "part-000002.parquet");
    // A part copied under another number, in range and beyond the last part.
    let d = fresh("duplicate");
    std::fs::copy(
        d.join("cases/part-000000.parquet"),
        d.join("cases/part-000001.parquet"),
    )
    .unwrap();
    refused(&d, &spec, "part-000001.parquet");
    let d = fresh("extra");
    std::fs::copy(
        d.join("cases/part-000000.parquet"),
        d.join("cases/part-000007.parquet"),
    )
    .unwrap();
    refused(&d, &spec, "part-000007.parquet");
    // A file that is not a part at all.
    let d = fresh("notes");
    std::fs::write(d.join("cases/part-000001 (copy).parquet"), "x").unwrap();
    refused(&d, &spec, "part-000001 (copy).parquet");
    // The untouched dataset passes.
    assert_eq!(status(&good).0, Some(0));
    run_ok(&["study", "summarize", s(&good)]);
}

#[test]
fn force_is_refused_while_another_worker_is_live_and_keeps_foreign_files() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "slow.toml",
        &SLOW.replace("cases = 48", "cases = 4"),
    );
    let out = t.path().join("out");
    let c = spawn(&spec, &out, "1");
    wait_for("a lease", 30, || leases(&out) > 0);
    let o = run(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--force",
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("live lease"), "{err}");
    let o = c.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        status(&out).0,
        Some(0),
        "the running worker was not disturbed"
    );
    // Now --force may start over; a user's files stay where they are.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("cases/README"), "mine too").unwrap();
    let quick = write_spec(
        t.path(),
        "quick.toml",
        &QUICK.replace("cases = 40", "cases = 8"),
    );
    let o = run(&[
        "study",
        "run",
        s(&quick),
        "--out",
        s(&out),
        "--force",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("cases/README")).unwrap(),
        "mine too"
    );
    assert!(std::fs::read_to_string(out.join("study.toml"))
        .unwrap()
        .contains("quick"));
    let (code, v) = status(&out);
    assert_eq!(
        code,
        Some(2),
        "the kept file is not part of the dataset: {v}"
    );
    assert!(v["problems"].to_string().contains("README"), "{v}");
}

#[test]
fn incomplete_datasets_are_reported_and_shards_merge_to_the_one_process_bytes() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "quick.toml",
        &QUICK.replace("cases = 40", "cases = 20"),
    );
    let one = t.path().join("one");
    run_ok(&["study", "run", s(&spec), "--out", s(&one), "--quiet"]);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&a),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&b),
        "--shard",
        "1/2",
        "--quiet",
    ]);
    let (code, v) = status(&a);
    assert_eq!(code, Some(3), "{v}");
    assert_eq!(v["status"], "incomplete");
    assert_eq!(v["missing_parts"], 2, "parts 1 and 3 of 5: {v}");
    let o = run(&["study", "summarize", s(&a)]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--allow-incomplete"));
    let o = run(&["study", "summarize", s(&a), "--allow-incomplete", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["groups"][0]["cases"], 12);
    let merged = t.path().join("merged");
    let text = run_ok(&["study", "merge", s(&merged), s(&a), s(&b)]);
    assert!(text.contains("complete"), "{text}");
    assert_eq!(files(&one), files(&merged));
    assert_eq!(status(&merged).0, Some(0));
    // Another spec's dataset cannot be merged in.
    let other = write_spec(
        t.path(),
        "other.toml",
        &QUICK.replace("seed = 5", "seed = 6"),
    );
    let c = t.path().join("c");
    run_ok(&[
        "study",
        "run",
        s(&other),
        "--out",
        s(&c),
        "--shard",
        "0/9",
        "--quiet",
    ]);
    run_refused(&["study", "merge", s(&merged), s(&c)], "another study");
}

#[test]
fn a_billion_case_study_runs_one_shard_and_too_many_parts_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let text = r#"
[study]
name = "big"
seed = 1
cases = 1000000000
cases_per_part = 1000
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 100.0
[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.15, hi = -0.05 }
"#;
    let spec = write_spec(t.path(), "big.toml", text);
    let out = t.path().join("big");
    // One part of a million: nothing is held per case or per part of the whole study.
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--shard",
        "7/1000000",
        "--quiet",
    ]);
    let (code, v) = status(&out);
    assert_eq!(code, Some(3), "{v}");
    assert_eq!(v["cases_on_disk"], 1000);
    assert_eq!(v["missing_parts"], 999_999);
    assert_eq!(v["missing_first"][0], 0);
    // 2^40 cases in parts of 16: more parts than a run can walk, refused before anything is written.
    let huge = write_spec(
        t.path(),
        "huge.toml",
        &text
            .replace("cases = 1000000000", "cases = 1099511627776")
            .replace("cases_per_part = 1000", "cases_per_part = 16"),
    );
    let out = t.path().join("huge");
    let o = run(&["study", "run", s(&huge), "--out", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cases_per_part"), "{err}");
    assert!(!out.exists());
}

/// A 300 kB tmpfs mounted at `dir/disk` (needs root: None, with a note, elsewhere).
fn small_disk(dir: &Path) -> Option<std::path::PathBuf> {
    let disk = dir.join("disk");
    std::fs::create_dir(&disk).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=300k", "tmpfs", s(&disk)])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|st| st.success());
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs (not root)");
    }
    mounted.then_some(disk)
}

#[test]
fn a_full_disk_names_the_part_and_leaves_a_true_manifest_and_no_temporaries() {
    let t = tempfile::tempdir().unwrap();
    let Some(disk) = small_disk(t.path()) else {
        return;
    };
    let text = QUICK.replace("cases = 40", "cases = 400").replace(
        "first = 3\nsample_interval_s = 200",
        "first = 400\nsample_interval_s = 10",
    );
    let spec = write_spec(t.path(), "full.toml", &text);
    let out = disk.join("d");
    let o = run(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let manifest = std::fs::read_to_string(out.join("manifest.json")).ok();
    let tmp: Vec<_> = std::fs::read_dir(out.join(".tmp")).unwrap().collect();
    let (_, v) = status(&out);
    let _ = Command::new("umount").arg(s(&disk)).status();
    assert_eq!(o.status.code(), Some(1), "a runtime fault: {err}");
    // Which part meets the full disk first depends on timing (journals share the space);
    // the message must name that part with its own case ids.
    assert!(err.contains("No space left"), "{err}");
    let named = err.split("part ").skip(1).find_map(|rest| {
        let (p, rest) = rest.split_once(" (case ids ")?;
        let (a, rest) = rest.split_once("..")?;
        let (b, _) = rest.split_once(')')?;
        Some((
            p.parse::<u64>().ok()?,
            a.parse::<u64>().ok()?,
            b.parse::<u64>().ok()?,
        ))
    });
    let Some((p, a, b)) = named else {
        panic!("no part named: {err}");
    };
    assert_eq!((a, b), (4 * p, 4 * p + 4), "{err}");
    assert!(tmp.is_empty(), "stray temporaries: {tmp:?}");
    assert_eq!(v["problems"].as_array().map(Vec::len), Some(0), "{v}");
    if let Some(m) = manifest {
        let m: serde_json::Value = serde_json::from_str(&m).unwrap();
        assert_eq!(m["status"], "interrupted", "{m}");
        assert_eq!(m["cases_on_disk"], v["cases_on_disk"], "{m}");
    }
}

#[test]
fn a_disk_full_before_the_first_claim_names_that_part_and_leaves_no_lease() {
    let t = tempfile::tempdir().unwrap();
    let Some(disk) = small_disk(t.path()) else {
        return;
    };
    let spec = write_spec(t.path(), "quick.toml", QUICK);
    let out = disk.join("d");
    let first = run(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--shard",
        "1/10",
        "--quiet",
    ]);
    // Then fill the disk: the next lease's file can be created, its text cannot be written.
    let filled = Command::new("dd")
        .args(["if=/dev/zero", "bs=4k"])
        .arg(format!("of={}", disk.join("filler").display()))
        .stderr(Stdio::null())
        .status();
    let o = run(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let leases: Vec<_> = std::fs::read_dir(out.join("leases")).unwrap().collect();
    let (_, v) = status(&out);
    let _ = Command::new("umount").arg(s(&disk)).status();
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(filled.is_ok());
    assert_eq!(o.status.code(), Some(1), "a runtime fault: {err}");
    assert!(
        err.contains("part 0 (case ids 0..4): cannot claim"),
        "{err}"
    );
    assert!(err.contains("No space left"), "{err}");
    // An empty lease would look live to every worker until its heartbeat timed out.
    assert!(leases.is_empty(), "leases left: {leases:?}");
    assert_eq!(v["in_progress"].as_array().map(Vec::len), Some(0), "{v}");
    assert_eq!(v["cases_on_disk"], 4, "{v}");
}
