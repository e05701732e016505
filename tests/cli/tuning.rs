//! `tether study rank`, `envelope` and `sensitivity` from the outside on one tiny sweep (2 × 2
//! cells × 10 replicates of 3000 s retrievals, a few ms each): verdicts against counts known in
//! closed form, the baseline found from the base parameters, the paired difference recomputed
//! from the rows, bins that partition the rows, figures written, and bad expressions refused
//! with exit code 2.

use crate::tether;
use std::path::Path;
use tether_runner::study::dataset::{read_cases, Cell};

/// Base values of paper-thrust: inplane −0.35 rad, outofplane 0.35 rad, so cell 0 is the
/// baseline. Every case stops at the 3000 s time limit (outcome `timeout`).
const SWEEP: &str = r#"
[study]
name = "tuning-test"
seed = 5
design = "latin_hypercube"
replicates = 10

[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sweep]
"thrusters.inplane_threshold_rad" = [-0.35, -0.45]
"thrusters.outofplane_threshold_rad" = [0.35, 0.45]

[sample]
"initial.alpha_rad" = { dist = "truncated_normal", mean = -0.4, std = 0.1, lo = -0.6, hi = -0.2 }
"initial.beta_rad" = { dist = "uniform", lo = 0.2, hi = 0.5 }
"#;

fn run_sweep(dir: &Path) -> std::path::PathBuf {
    let spec = dir.join("sweep.toml");
    std::fs::write(&spec, SWEEP).unwrap();
    let out = dir.join("out");
    tether()
        .args(["study", "run"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "2", "--quiet"])
        .assert()
        .success();
    out
}

fn json(args: &[&str], dir: &Path) -> serde_json::Value {
    let out = tether()
        .args(["study"])
        .args(&args[..1])
        .arg(dir)
        .args(&args[1..])
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn rank_envelope_and_sensitivity_on_a_tiny_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_sweep(tmp.path());
    rank_verdicts_and_baseline(&out);
    rank_paired_difference_matches_the_rows(&out);
    envelope_bins_partition_the_rows(&out, tmp.path());
    sensitivity_covers_sampled_and_swept_inputs(&out, tmp.path());
    bad_expressions_exit_2(&out);
    unwritable_figures_exit_2_before_any_work(&out, tmp.path());
}

