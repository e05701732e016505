//! Sequential stopping (`[study] stop`) from the outside. The expected stopping case m is
//! computed here, independently of the engine, from the rows of a full run of the same study
//! without the rule: the first part boundary at which the two-sided 95 % Wilson half-width of
//! the target event is at most the target. A stopped run must end exactly there, with the first
//! m rows of the full run, and with byte-identical part files on 1 or 2 threads, with 3 workers
//! started together into one directory, after a SIGKILL and `--resume`, and when two static
//! shards in separate directories are merged. A target never reached runs the planned count;
//! a rule without a case budget, or on a design whose prefixes are no probability sample, is
//! refused before anything is written.

use super::cluster::{assert_clean, files, run, run_ok, s, spawn, status, wait_for, write_spec};
use std::path::{Path, PathBuf};
use tether_runner::study::dataset::{read_cases, Cell};

/// 10 km retrievals, tens of ms each, 4 per part; about 40 % of the cases use more than 17 kN·s.
const MIX: &str = r#"
[study]
name = "mix"
seed = 5
cases = 96
cases_per_part = 4
stop = { "P(total_impulse_n_s > 17000)" = { half_width = 0.15 } }

[base.set]
"initial.length_m" = 10000.0

[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.6, hi = 0.6 }
"initial.beta_rad" = { dist = "uniform", lo = -0.4, hi = 0.4 }
"#;

const STOP_LINE: &str = "stop = { \"P(total_impulse_n_s > 17000)\" = { half_width = 0.15 } }\n";

/// Target half-width of `MIX`, threshold of its event [N·s], cases per part, planned cases.
const HALF_WIDTH: f64 = 0.15;
const THRESHOLD_N_S: f64 = 17_000.0;
const PER_PART: usize = 4;
const PLANNED: usize = 96;

/// Two-sided Wilson score interval half-width of k events in n trials (Wilson 1927):
/// z/(n + z²) · √(k(n − k)/n + z²/4), z = Φ⁻¹(0.975) = 1.959963984540054 (95 %).
fn wilson_half_width(k: usize, n: usize) -> f64 {
    let (k, n, z) = (k as f64, n as f64, 1.959_963_984_540_054_f64);
    z / (n + z * z) * (k * (n - k) / n + z * z / 4.0).sqrt()
}

fn run_quiet(spec: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec!["study", "run", s(spec), "--out", s(out), "--quiet"];
    args.extend_from_slice(extra);
    run_ok(&args)
}

/// The rows of a dataset, sorted by case id.
fn rows(dir: &Path) -> (Vec<String>, Vec<Vec<Cell>>) {
    read_cases(dir).unwrap()
}

/// The stopping case the rule must reach on the rows of a full run (None: never before the
/// planned count).
fn expected_stop(dir: &Path) -> Option<usize> {
    let (names, rows) = rows(dir);
    let col = names.iter().position(|n| n == "total_impulse_n_s").unwrap();
    let above: Vec<bool> = rows
        .iter()
        .map(|r| matches!(r[col], Cell::F(b) if f64::from_bits(b) > THRESHOLD_N_S))
        .collect();
    assert_eq!(above.len(), PLANNED);
    (PER_PART..PLANNED).step_by(PER_PART).find(|&m| {
        let k = above[..m].iter().filter(|a| **a).count();
        wilson_half_width(k, m) <= HALF_WIDTH
    })
}

fn stopped_cases(dir: &Path) -> u64 {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "complete", "{m}");
    m["stopped"]["cases"].as_u64().unwrap_or(0)
}

/// A test's directory with the stopped one-thread run of `MIX` and the stopping case.
struct Reference {
    t: tempfile::TempDir,
    spec: PathBuf,
    one: PathBuf,
    m: usize,
}

/// Runs `MIX` without its rule and with it on one thread; checks the stop against the rows.
fn reference() -> Reference {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path();
    let full_spec = write_spec(t, "full.toml", &MIX.replace(STOP_LINE, ""));
    let full = t.join("full");
    run_quiet(&full_spec, &full, &["--threads", "2"]);
    let m = expected_stop(&full).expect("the target is reached before the planned count");
    assert!(m > PER_PART && m < PLANNED, "a stop inside the study: {m}");
    let spec = write_spec(t, "mix.toml", MIX);
    let one = t.join("one");
    run_quiet(&spec, &one, &["--threads", "1"]);
    assert_eq!(stopped_cases(&one), m as u64);
    let (names, stopped) = rows(&one);
    let (full_names, all) = rows(&full);
    assert_eq!(names, full_names);
    assert_eq!(
        stopped,
        all[..m].to_vec(),
        "the first m rows of the full run"
    );
    Reference {
        t: dir,
        spec,
        one,
        m,
    }
}

