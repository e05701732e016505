//! Hostile inputs from the outside, one test per reproduction: a key given twice in two
//! spellings, control characters in the description, a study named `..`, oversize case counts,
//! sweeps and trajectories, an absurd `--threads`, a run with an unbounded step budget (alone
//! and inside a study under SIGTERM), a failure at t = 0, `summarize` on a plain file, and the
//! warnings for inputs that are legal but almost surely mistakes. Each ends with a clear error
//! naming the file and key and exit code 2 (bad input), or with a usable dataset. Also the
//! peak RSS of a 10⁹-case study run by a shard of 1,000 cases against a 1,000-case study.

use crate::{bin, s};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin())
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).to_string()
}

/// Runs and expects exit code `code` with every `needles` in stderr.
fn expect(dir: &Path, args: &[&str], code: i32, needles: &[&str]) -> Output {
    let o = run_in(dir, args);
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(code),
        "tether {args:?}: {err}{}",
        text(&o.stdout)
    );
    for n in needles {
        assert!(err.contains(n), "tether {args:?}: `{n}` not in: {err}");
    }
    o
}

/// 10 km retrievals of at most 100 s simulated time: a few ms each.
const TINY: &str = r#"
[study]
seed = 3
cases = 4
cases_per_part = 2

[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 100.0
"#;

fn spec(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn a_key_given_twice_in_two_spellings_is_refused_naming_it() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let sweep = TINY.replace("cases = 4", "replicates = 2")
        + "[sweep]\n\"thrusters.zeta\" = [5.0, 10.0]\n[sweep.thrusters]\nzeta = [20.0, 40.0]\n";
    let sample = format!(
        "{TINY}[sample]\n\"initial.alpha_rad\" = {{ dist = \"uniform\", lo = -0.1, hi = 0.0 }}\n\
         [sample.initial]\nalpha_rad = {{ dist = \"uniform\", lo = -0.2, hi = 0.0 }}\n"
    );
    let base = TINY.to_string() + "[base.set.events]\ntime_limit_s = 50.0\n";
    for (name, body, key) in [
        ("sweep.toml", sweep, "sweep.thrusters.zeta"),
        ("sample.toml", sample, "sample.initial.alpha_rad"),
        ("base.toml", base, "events.time_limit_s"),
    ] {
        let p = spec(d, name, &body);
        expect(d, &["study", "check", s(&p)], 2, &[name, key, "twice"]);
        let out = d.join(name.replace(".toml", ""));
        expect(
            d,
            &["study", "run", s(&p), "--out", s(&out), "--quiet"],
            2,
            &[key],
        );
        assert!(
            !out.exists(),
            "{name}: a refused spec wrote {}",
            out.display()
        );
    }
}

#[test]
fn control_characters_in_the_description_leave_a_resumable_dataset() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = TINY.replace(
        "seed = 3",
        "seed = 3\ndescription = \"line1\\rline2 a\\u0000b \\u001b[31m\"",
    );
    let p = spec(d, "ctrl.toml", &body);
    expect(d, &["study", "check", s(&p)], 0, &[]);
    let out = d.join("ctrl");
    expect(
        d,
        &["study", "run", s(&p), "--out", s(&out), "--quiet"],
        0,
        &[],
    );
    let toml = std::fs::read_to_string(out.join("study.toml")).unwrap();
    assert!(
        !toml.chars().any(|c| c.is_control() && c != '\n'),
        "{toml:?}"
    );
    assert!(
        toml.starts_with("# line1\\rline2 a\\u{0}b \\u{1b}[31m\n"),
        "{toml}"
    );
    expect(
        d,
        &[
            "study",
            "run",
            s(&p),
            "--out",
            s(&out),
            "--resume",
            "--quiet",
        ],
        0,
        &[],
    );
    expect(d, &["study", "rerun", s(&out), "--case", "1"], 0, &[]);
    expect(d, &["study", "summarize", s(&out)], 0, &[]);
}

#[test]
fn a_study_named_dot_dot_is_refused_and_deletes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // A user's own files where `runs/..` would point (the working directory).
    std::fs::create_dir_all(d.join("cases")).unwrap();
    std::fs::write(d.join("cases/mine.txt"), "keep").unwrap();
    std::fs::create_dir_all(d.join("runs")).unwrap();
    for name in ["..", ".", ".hidden", "a/b", ""] {
        let p = spec(
            d,
            "dots.toml",
            &TINY.replace("seed = 3", &format!("seed = 3\nname = {name:?}")),
        );
        expect(
            d,
            &["study", "check", s(&p)],
            2,
            &["dots.toml", "study.name"],
        );
        expect(
            d,
            &["study", "run", s(&p), "--force", "--quiet"],
            2,
            &["study.name"],
        );
    }
    // The name from a file stem `..` (a file called `...toml`) too.
    let p = spec(d, "...toml", TINY);
    expect(d, &["study", "check", s(&p)], 2, &["study.name"]);
    assert_eq!(
        std::fs::read_to_string(d.join("cases/mine.txt")).unwrap(),
        "keep"
    );
}

