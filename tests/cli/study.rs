//! `tether study …` from the outside: determinism across thread counts and shards (row sets
//! and part files compared bit for bit), resume after SIGKILL and after SIGTERM with exactly
//! the uninterrupted row set, isolation of failing cases, each class of bad input (exit 2,
//! nothing written), directory protection, summarize (Wilson interval of a known count),
//! rerun, trajectory retention, and the shipped specs.
//!
//! The studies are tiny (10 km retrievals or short time limits) so the whole file runs in
//! well under a minute on 2 cores.

use crate::{repo, run_ok, run_refused, s, tether, write_spec};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tether_runner::study::dataset::{list_parts, read_cases, read_file, Cell};

/// Short cases (3000 s time limit): a few ms each.
const TINY: &str = r#"
[study]
name = "tiny"
description = "test study"
seed = 7
design = "latin_hypercube"
cases = 40
cases_per_part = 6

[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sample]
"initial.alpha_rad" = { dist = "normal", mean = -0.1, std = 0.03 }
"initial.beta_rad" = { dist = "uniform", lo = 0.0, hi = 0.2 }
"environment.density_scale" = { dist = "lognormal", mu = 0.0, sigma = 0.3 }
"tether.modes" = { dist = "choice", values = [2, 3] }

[trajectories]
first = 2
sample_interval_s = 100
"#;

/// Full 10 km retrievals (tens of ms each): long enough to interrupt.
const SLOW: &str = r#"
[study]
name = "slow"
seed = 11
cases = 160
cases_per_part = 4

[base.set]
"initial.length_m" = 10000.0

[sample]
"initial.alpha_rad" = { dist = "truncated_normal", mean = -0.1, std = 0.02, lo = -0.2, hi = 0.0 }
"initial.beta_rad" = { dist = "truncated_normal", mean = 0.1, std = 0.02, lo = 0.0, hi = 0.2 }
"#;

fn part_bytes(dir: &Path) -> Vec<(u64, Vec<u8>)> {
    list_parts(&dir.join("cases"))
        .unwrap()
        .into_iter()
        .map(|(p, path)| (p, std::fs::read(path).unwrap()))
        .collect()
}

#[test]
fn check_reports_the_case_count() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "tiny.toml", TINY);
    let out = run_ok(&["study", "check", s(&spec)]);
    assert!(
        out.contains("cases: 40 = 1 cell(s) x 40 replicate(s), in 7 part(s) of 6"),
        "{out}"
    );
    assert!(out.contains("initial__alpha_rad"), "{out}");
}

/// Runs `spec` with 1 and 2 threads, as 3 shards into one directory, under SLURM array
/// variables and as one static shard: the directories (one, two, shards, slurm, shard1).
fn run_every_way(t: &Path, spec: &Path) -> [PathBuf; 5] {
    let one = t.join("one");
    let two = t.join("two");
    let shared = t.join("shards");
    run_ok(&[
        "study",
        "run",
        s(spec),
        "--out",
        s(&one),
        "--threads",
        "1",
        "--quiet",
    ]);
    run_ok(&[
        "study",
        "run",
        s(spec),
        "--out",
        s(&two),
        "--threads",
        "2",
        "--quiet",
    ]);
    for i in 0..3 {
        let shard = format!("{i}/3");
        run_ok(&[
            "study",
            "run",
            s(spec),
            "--out",
            s(&shared),
            "--threads",
            "2",
            "--shard",
            &shard,
            "--quiet",
        ]);
    }
    // SLURM array variables do not split the work (workers claim parts): this run does it all.
    let slurm = t.join("slurm");
    let out = tether()
        .args(["study", "run", s(spec), "--out", s(&slurm), "--quiet"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A static shard into its own directory.
    let shard1 = t.join("shard1");
    run_ok(&[
        "study",
        "run",
        s(spec),
        "--out",
        s(&shard1),
        "--shard",
        "1/3",
        "--quiet",
    ]);
    [one, two, shared, slurm, shard1]
}

#[test]
fn rows_identical_across_threads_and_shards() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "tiny.toml", TINY);
    let [one, two, shared, slurm, shard1] = run_every_way(t.path(), &spec);
    let (names, rows1) = read_cases(&one).unwrap();
    let (_, rows2) = read_cases(&two).unwrap();
    let (_, rows3) = read_cases(&shared).unwrap();
    assert_eq!(rows1.len(), 40);
    assert_eq!(rows1, rows2, "1 vs 2 threads");
    assert_eq!(rows1, rows3, "sharded");
    // Part files are byte-identical too (deterministic metadata, one writer).
    assert_eq!(part_bytes(&one), part_bytes(&two));
    assert_eq!(part_bytes(&one), part_bytes(&shared));
    assert_eq!(part_bytes(&one), part_bytes(&slurm));
    let shard_parts: Vec<u64> = part_bytes(&shard1).into_iter().map(|p| p.0).collect();
    assert_eq!(shard_parts, vec![1, 4]);
    assert_tiny_rows(&names, &rows1);
    assert_tiny_records(&one);
}

