//! `tether simulate`, `tether config` and `tether presets` from the outside: the paper case runs
//! to completion, JSON and trajectories are well formed, a saved config round-trips, and bad
//! input exits with code 2 and a message naming the key.

use crate::tether;
use predicates::prelude::*;

#[test]
fn paper_thrust_preset_completes() {
    let out = tether()
        .args(["simulate", "--preset", "paper-thrust", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["outcome"], "completed");
    assert!((v["final_length_m"].as_f64().unwrap() - 9.0).abs() < 1e-6);
    assert!(v["slack_time_s"].is_null());
    // Paper Sec. II: "completed in approximately 10 h".
    let t = v["retrieval_time_s"].as_f64().unwrap() / 3600.0;
    assert!((9.0..12.0).contains(&t), "retrieval time {t} h");
}

#[test]
fn table_output_is_readable() {
    tether()
        .args(["simulate", "--preset", "paper-tension-only"])
        .assert()
        .success()
        .stdout(predicate::str::contains("outcome              slack"))
        .stdout(predicate::str::contains("slack time"));
}

#[test]
fn trajectory_files_parquet_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("t.parquet");
    let csv = dir.path().join("t.csv");
    for f in [&pq, &csv] {
        tether()
            .args([
                "simulate",
                "--preset",
                "paper-fast",
                "--set",
                "events.time_limit_s=3600",
                "--sample-interval",
                "60",
            ])
            .arg("--trajectory")
            .arg(f)
            .assert()
            .success();
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    for col in [
        "t_s",
        "length_m",
        "length_rate_m_per_s",
        "alpha_rad",
        "beta_rad",
        "alpha_rate_rad_per_s",
        "beta_rate_rad_per_s",
        "tension_exit_n",
        "tension_sat_n",
        "thrust_inplane_n",
        "thrust_outofplane_n",
        "thrust_axial_n",
        "q1_m",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "missing column {col} in {header}"
        );
    }
    // 3600 s at 60 s: start, 60 samples, end (the last sample and the end coincide in time).
    let rows = text.lines().count() - 1;
    assert!((61..=63).contains(&rows), "{rows} rows");
    assert!(std::fs::metadata(&pq).unwrap().len() > 0);
    let bytes = std::fs::read(&pq).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
}

#[test]
fn config_round_trips_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p.toml");
    let out = tether()
        .args(["config", "--preset", "paper-fast"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("# [1/s] retrieval rate epsilon"),
        "keys must be commented"
    );
    std::fs::write(&file, &text).unwrap();
    let a = tether()
        .args([
            "simulate",
            "--preset",
            "paper-fast",
            "--json",
            "--set",
            "events.time_limit_s=2000",
        ])
        .output()
        .unwrap();
    let b = tether()
        .arg("simulate")
        .arg("--config")
        .arg(&file)
        .args(["--json", "--set", "events.time_limit_s=2000"])
        .output()
        .unwrap();
    let strip = |o: &[u8]| {
        let mut v: serde_json::Value = serde_json::from_slice(o).unwrap();
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    assert_eq!(strip(&a.stdout), strip(&b.stdout));
}

#[test]
fn presets_are_listed() {
    tether()
        .arg("presets")
        .assert()
        .success()
        .stdout(predicate::str::contains("paper-thrust"))
        .stdout(predicate::str::contains("paper-tension-only"))
        .stdout(predicate::str::contains("paper-fast"));
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--set", "tether.modez=3"], "tether.modez"),
        (&["simulate", "--set", "tether.modes=0"], "tether.modes"),
        (&["simulate", "--set", "tether.modes=9"], "tether.modes"),
        (
            &["simulate", "--set", "satellite.mass_kg=-5"],
            "satellite.mass_kg",
        ),
        (
            &["simulate", "--set", "satellite.mass_kg=heavy"],
            "satellite.mass_kg",
        ),
        (
            &["simulate", "--set", "satellite.mass_kg=nan"],
            "satellite.mass_kg",
        ),
        (&["simulate", "--set", "drum.locked=3"], "drum.locked"),
        (
            &["simulate", "--set", "environment.gravity=flat"],
            "environment.gravity",
        ),
        (
            &["simulate", "--set", "thrusters.inplane_threshold_rad=0.35"],
            "thrusters.inplane_threshold_rad",
        ),
        (&["simulate", "--set", "novalue"], "KEY=VALUE"),
        (&["simulate", "--preset", "nope"], "nope"),
        (
            &["simulate", "--sample-interval=-1", "--trajectory", "x.csv"],
            "--sample-interval",
        ),
        (
            // A negative number after a space is the value, not an unknown flag.
            &[
                "simulate",
                "--sample-interval",
                "-1",
                "--trajectory",
                "x.csv",
            ],
            "--sample-interval -1: expected a positive number of seconds",
        ),
        (
            &["simulate", "--wall-limit", "-5"],
            "--wall-limit -5: expected a positive number of seconds",
        ),
        (&["simulate", "--trajectory", "x.txt"], ".parquet or .csv"),
        (
            &["simulate", "--trajectory", "/no/such/dir/x.parquet"],
            "--trajectory /no/such/dir/x.parquet: expected a file in an existing directory",
        ),
        (
            &["simulate", "--set", "tether.breaking_load_n=-100"],
            "tether.breaking_load_n",
        ),
        (
            &["simulate", "--set", "events.min_satellite_altitude_m=-1"],
            "events.min_satellite_altitude_m",
        ),
        (
            // A floor above the 233 km orbit of the drum.
            &["simulate", "--set", "events.min_satellite_altitude_m=250e3"],
            "events.min_satellite_altitude_m",
        ),
        (
            &["simulate", "--set", "events.at_tether_end=hold"],
            "events.at_tether_end",
        ),
    ];
    for (args, needle) in cases {
        tether()
            .args(*args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(*needle))
            .stderr(predicate::str::contains("panicked").not());
    }
}