#[test]
fn oversize_case_counts_are_refused_at_check_time() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    for (count, extra, key) in [
        // More parts than a run can walk (10^12 cases in parts of 16).
        (
            "1000000000000",
            "cases_per_part = 16",
            "study.cases_per_part",
        ),
        // More cases than a study may hold (2^40 + 1).
        ("1099511627777", "", "study.cases"),
        // Beyond the integer range of TOML.
        ("18446744073709551615", "", "huge.toml"),
    ] {
        let body = TINY
            .replace("cases = 4", &format!("cases = {count}"))
            .replace("cases_per_part = 2", extra);
        let p = spec(d, "huge.toml", &body);
        expect(d, &["study", "check", s(&p)], 2, &["huge.toml", key]);
        let out = d.join("huge");
        expect(
            d,
            &["study", "run", s(&p), "--out", s(&out), "--quiet"],
            2,
            &[key],
        );
        assert!(!out.exists());
    }
    // 10^12 cases in parts of 1024 is a valid study (run it by shards).
    let body = TINY
        .replace("cases = 4", "cases = 1000000000000")
        .replace("cases_per_part = 2", "");
    let p = spec(d, "big.toml", &body);
    let o = expect(d, &["study", "check", s(&p)], 0, &[]);
    assert!(
        text(&o.stdout).contains("976562500 part(s) of 1024"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn an_oversize_sweep_is_refused_before_its_values_are_built() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let mut body = TINY
        .replace("cases = 4", "replicates = 1")
        .replace("cases_per_part = 2", "");
    body.push_str("[sweep]\n");
    for k in [
        "control.retrieval_rate_per_s",
        "initial.alpha_rad",
        "initial.beta_rad",
        "thrusters.zeta",
    ] {
        body.push_str(&format!(
            "\"{k}\" = {{ from = 0.0001, to = 0.0002, steps = 100000 }}\n"
        ));
    }
    let p = spec(d, "sweep.toml", &body);
    let t0 = Instant::now();
    expect(
        d,
        &["study", "check", s(&p)],
        2,
        &["sweep.toml", "too many cells"],
    );
    // Was 11.6 s (every value validated first); now a product of four lengths.
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());
    // One axis longer than an axis may be.
    let body = body
        .lines()
        .take_while(|l| !l.contains("initial.alpha_rad"))
        .collect::<Vec<_>>()
        .join("\n");
    let p = spec(d, "sweep.toml", &(body + "\n"));
    expect(
        d,
        &["study", "check", s(&p)],
        2,
        &["steps", "at most 10000"],
    );
}

#[test]
fn a_trajectory_too_large_for_memory_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = TINY.replace("\"events.time_limit_s\" = 100.0", "")
        + "[trajectories]\nfirst = 1\nsample_interval_s = 1e-3\n";
    let p = spec(d, "traj.toml", &body);
    expect(
        d,
        &["study", "check", s(&p)],
        2,
        &["traj.toml", "trajectories.sample_interval_s", "at most 1e6"],
    );
    let out = d.join("traj.parquet");
    expect(
        d,
        &[
            "simulate",
            "--trajectory",
            s(&out),
            "--sample-interval",
            "1e-3",
        ],
        2,
        &["--sample-interval", "at most 1e6"],
    );
    assert!(!out.exists());
}

#[test]
fn absurd_thread_counts_are_clamped_at_once() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let p = spec(d, "tiny.toml", TINY);
    let t0 = Instant::now();
    let out = d.join("tiny");
    expect(
        d,
        &[
            "study",
            "run",
            s(&p),
            "--out",
            s(&out),
            "--threads",
            "18446744073709551615",
            "--quiet",
        ],
        0,
        &["--threads", "using"],
    );
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
}

#[test]
fn an_unbounded_step_budget_ends_as_timeout_on_the_wall_clock() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let t0 = Instant::now();
    let o = expect(
        d,
        &[
            "simulate",
            "--json",
            "--wall-limit",
            "1",
            "--set",
            "solver.max_step_s=1e-6",
            "--set",
            "solver.max_steps=1000000000",
        ],
        0,
        &[],
    );
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["outcome"], "timeout", "{v}");
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .contains("wall-clock limit of 1 s"),
        "{v}"
    );
    // The step budget: 1000 attempts do not reach the end of the default retrieval.
    let o = expect(
        d,
        &["simulate", "--json", "--set", "solver.max_steps=1000"],
        0,
        &[],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["outcome"], "timeout", "{v}");
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .contains("solver.max_steps = 1000"),
        "{v}"
    );
    expect(d, &["simulate", "--wall-limit", "0"], 2, &["--wall-limit"]);
}