#[test]
fn stops_at_the_boundary_the_full_rows_imply_on_any_thread_count_and_shard_split() {
    let Reference { t, spec, one, m } = reference();
    let two = t.path().join("two");
    let text = run_ok(&["study", "run", s(&spec), "--out", s(&two), "--threads", "2"]);
    assert!(
        text.contains(&format!("stopped at {m} of {PLANNED} planned cases")),
        "{text}"
    );
    assert_eq!(files(&one), files(&two));
    let (code, v) = status(&two);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["stopped"]["cases"], m as u64, "{v}");
    assert_eq!(v["stopped"]["last_part"], (m / PER_PART - 1) as u64, "{v}");
    assert!(v["stop"]
        .as_str()
        .unwrap()
        .contains("P(total_impulse_n_s > 17000) half-width"));
    let summary = run_ok(&["study", "summarize", s(&two)]);
    assert!(
        summary.contains(&format!("stopped at {m} of {PLANNED} planned cases")),
        "{summary}"
    );
    assert!(
        summary.contains(&format!("{m} cases of study `mix`")),
        "{summary}"
    );
    // Static shards in separate directories, merged: the same stop.
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    run_quiet(&spec, &a, &["--shard", "0/2"]);
    run_quiet(&spec, &b, &["--shard", "1/2"]);
    let merged = t.path().join("merged");
    let text = run_ok(&["study", "merge", s(&merged), s(&a), s(&b)]);
    assert!(text.contains(&format!("stopped at {m} of")), "{text}");
    assert_eq!(files(&one), files(&merged));
    assert_eq!(status(&merged).0, Some(0));
    // A part beyond the stop (as a worker killed between recording the stop and removing it
    // leaves): the dataset is inconsistent until the next run removes it. A shard alone in its
    // directory never sees parts 0 … p all on disk, so it ran its parts beyond the stop.
    let beyond = m / PER_PART;
    let shard = if beyond.is_multiple_of(2) { &a } else { &b };
    for (sub, ext) in [("parts", "json"), ("cases", "parquet")] {
        let name = format!("{sub}/part-{beyond:06}.{ext}");
        std::fs::copy(shard.join(&name), two.join(&name)).unwrap();
    }
    let (code, v) = status(&two);
    assert_eq!(code, Some(2), "{v}");
    assert!(v["problems"].to_string().contains("beyond the stop"), "{v}");
    run_quiet(&spec, &two, &[]);
    assert_eq!(files(&one), files(&two));
    assert_eq!(status(&two).0, Some(0));
}

#[test]
fn three_workers_together_and_a_sigkill_then_resume_stop_at_the_same_case() {
    let Reference { t, spec, one, m } = reference();
    let shared = t.path().join("shared");
    let children: Vec<_> = (0..3).map(|_| spawn(&spec, &shared, "1")).collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(files(&one), files(&shared));
    assert_eq!(stopped_cases(&shared), m as u64);
    assert_clean(&shared);
    // SIGKILL once the first part is on disk, well before the stop; then resume.
    let killed = t.path().join("killed");
    let mut c = spawn(&spec, &killed, "1");
    wait_for("the first part", 60, || {
        killed.join("cases/part-000000.parquet").exists()
    });
    c.kill().unwrap();
    c.wait().unwrap();
    assert!(
        !killed.join("stop.json").exists(),
        "the run stopped before it was killed"
    );
    run_quiet(&spec, &killed, &["--resume", "--threads", "2"]);
    assert_eq!(files(&one), files(&killed));
    assert_eq!(stopped_cases(&killed), m as u64);
    assert_clean(&killed);
}

#[test]
fn a_target_never_reached_runs_the_planned_cases() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(
        t.path(),
        "never.toml",
        &MIX.replace("cases = 96", "cases = 16")
            .replace("half_width = 0.15", "half_width = 0.001"),
    );
    let out = t.path().join("out");
    let text = run_ok(&["study", "run", s(&spec), "--out", s(&out)]);
    assert!(text.contains("ran all 16 planned cases"), "{text}");
    let (code, v) = status(&out);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["cases_on_disk"], 16);
    assert!(v["stopped"].is_null(), "{v}");
    assert!(!out.join("stop.json").exists());
}

#[test]
fn a_rule_without_a_budget_or_on_a_design_without_probability_prefixes_is_refused() {
    let t = tempfile::tempdir().unwrap();
    for (name, text, says) in [
        (
            "nobudget.toml",
            MIX.replace("cases = 96\n", ""),
            "`study.cases`",
        ),
        (
            "lhs.toml",
            MIX.replace("seed = 5", "seed = 5\ndesign = \"latin_hypercube\""),
            "Latin hypercube",
        ),
        (
            "sobol.toml",
            MIX.replace("seed = 5", "seed = 5\ndesign = \"sobol\"")
                .replace("cases_per_part = 4", "cases_per_part = 6"),
            "power of two",
        ),
        (
            "sweep.toml",
            MIX.replace("cases = 96", "replicates = 8")
                + "[sweep]\n\"control.gain_alpha\" = { values = [1.0, 2.0] }\n",
            "sweeps 2 cells",
        ),
        (
            "column.toml",
            MIX.replace("P(total_impulse_n_s > 17000)", "mean(no_such_s)"),
            "no_such_s",
        ),
    ] {
        let spec = write_spec(t.path(), name, &text);
        let out = t.path().join(name.replace(".toml", ""));
        let o = run(&["study", "run", s(&spec), "--out", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
        assert!(!out.exists(), "{name}: nothing written");
    }
    // A stop record that does not belong to the study makes the dataset inconsistent.
    let spec = write_spec(
        t.path(),
        "mix.toml",
        &MIX.replace("cases = 96", "cases = 8"),
    );
    let out = t.path().join("out");
    run_quiet(&spec, &out, &[]);
    std::fs::write(out.join("stop.json"), "{\"format\": \"tether-stop/1\"}").unwrap();
    let (code, v) = status(&out);
    assert_eq!(code, Some(2), "{v}");
    assert!(v["problems"].to_string().contains("stop.json"), "{v}");
    assert_eq!(run(&["study", "summarize", s(&out)]).status.code(), Some(2));
}