/// The columns and values of the tiny study's rows: units in names, the applied values
/// recorded, every case a timeout without retrieval time.
fn assert_tiny_rows(names: &[String], rows1: &[Vec<Cell>]) {
    // Expected columns, units in names, the applied values recorded.
    for c in [
        "case_id",
        "cell_id",
        "replicate",
        "initial__alpha_rad",
        "environment__density_scale",
        "tether__modes",
        "outcome",
        "slack",
        "slack_time_s",
        "retrieval_time_s",
        "total_impulse_n_s",
        "first_fire_axial_s",
        "steps",
        "rhs_evals",
        "error",
    ] {
        assert!(
            names.iter().any(|n| n == c),
            "missing column {c}: {names:?}"
        );
    }
    let modes = names.iter().position(|n| n == "tether__modes").unwrap();
    assert!(rows1
        .iter()
        .all(|r| matches!(r[modes], Cell::I(2) | Cell::I(3))));
    let outcome = names.iter().position(|n| n == "outcome").unwrap();
    let rt = names.iter().position(|n| n == "retrieval_time_s").unwrap();
    for r in rows1 {
        assert_eq!(r[outcome], Cell::S("timeout".into()));
        assert_eq!(r[rt], Cell::Null, "no retrieval time when not completed");
    }
}

/// The tiny study's manifest, spec copy and retained trajectories in `one`.
fn assert_tiny_records(one: &Path) {
    // Manifest and study.toml.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "complete");
    assert_eq!(m["cases_on_disk"], 40);
    assert_eq!(m["outcomes"]["timeout"], 40);
    assert!(one.join("study.toml").exists());
    // Retained trajectories: cases 0 and 1, long format.
    let traj = read_file(
        &one.join("trajectories").join("part-000000.parquet"),
        Some(&["case_id"]),
    )
    .unwrap();
    let mut ids: Vec<u64> = traj
        .iter()
        .flat_map(tether_runner::study::dataset::batch_rows)
        .map(|r| if let Cell::U(v) = r[0] { v } else { 99 })
        .collect();
    ids.dedup();
    assert_eq!(ids, vec![0, 1]);
    assert_eq!(list_parts(&one.join("trajectories")).unwrap().len(), 1);
}