#[test]
fn one_sigterm_stops_a_study_of_unbounded_cases_within_a_second() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = TINY.replace("\"events.time_limit_s\" = 100.0", "")
        + "\"solver.max_step_s\" = 1e-6\n\"solver.max_steps\" = 1000000000\n";
    let p = spec(d, "endless.toml", &body);
    let out = d.join("endless");
    let mut child = Command::new(bin())
        .args([
            "study",
            "run",
            s(&p),
            "--out",
            s(&out),
            "--threads",
            "2",
            "--quiet",
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the study ended by itself"
    );
    let t0 = Instant::now();
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let code = child.wait().unwrap();
    let took = t0.elapsed();
    assert!(took < Duration::from_secs(1), "SIGTERM took {took:?}");
    assert_eq!(code.code(), Some(128 + 15));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "interrupted", "{m}");
    assert_eq!(m["cases_on_disk"], 0, "{m}");
}

#[test]
fn a_failure_at_t0_names_the_violated_constraint() {
    let t = tempfile::tempdir().unwrap();
    let o = expect(
        t.path(),
        &[
            "simulate",
            "--json",
            "--set",
            "orbit.altitude_m=150e3",
            "--set",
            "tether.length_m=1000e3",
            "--set",
            "initial.length_m=1000e3",
            "--set",
            "initial.alpha_rate_rad_per_s=0.1",
            "--set",
            "initial.beta_rate_rad_per_s=0.1",
            "--set",
            "initial.length_rate_m_per_s=100",
        ],
        0,
        &[],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["outcome"], "failed", "{v}");
    let e = v["error"].as_str().unwrap();
    // 150 km orbit, 1000 km tether hanging 0.1 rad off the vertical: the satellite would be
    // about 840 km below the surface.
    assert!(e.contains("below the Earth's surface"), "{e}");
    assert!(e.contains("orbit.altitude_m = 150000"), "{e}");
}

#[test]
fn summarize_of_a_plain_file_is_bad_input() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let f = spec(d, "plain.txt", "not a dataset\n");
    for cmd in ["summarize", "status", "rerun"] {
        let mut args = vec!["study", cmd, s(&f)];
        if cmd == "rerun" {
            args.extend(["--case", "0"]);
        }
        expect(d, &args, 2, &["plain.txt"]);
    }
}

#[test]
fn likely_mistakes_are_warned_but_accepted() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = TINY.to_string()
        + "[sample]\n\"initial.alpha_rad\" = { dist = \"normal\", mean = 0.0, std = 1e300, on_invalid = \"fail\" }\n";
    let p = spec(d, "wide.toml", &body);
    expect(
        d,
        &["study", "check", s(&p)],
        0,
        &["warning", "sample.initial.alpha_rad", "outside"],
    );
    let body = TINY
        .replace("seed = 3", "seed = 3\ndesign = \"sobol\"")
        .replace("cases = 4", "cases = 100")
        + "[sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.1, hi = 0.0 }\n";
    let p = spec(d, "sobol.toml", &body);
    expect(
        d,
        &["study", "check", s(&p)],
        0,
        &["warning", "study.cases", "power of two", "64 or 128"],
    );
    // A narrow distribution and a power of two: no warning.
    let body = body.replace("cases = 100", "cases = 128");
    let p = spec(d, "sobol.toml", &body);
    let o = expect(d, &["study", "check", s(&p)], 0, &[]);
    assert!(!text(&o.stderr).contains("warning"), "{}", text(&o.stderr));
}

/// Peak RSS [kB] of `tether ARGS` by `/usr/bin/time -v` (None where it is missing).
fn peak_rss_kb(dir: &Path, args: &[&str]) -> Option<u64> {
    let o = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    assert!(o.status.success(), "{}", text(&o.stderr));
    text(&o.stderr)
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("Maximum resident set size (kbytes): ")
        })
        .and_then(|v| v.trim().parse().ok())
}

#[test]
fn a_billion_case_study_run_by_a_shard_holds_the_memory_of_its_cases() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = |cases: &str| {
        TINY.replace("cases = 4", &format!("cases = {cases}"))
            .replace("cases_per_part = 2", "cases_per_part = 1000")
            + "[sample]\n\"initial.alpha_rad\" = { dist = \"uniform\", lo = -0.15, hi = -0.05 }\n"
    };
    let big = spec(d, "big.toml", &body("1000000000"));
    let small = spec(d, "small.toml", &body("1000"));
    let rss = |p: &Path, out: &str, shard: Option<&str>| {
        let out = d.join(out);
        let mut args = vec![
            "study",
            "run",
            s(p),
            "--out",
            s(&out),
            "--threads",
            "1",
            "--quiet",
        ];
        if let Some(sh) = shard {
            args.extend(["--shard", sh]);
        }
        peak_rss_kb(d, &args)
    };
    let (Some(b), Some(a)) = (
        rss(&big, "big", Some("7/1000000")),
        rss(&small, "small", None),
    ) else {
        eprintln!("skipped: no /usr/bin/time");
        return;
    };
    eprintln!("peak RSS: 1e9-case study, shard of 1000 cases {b} kB; 1000-case study {a} kB");
    assert!((b as f64) <= 1.1 * a as f64, "{b} kB against {a} kB");
}