#[test]
fn a_trajectory_onto_a_directory_is_bad_input_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("run.parquet");
    std::fs::create_dir(&target).unwrap();
    tether()
        .arg("simulate")
        .arg("--trajectory")
        .arg(&target)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("this is a directory"));
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn bad_config_file_names_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[tether]\nmodes = \n", "malformed TOML"),
        ("[tether]\ncolour = 3\n", "tether.colour"),
        ("[tether]\nlength_m = \"long\"\n", "tether.length_m"),
        ("[initial]\nlength_m = 2e5\n", "initial.length_m"),
        ("preset = 3\n", "preset"),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let f = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&f, text).unwrap();
        tether()
            .arg("simulate")
            .arg("--config")
            .arg(&f)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(f.display().to_string()))
            .stderr(predicate::str::contains(*needle));
    }
    tether()
        .args(["simulate", "--config", "/nonexistent/p.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("/nonexistent/p.toml"));
}

#[test]
fn drum_locked_holds_the_length() {
    let out = tether()
        .args([
            "simulate",
            "--preset",
            "stationkeeping",
            "--set",
            "events.time_limit_s=3000",
            "--json",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["outcome"], "timeout");
    assert_eq!(v["final_length_m"].as_f64().unwrap(), 100_000.0);
}

#[test]
fn committed_paper_results_are_current() {
    // results/paper/ is regenerated by `tether paper`; the committed files must match a fresh
    // run byte for byte, so a model or preset change cannot leave stale figures behind.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    tether()
        .current_dir(&root)
        .args(["paper", "--check"])
        .assert()
        .success();
}

/// The JSON summary of `tether simulate` with the given `--set`s.
fn summary_json(sets: &[&str]) -> serde_json::Value {
    let mut cmd = tether();
    cmd.args(["simulate", "--json"]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn each_new_outcome_ends_its_case() {
    // initial.alpha_rad = 0.3 makes the torque law pay the whole tether out (the brake then
    // holds it); each key below turns one consequence into the end of the run.
    let cases: &[(&[&str], &str)] = &[
        (&["initial.alpha_rad=0.3"], "completed"),
        (
            &["initial.alpha_rad=0.3", "events.at_tether_end=stop"],
            "tether_end",
        ),
        (
            &[
                "initial.alpha_rad=0.3",
                "events.min_satellite_altitude_m=134e3",
            ],
            "altitude_floor",
        ),
        (
            &["initial.alpha_rad=0.3", "tether.breaking_load_n=600"],
            "tether_broken",
        ),
    ];
    for (sets, outcome) in cases {
        let v = summary_json(sets);
        assert_eq!(v["outcome"], *outcome, "{sets:?}: {v}");
        assert!(v["max_length_m"].as_f64().unwrap() <= 100.0e3, "{sets:?}");
        if *outcome != "completed" {
            assert!(v["retrieval_time_s"].is_null(), "{sets:?}");
        }
    }
    let braked = summary_json(&["initial.alpha_rad=0.3"]);
    assert!(braked["tether_end_count"].as_u64().unwrap() >= 1);
    assert!(braked["first_tether_end_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn help_lists_every_outcome() {
    let out = tether().args(["simulate", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for o in tether_core::Outcome::ALL {
        assert!(
            text.contains(o.as_str()),
            "{} missing in\n{text}",
            o.as_str()
        );
    }
}