fn rank_verdicts_and_baseline(out: &Path) {
    // Every case times out: 10/10 not completed is infeasible against 1 %.
    let r = json(
        &[
            "rank",
            "--minimize",
            "total_impulse_n_s",
            "--subject-to",
            "P(not completed) <= 0.01",
        ],
        out,
    );
    let cells = r["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    assert!(cells.iter().all(|c| c["status"] == "infeasible"), "{r:#}");
    assert!(
        r["baseline"][1]
            .as_str()
            .unwrap()
            .contains("base parameters"),
        "{r:#}"
    );
    assert_eq!(r["baseline"][0], 0);
    // 0 failed of 10: one-sided 95 % Wilson upper bound z²/(n + z²) = 2.70554/12.70554 = 0.2129
    // (z = 1.644854): feasible against 0.5, undecided against 0.05, and the zero-event n for
    // 5 % is the smallest n > z²(1 − c)/c = 51.4, i.e. 52.
    let r = json(
        &[
            "rank",
            "--minimize",
            "total_impulse_n_s",
            "--subject-to",
            "P(failed) <= 0.5",
        ],
        out,
    );
    let c0 = &r["cells"][0]["constraints"][0];
    assert_eq!(c0["verdict"], "feasible");
    assert!(
        (c0["upper"].as_f64().unwrap() - 0.212_9).abs() < 1e-4,
        "{c0}"
    );
    let r = json(
        &[
            "rank",
            "--minimize",
            "total_impulse_n_s",
            "--subject-to",
            "P(failed) <= 0.05",
        ],
        out,
    );
    let c0 = &r["cells"][0]["constraints"][0];
    assert_eq!(c0["verdict"], "undecided");
    assert_eq!(c0["replicates_to_decide"], 52);
}

fn rank_paired_difference_matches_the_rows(out: &Path) {
    let r = json(
        &["rank", "--minimize", "total_impulse_n_s", "--baseline", "0"],
        out,
    );
    let (names, rows) = read_cases(out).unwrap();
    let col = |n: &str| names.iter().position(|c| c == n).unwrap();
    let (ic, ir, ii) = (col("cell_id"), col("replicate"), col("total_impulse_n_s"));
    let value = |cell: u64, rep: u64| {
        rows.iter()
            .find(|r| r[ic] == Cell::U(cell) && r[ir] == Cell::U(rep))
            .and_then(|r| r[ii].as_f64())
            .unwrap()
    };
    for c in r["cells"].as_array().unwrap() {
        let cell = c["cell"].as_u64().unwrap();
        if cell == 0 {
            assert!(c["vs_baseline"].is_null());
            continue;
        }
        let d: f64 = (0..10).map(|k| value(cell, k) - value(0, k)).sum::<f64>() / 10.0;
        let got = c["vs_baseline"]["difference"]["estimate"].as_f64().unwrap();
        assert!(
            (got - d).abs() <= 1e-9 * d.abs().max(1.0),
            "cell {cell}: {got} vs {d}"
        );
        // The best cell is picked from 3 comparisons: its interval is Bonferroni-adjusted.
        let m = c["vs_baseline"]["comparisons"].as_u64().unwrap();
        assert_eq!(m, if c["rank"] == 1 { 3 } else { 1 });
    }
}

fn envelope_bins_partition_the_rows(out: &Path, tmp: &Path) {
    let png = tmp.join("env.png");
    let e = json(
        &[
            "envelope",
            "--x",
            "initial.alpha_rad",
            "--y",
            "initial.beta_rad",
            "--bins",
            "3",
            "--event",
            "timeout",
            "--figure",
            png.to_str().unwrap(),
        ],
        out,
    );
    let bins = e["bins"].as_array().unwrap();
    assert_eq!(bins.len(), 9);
    let n: u64 = bins.iter().map(|b| b["n"].as_u64().unwrap()).sum();
    let k: u64 = bins.iter().map(|b| b["events"].as_u64().unwrap()).sum();
    assert_eq!(
        (n, k),
        (40, 40),
        "every row in one bin, every row a timeout"
    );
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

fn sensitivity_covers_sampled_and_swept_inputs(out: &Path, tmp: &Path) {
    let png = tmp.join("sens.png");
    let s = json(
        &[
            "sensitivity",
            "--output",
            "total_impulse_n_s",
            "--figure",
            png.to_str().unwrap(),
        ],
        out,
    );
    let inputs: Vec<&str> = s[0]["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["input"].as_str().unwrap())
        .collect();
    assert_eq!(
        inputs,
        [
            "initial.alpha_rad",
            "initial.beta_rad",
            "thrusters.inplane_threshold_rad",
            "thrusters.outofplane_threshold_rad"
        ]
    );
    for e in s[0]["inputs"].as_array().unwrap() {
        let r = e["spearman"]["coefficient"]["estimate"].as_f64().unwrap();
        assert!((-1.0..=1.0).contains(&r));
    }
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

fn bad_expressions_exit_2(out: &Path) {
    for args in [
        vec!["--minimize", "nope_column"],
        vec![
            "--minimize",
            "total_impulse_n_s",
            "--subject-to",
            "P(not completed) <= 2",
        ],
        vec![
            "--minimize",
            "total_impulse_n_s",
            "--subject-to",
            "P(not completed",
        ],
        vec!["--minimize", "total_impulse_n_s", "--baseline", "99"],
    ] {
        let a = tether()
            .args(["study", "rank"])
            .arg(out)
            .args(&args)
            .assert()
            .code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A figure into a missing directory, onto a directory, or in a format not written is refused
/// naming `--figure` (it used to fail after the analysis with the plotting backend's error).
fn unwritable_figures_exit_2_before_any_work(out: &Path, tmp: &Path) {
    let missing = tmp.join("no-such-dir").join("f.png");
    let onto_dir = tmp.join("dir.png");
    std::fs::create_dir(&onto_dir).unwrap();
    let svg = tmp.join("f.svg");
    let cases: [(&[&str], &Path, &str); 4] = [
        (
            &["rank", "--minimize", "total_impulse_n_s"],
            &missing,
            "an existing directory",
        ),
        (&["sensitivity"], &onto_dir, "this is a directory"),
        (
            &["envelope", "--x", "thrusters.inplane_threshold_rad"],
            &missing,
            "an existing directory",
        ),
        (
            &["rank", "--minimize", "total_impulse_n_s"],
            &svg,
            "ending in .png",
        ),
    ];
    for (args, figure, needle) in cases {
        let o = tether()
            .arg("study")
            .arg(args[0])
            .arg(out)
            .args(&args[1..])
            .arg("--figure")
            .arg(figure)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--figure") && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(o.stdout.is_empty(), "{args:?}: printed before refusing");
    }
    assert!(!svg.exists() && !missing.parent().unwrap().exists());
}

#[test]
fn confirmation_spec_checks_with_its_precision() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/threshold-confirm.toml");
    let out = tether()
        .args(["study", "check"])
        .arg(&spec)
        .args(["--pilot", "0"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // 300 failure-free replicates: one-sided 95 % Wilson bound z²/(n + z²) = 2.70554/302.70554
    // = 0.008938 <= 1 %, which is what the confirmation run is sized for.
    assert!(
        text.contains("cases: 2400 = 8 cell(s) x 300 replicate(s)"),
        "{text}"
    );
    assert!(
        text.contains("the one-sided upper bound is 0.008938"),
        "{text}"
    );
    assert!(
        text.contains("P <= 1 % needs 268 failure-free replicates"),
        "{text}"
    );
}

/// k = 2 random keys, N = 16 base points: 64 rows in Saltelli layout.
const SALTELLI: &str = r#"
[study]
name = "saltelli-test"
seed = 3
design = "saltelli"
cases = 64

[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.6, hi = -0.2 }
"initial.beta_rad" = { dist = "uniform", lo = 0.2, hi = 0.5 }
"#;

#[test]
fn saltelli_counts_are_checked_and_sensitivity_gives_sobol_indices() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, SALTELLI.replace("cases = 64", "cases = 60")).unwrap();
    let a = tether().args(["study", "check"]).arg(&bad).assert().code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        err.contains("N·(k+2) = N·4") && err.contains("64 (N = 16)"),
        "{err}"
    );
    let spec = tmp.path().join("s.toml");
    std::fs::write(&spec, SALTELLI).unwrap();
    let out = tmp.path().join("out");
    tether()
        .args(["study", "run"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .assert()
        .success();
    let s = json(&["sensitivity", "--output", "total_impulse_n_s"], &out);
    let c = &s["sobol"][0];
    assert_eq!(c["base_rows"], 16);
    let keys: Vec<&str> = c["indices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e[0].as_str().unwrap())
        .collect();
    assert_eq!(keys, ["initial.alpha_rad", "initial.beta_rad"]);
    assert_eq!(
        c["indices"][0][1]["total"]["method"],
        "sobol_jansen_bootstrap"
    );
}