fn spawn_run(spec: &Path, out: &Path) -> std::process::Child {
    std::process::Command::new(assert_cmd::cargo::cargo_bin("tether"))
        .args([
            "study",
            "run",
            s(spec),
            "--out",
            s(out),
            "--threads",
            "2",
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for_parts(out: &Path, n: usize) {
    let t0 = Instant::now();
    while list_parts(&out.join("cases")).map(|p| p.len()).unwrap_or(0) < n {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no part files appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn resume_after_sigkill_and_sigterm_gives_the_uninterrupted_rows() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "slow.toml", SLOW);
    let full = t.path().join("full");
    run_ok(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&full),
        "--threads",
        "2",
        "--quiet",
    ]);
    let (_, want) = read_cases(&full).unwrap();
    assert_eq!(want.len(), 160);
    sigkill_then_resume(t.path(), &spec, &want);
    sigterm_then_resume(t.path(), &spec, &want);
}

/// A run killed by SIGKILL, then refused with a changed spec, resumes to the rows `want`.
fn sigkill_then_resume(t: &Path, spec: &Path, want: &[Vec<Cell>]) {
    let killed = t.join("killed");
    let mut child = spawn_run(spec, &killed);
    wait_for_parts(&killed, 3);
    child.kill().unwrap();
    child.wait().unwrap();
    let parts = list_parts(&killed.join("cases")).unwrap().len();
    assert!(
        parts < 40,
        "the run finished before it was killed ({parts} parts)"
    );
    // A changed spec is refused on resume.
    let changed = write_spec(t, "changed.toml", &SLOW.replace("seed = 11", "seed = 12"));
    run_refused(
        &[
            "study",
            "run",
            s(&changed),
            "--out",
            s(&killed),
            "--resume",
            "--quiet",
        ],
        "different spec",
    );
    run_ok(&[
        "study",
        "run",
        s(spec),
        "--out",
        s(&killed),
        "--resume",
        "--threads",
        "1",
        "--quiet",
    ]);
    let (_, got) = read_cases(&killed).unwrap();
    assert_eq!(got, want, "resume after SIGKILL");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(killed.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "complete");
    // A run killed by SIGKILL leaves no run record (its rows are in the journal).
    assert_eq!(m["runs"].as_array().unwrap().len(), 1, "{m}");
}

/// SIGTERM: clean stop (exit 143), nothing half-written, then the resume gives `want`.
fn sigterm_then_resume(t: &Path, spec: &Path, want: &[Vec<Cell>]) {
    let termed = t.join("termed");
    let mut child = spawn_run(spec, &termed);
    wait_for_parts(&termed, 2);
    let st = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(143),
        "clean interrupt exit code: 128 + SIGTERM"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(termed.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "interrupted");
    let leftovers: Vec<_> = std::fs::read_dir(termed.join(".tmp")).unwrap().collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    run_ok(&[
        "study",
        "run",
        s(spec),
        "--out",
        s(&termed),
        "--resume",
        "--quiet",
    ]);
    let (_, got) = read_cases(&termed).unwrap();
    assert_eq!(got, want, "resume after SIGTERM");
}

#[test]
fn failing_cases_are_isolated_rows() {
    let t = tempfile::tempdir().unwrap();
    // Some cases get a 20-step budget (they end as `timeout`, the error naming the budget);
    // some draw a positive in-plane threshold (out of range: with `on_invalid = "fail"` the case
    // cannot start, `failed`). The study goes on.
    let text = TINY.replace(
        "[trajectories]",
        "\"solver.max_steps\" = { dist = \"choice\", values = [20, 5000000] }\n\"thrusters.inplane_threshold_rad\" = { dist = \"normal\", mean = -0.05, std = 0.06, on_invalid = \"fail\" }\n\n[trajectories]\nfailed = true",
    );
    let spec = write_spec(t.path(), "fail.toml", &text);
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let (names, rows) = read_cases(&out).unwrap();
    assert_eq!(rows.len(), 40);
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (o, e, steps, slack) = (col("outcome"), col("error"), col("steps"), col("slack"));
    let failed: Vec<_> = rows
        .iter()
        .filter(|r| r[o] == Cell::S("failed".into()))
        .collect();
    let out_of_budget = |r: &&Vec<Cell>| {
        r[o] == Cell::S("timeout".into())
            && matches!(&r[e], Cell::S(t) if t.contains("solver.max_steps = 20"))
    };
    let budget = rows.iter().filter(out_of_budget).count();
    assert!(rows
        .iter()
        .filter(out_of_budget)
        .all(|r| r[steps] != Cell::Null));
    let invalid = failed
        .iter()
        .filter(|r| matches!(&r[e], Cell::S(t) if t.contains("thrusters.inplane_threshold_rad")))
        .count();
    assert!(
        budget > 0 && invalid > 0,
        "budget {budget}, invalid {invalid}"
    );
    for r in &failed {
        assert!(
            matches!(&r[e], Cell::S(_)),
            "a failed row has its error text"
        );
    }
    let ordinary = |r: &&Vec<Cell>| r[o] != Cell::S("failed".into()) && !out_of_budget(r);
    for r in rows.iter().filter(ordinary) {
        assert_eq!(r[e], Cell::Null);
        assert_ne!(r[slack], Cell::Null);
    }
    // Invalid-parameter rows are null, not zero.
    assert!(rows.iter().any(|r| r[slack] == Cell::Null));
}

/// Bad specs (text, what the message must contain, the output directory if not the default)
/// next to a plain `file`.
fn bad_specs(file: &Path) -> Vec<(String, &'static str, Option<PathBuf>)> {
    vec![
        (TINY.replace("[study]\n", "[study\n"), "TOML", None),
        (TINY.replace("seed = 7", "seed = 7\nsed = 8"), "sed", None),
        (TINY.replace("seed = 7", "seed = \"seven\""), "seed", None),
        (
            TINY.replace("\"initial.alpha_rad\"", "\"initial.alpha\""),
            "initial.alpha",
            None,
        ),
        (
            TINY.replace("mean = -0.1", "mean = nan"),
            "sample.initial.alpha_rad.mean",
            None,
        ),
        (
            TINY.replace("lo = 0.0, hi = 0.2", "lo = 0.2, hi = 0.0"),
            "lo < hi",
            None,
        ),
        (TINY.replace("cases = 40", "cases = 0"), "study.cases", None),
        (
            TINY.replace("values = [2, 3]", "values = [2, 12]"),
            "1 to 8",
            None,
        ),
        (
            TINY.replace(
                "\"events.time_limit_s\" = 3000.0",
                "\"satellite.mass_kg\" = -450.0",
            ),
            "satellite.mass_kg",
            None,
        ),
        (
            TINY.replace(
                "\"events.time_limit_s\" = 3000.0",
                "\"thrusters.outofplane_threshold_rad\" = -0.35",
            ),
            "thrusters.outofplane_threshold_rad",
            None,
        ),
        (
            TINY.replace("\"events.time_limit_s\" = 3000.0", "\"tether.modes\" = 2.5"),
            "tether.modes",
            None,
        ),
        (TINY.replace("std = 0.03", "std = -0.03"), "std", None),
        (TINY.to_string(), "cannot create", Some(file.join("sub"))),
        (
            TINY.to_string(),
            "exists and is not a directory",
            Some(file.to_path_buf()),
        ),
    ]
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("plain-file");
    std::fs::write(&file, "x").unwrap();
    for (i, (text, want, out)) in bad_specs(&file).into_iter().enumerate() {
        let spec = write_spec(t.path(), &format!("bad{i}.toml"), &text);
        let out = out.unwrap_or_else(|| t.path().join(format!("out{i}")));
        assert_refused(i, &spec, want, &out);
    }
    let o = tether()
        .args(["study", "run", "--threads", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = tether()
        .args([
            "study",
            "run",
            "--shard",
            "3/3",
            "--out",
            s(&t.path().join("x")),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!t.path().join("x").exists());
}

/// Bad spec `i` is refused by `run` (exit 2, one message naming the file and `want`, nothing
/// written) and by `check`.
fn assert_refused(i: usize, spec: &Path, want: &str, out: &Path) {
    let o = tether()
        .args(["study", "run", s(spec), "--out", s(out), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "case {i} ({want}): {err}");
    assert!(err.contains(want), "case {i}: expected {want:?} in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    if !want.contains("directory") && !want.contains("create") {
        assert!(
            err.contains(&format!("bad{i}.toml")),
            "names the file: {err}"
        );
        assert!(!out.exists(), "case {i}: nothing written");
    }
    let c = tether().args(["study", "check", s(spec)]).output().unwrap();
    if !want.contains("directory") && !want.contains("create") {
        assert_eq!(c.status.code(), Some(2), "check {i}");
    }
}

#[test]
fn another_studys_directory_is_refused_unless_forced() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "tiny.toml",
        &TINY.replace("cases = 40", "cases = 6"),
    );
    let other = write_spec(
        t.path(),
        "other.toml",
        &TINY
            .replace("cases = 40", "cases = 6")
            .replace("seed = 7", "seed = 8"),
    );
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let o = tether()
        .args(["study", "run", s(&other), "--out", s(&out), "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another study"));
    run_ok(&[
        "study",
        "run",
        s(&other),
        "--out",
        s(&out),
        "--force",
        "--quiet",
    ]);
    let st = std::fs::read_to_string(out.join("study.toml")).unwrap();
    assert!(st.contains("seed = 8"));
    // A non-study, non-empty directory is refused too.
    let junk = t.path().join("junk");
    std::fs::create_dir(&junk).unwrap();
    std::fs::write(junk.join("notes.txt"), "mine").unwrap();
    let o = tether()
        .args(["study", "run", s(&spec), "--out", s(&junk), "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn summarize_gives_wilson_interval_of_a_known_count() {
    let t = tempfile::tempdir().unwrap();
    // A 100 s limit: every case times out, none goes slack — 0 of 20.
    let text = TINY.replace("cases = 40", "cases = 20").replace(
        "\"events.time_limit_s\" = 3000.0",
        "\"events.time_limit_s\" = 100.0",
    );
    let spec = write_spec(t.path(), "known.toml", &text);
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let json = run_ok(&["study", "summarize", s(&out), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let g = &v["groups"][0];
    assert_eq!(g["cases"], 20);
    assert_eq!(g["outcomes"]["timeout"], 20);
    assert_eq!(g["slack"]["count"], 0);
    assert_eq!(g["slack"]["n"], 20);
    assert_eq!(g["slack"]["method"], "wilson");
    let z: f64 = 1.959963984540054;
    let hi = g["slack"]["upper"].as_f64().unwrap();
    assert!((hi - z * z / (20.0 + z * z)).abs() < 1e-12, "{hi}");
    assert_eq!(g["slack"]["lower"], 0.0);
    // Retrieval time and impulse are over completed cases: none here.
    assert!(g["outputs"]["retrieval_time_s"].is_null());
    assert!(g["outputs"]["total_impulse_n_s"].is_null());
    let text_out = run_ok(&["study", "summarize", s(&out)]);
    assert!(
        text_out.contains("P(slack)") && text_out.contains("0 of 20"),
        "{text_out}"
    );
    // A dataset with completed cases labels its statistics with their population.
    let done = text.replace(
        "\"events.time_limit_s\" = 100.0",
        "\"events.time_limit_s\" = 1.0e5",
    );
    let spec = write_spec(t.path(), "done.toml", &done);
    let out3 = t.path().join("done");
    run_ok(&["study", "run", s(&spec), "--out", s(&out3), "--quiet"]);
    let v: serde_json::Value =
        serde_json::from_str(&run_ok(&["study", "summarize", s(&out3), "--json"])).unwrap();
    let g = &v["groups"][0];
    let completed = g["outcomes"]["completed"].as_u64().unwrap();
    assert!(completed > 0);
    let impulse = &g["outputs"]["total_impulse_n_s"];
    assert_eq!(impulse["mean"]["n"], completed, "{impulse}");
    let population = impulse["population"].as_str().unwrap();
    if completed < g["cases"].as_u64().unwrap() {
        assert!(population.starts_with("completed cases only"), "{impulse}");
    } else {
        assert_eq!(population, "all cases", "{impulse}");
    }
    // Grouped by a column and by sweep cell.
    let by = run_ok(&[
        "study",
        "summarize",
        s(&out),
        "--by",
        "tether.modes",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&by).unwrap();
    assert_eq!(v["groups"].as_array().unwrap().len(), 2);
    let sweep = text.replace("cases = 20", "replicates = 3")
        + "\n[sweep]\n\"thrusters.zeta\" = [5.0, 10.0]\n";
    let spec = write_spec(t.path(), "sweep.toml", &sweep);
    let out2 = t.path().join("sweep");
    run_ok(&["study", "run", s(&spec), "--out", s(&out2), "--quiet"]);
    let v: serde_json::Value =
        serde_json::from_str(&run_ok(&["study", "summarize", s(&out2), "--json"])).unwrap();
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[1]["group"]["thrusters__zeta"], 10.0);
    assert_eq!(groups[1]["cases"], 3);
    // Common random numbers: replicate k has the same alpha in both cells.
    let (names, rows) = read_cases(&out2).unwrap();
    let a = names
        .iter()
        .position(|n| n == "initial__alpha_rad")
        .unwrap();
    for k in 0..3 {
        assert_eq!(rows[k][a], rows[3 + k][a]);
    }
}

#[test]
fn rerun_reproduces_a_row_bit_for_bit() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "tiny.toml",
        &TINY.replace("cases = 40", "cases = 8"),
    );
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let traj = t.path().join("case5.parquet");
    let o = run_ok(&[
        "study",
        "rerun",
        s(&out),
        "--case",
        "5",
        "--trajectory",
        s(&traj),
    ]);
    assert!(o.contains("reproduced bit for bit"), "{o}");
    assert!(traj.exists());
    let o = run_ok(&["study", "rerun", s(&out), "--case", "0"]);
    assert!(o.contains("reproduced bit for bit"), "{o}");
    let o = tether()
        .args(["study", "rerun", s(&out), "--case", "8"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn shipped_specs_are_valid() {
    let shipped: Vec<String> = std::fs::read_dir(repo().join("studies"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(shipped.len() >= 4, "{shipped:?}");
    for name in &shipped {
        let p = repo().join("studies").join(format!("{name}.toml"));
        let out = run_ok(&["study", "check", s(&p), "--pilot", "0"]);
        assert!(out.contains("is valid"), "{name}: {out}");
    }
}

/// A one-case study of `preset` with `sets`, keeping the trajectories of incomplete cases.
fn one_case_spec(preset: &str, sets: &[&str]) -> String {
    let mut t = format!(
        "[study]\nname = \"one\"\ndescription = \"retention\"\nseed = 1\ncases = 1\n\n[base]\npreset = \"{preset}\"\n[base.set]\n"
    );
    for s in sets {
        let (k, v) = s.split_once('=').unwrap();
        t.push_str(&format!("\"{k}\" = {v}\n"));
    }
    t.push_str("\n[trajectories]\nfailed = true\nsample_interval_s = 600\n");
    t
}

#[test]
fn failed_true_keeps_the_trajectory_of_every_outcome_but_completed() {
    let t = tempfile::tempdir().unwrap();
    let cases: &[(&str, &[&str], &str)] = &[
        ("paper-fast", &["initial.length_m=10000.0"], "completed"),
        ("paper-tension-only", &[], "slack"),
        ("paper-thrust", &["events.wrapup_limit_rad=0.105"], "wrapup"),
        (
            "paper-thrust",
            &["initial.alpha_rad=0.3", "events.at_tether_end=\"stop\""],
            "tether_end",
        ),
        (
            "paper-thrust",
            &[
                "initial.alpha_rad=0.3",
                "events.min_satellite_altitude_m=134e3",
            ],
            "altitude_floor",
        ),
        (
            "paper-thrust",
            &["initial.alpha_rad=0.3", "tether.breaking_load_n=600.0"],
            "tether_broken",
        ),
        ("paper-thrust", &["events.time_limit_s=100.0"], "timeout"),
        ("paper-thrust", &["solver.max_steps=15"], "timeout"),
        (
            "paper-thrust",
            // 150 km orbit, 1000 km out: the satellite starts below the ground.
            &[
                "orbit.altitude_m=150e3",
                "tether.length_m=1000e3",
                "initial.length_m=1000e3",
            ],
            "failed",
        ),
    ];
    for (k, (preset, sets, outcome)) in cases.iter().enumerate() {
        let spec = write_spec(
            t.path(),
            &format!("s{k}.toml"),
            &one_case_spec(preset, sets),
        );
        let out = t.path().join(format!("out{k}"));
        run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
        let (names, rows) = read_cases(&out).unwrap();
        let io = names.iter().position(|n| n == "outcome").unwrap();
        assert_eq!(rows[0][io], Cell::S(outcome.to_string()), "{sets:?}");
        let kept: usize = list_parts(&out.join("trajectories"))
            .unwrap()
            .iter()
            .map(|(_, p)| {
                read_file(p, None)
                    .unwrap()
                    .iter()
                    .map(|b| b.num_rows())
                    .sum::<usize>()
            })
            .sum();
        if *outcome == "completed" {
            assert_eq!(kept, 0, "a completed case is not kept");
        } else {
            assert!(kept > 0, "{outcome}: no trajectory kept");
        }
    }
}

/// Values of a real column of a dataset by name.
fn real_column(names: &[String], rows: &[Vec<Cell>], name: &str) -> Vec<Option<f64>> {
    let i = names.iter().position(|n| n == name).unwrap();
    rows.iter().map(|r| r[i].as_f64()).collect()
}

#[test]
fn a_dispersed_study_that_pays_out_never_deploys_more_than_the_tether() {
    // Initial angles over ±0.3 rad, the density scale up to 8 and the side-thruster thresholds
    // swept: many cases pay out to the tether end, where the brake must hold them. The fast
    // case keeps it to seconds.
    let spec = r#"
[study]
name = "payout"
description = "dispersed study that provokes pay-out"
seed = 5
design = "sobol"
replicates = 8

[base]
preset = "paper-fast"

[sweep]
"thrusters.inplane_threshold_rad" = { from = -0.45, to = -0.25, steps = 3 }

[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.3, hi = 0.3 }
"initial.beta_rad" = { dist = "uniform", lo = -0.3, hi = 0.3 }
"environment.density_scale" = { dist = "uniform", lo = 0.1, hi = 8.0 }

[trajectories]
failed = true
sample_interval_s = 30
"#;
    let t = tempfile::tempdir().unwrap();
    let p = write_spec(t.path(), "payout.toml", spec);
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&p), "--out", s(&out), "--quiet"]);
    let (names, rows) = read_cases(&out).unwrap();
    assert_eq!(rows.len(), 24);
    let max_len = real_column(&names, &rows, "max_length_m");
    assert!(
        max_len.iter().all(|l| l.is_some_and(|l| l <= 100.0e3)),
        "{max_len:?}"
    );
    let ends = names.iter().position(|n| n == "tether_end_count").unwrap();
    let reached = rows
        .iter()
        .filter(|r| matches!(r[ends], Cell::U(n) if n > 0))
        .count();
    assert!(
        reached >= 3,
        "only {reached} cases reached the tether end: the test lost its teeth"
    );
    // The kept histories (every incomplete case) never exceed it either.
    for (_, path) in list_parts(&out.join("trajectories")).unwrap() {
        for b in read_file(&path, Some(&["length_m"])).unwrap() {
            let a = b.column(0);
            for i in 0..b.num_rows() {
                let l = tether_runner::study::dataset::cell(a.as_ref(), i)
                    .as_f64()
                    .unwrap();
                assert!(l <= 100.0e3, "trajectory length {l}");
            }
        }
    }
    // The swept values are the decimals as written, in the column and in study.toml.
    let thr: Vec<f64> = real_column(&names, &rows, "thrusters__inplane_threshold_rad")
        .into_iter()
        .flatten()
        .collect();
    for v in [-0.45, -0.35, -0.25] {
        assert!(thr.contains(&v), "{v} missing in {thr:?}");
    }
    let toml = std::fs::read_to_string(out.join("study.toml")).unwrap();
    assert!(
        toml.contains("-0.35") && !toml.contains("0.35000000000000003"),
        "{toml}"
    );
    let by = run_ok(&["study", "summarize", s(&out)]);
    assert!(by.contains("=-0.35]") || by.contains("=-0.35 "), "{by}");
}

/// The robustness study's outcome counts by retrieval rate, as one line (the header comment of
/// studies/robustness.toml and the README carry it).
/// **Architecture Invariant**: a run that stops at slack (the robustness study does) and ends
/// otherwise never saw a tension at or below zero: `min_tension_n > 0` on every such row. A
/// tension pushed past zero at once by an action at an event (a control-law switch at a latch)
/// is a slack there, not a crossing the locator could miss (before the restart check, 2 of
/// the 2048 robustness cases ended `completed` with minima of −28 and −30 N).
fn no_negative_tension_without_slack(dir: &Path) {
    let (names, rows) = read_cases(dir).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (id, outcome, min_t) = (col("case_id"), col("outcome"), col("min_tension_n"));
    let bad: Vec<String> = rows
        .iter()
        .filter(|row| !matches!(&row[outcome], Cell::S(o) if o == "slack"))
        .filter_map(|row| match (&row[id], row[min_t].as_f64()) {
            (Cell::U(case), Some(t)) if t <= 0.0 => Some(format!("case {case}: {t} N")),
            _ => None,
        })
        .collect();
    assert!(
        bad.is_empty(),
        "runs ending otherwise than slack with tension <= 0: {bad:?}"
    );
}

fn robustness_counts_line(dir: &Path) -> String {
    let v: serde_json::Value = serde_json::from_str(&run_ok(&[
        "study",
        "summarize",
        s(dir),
        "--by",
        "control.retrieval_rate_per_s",
        "--json",
    ]))
    .unwrap();
    let (names, rows) = read_cases(dir).unwrap();
    let ends = names.iter().position(|n| n == "tether_end_count").unwrap();
    let rate = names
        .iter()
        .position(|n| n == "control__retrieval_rate_per_s")
        .unwrap();
    let mut parts = Vec::new();
    for g in v["groups"].as_array().unwrap() {
        let r = g["group"]["control__retrieval_rate_per_s"]
            .as_f64()
            .unwrap();
        let oc: Vec<String> = tether_core::Outcome::ALL
            .iter()
            .filter_map(|o| {
                g["outcomes"][o.as_str()]
                    .as_u64()
                    .map(|n| format!("{} {n}", o.as_str()))
            })
            .collect();
        let braked = rows
            .iter()
            .filter(|row| row[rate].as_f64() == Some(r) && matches!(row[ends], Cell::U(n) if n > 0))
            .count();
        parts.push(format!(
            "eps = {r:e} 1/s: {} ({braked} braked at the tether end)",
            oc.join(", ")
        ));
    }
    format!("Outcome counts: {}.", parts.join("; "))
}

#[test]
fn robustness_counts_in_the_spec_and_readme_are_current() {
    // Re-runs the shipped robustness study (2048 cases, about 15 s on 2 idle cores) and checks
    // that its header comment and the README report exactly these counts.
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("rob");
    let spec = repo().join("studies/robustness.toml");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    no_negative_tension_without_slack(&out);
    let line = robustness_counts_line(&out);
    let header = std::fs::read_to_string(&spec).unwrap();
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let unwrapped = |text: &str| {
        text.lines()
            .map(|l| l.trim_start_matches('#').trim())
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert!(
        unwrapped(&header).contains(&line),
        "studies/robustness.toml header does not say:\n{line}"
    );
    assert!(
        unwrapped(&readme).contains(&line),
        "README.md does not say:\n{line}"
    );
}
