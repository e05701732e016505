//! Input distributions against their parameter's valid range, from the outside: a normal that
//! can draw outside the range is refused by `study check` and `study run` naming the key and the
//! probability outside (checked against Φ computed here independently), accepted with
//! `truncate = true` (no case then fails for its range) or with `on_invalid = "fail"` (exactly
//! the out-of-range draws become failed rows).
//!
//! Designs users bring and design-aware statements: `design = "table"` from CSV and Parquet
//! files (rows are the table's values exactly, bit-identical across threads and shards, the
//! study directory self-contained, every bad table refused with exit 2 and nothing written);
//! Sobol' `scramblings = K` (the `scrambling` column, each scrambling a balanced Sobol' prefix);
//! a resized Latin hypercube refused with the reason in plain words.

use crate::{run_ok, run_refused, s, tether, write_spec as write};
use std::path::{Path, PathBuf};
use tether_runner::study::dataset::{read_cases, Cell};

/// Short cases (10 km, 3000 s time limit): a few ms each; `OPTION` is replaced per test.
const SPEC: &str = r#"
[study]
name = "honest"
seed = 11
cases = 48
cases_per_part = 16

[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sample]
"environment.density_scale" = { dist = "normal", mean = 1.0, std = 0.6OPTION }
"#;

fn write_spec(dir: &Path, option: &str) -> PathBuf {
    let p = dir.join("honest.toml");
    std::fs::write(&p, SPEC.replace("OPTION", option)).unwrap();
    p
}

/// Φ(x) for x < 0 by Marsaglia's series Φ(x) = ½ + φ(x)·Σ x^(2n+1)/(1·3·…·(2n+1)) (Marsaglia
/// 2004, J. Stat. Softw. 11(4)); converges to double precision for |x| < 5.
fn phi(x: f64) -> f64 {
    let (mut term, mut sum, mut n) = (x, x, 1.0);
    while term.abs() > 1e-18 * sum.abs() {
        n += 2.0;
        term *= x * x / n;
        sum += term;
    }
    0.5 + sum * (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// The number just before `marker` in `text`.
fn number_before(text: &str, marker: &str) -> f64 {
    let at = text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker:?} in {text}"));
    let head = text[..at].trim_end();
    let start = head
        .rfind(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
        .map_or(0, |i| i + 1);
    head[start..].parse().unwrap()
}

fn density_rows(out: &Path) -> Vec<(f64, bool, Option<String>)> {
    let (names, rows) = read_cases(out).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (d, o, e) = (
        col("environment__density_scale"),
        col("outcome"),
        col("error"),
    );
    rows.iter()
        .map(|r| {
            let Cell::F(bits) = r[d] else {
                panic!("density_scale is a float column")
            };
            let x = f64::from_bits(bits);
            let err = match &r[e] {
                Cell::S(t) => Some(t.clone()),
                _ => None,
            };
            (x, r[o] == Cell::S("failed".into()), err)
        })
        .collect()
}

#[test]
fn a_normal_that_can_leave_its_range_is_refused_naming_key_and_fraction() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), "");
    // density_scale >= 0: P(normal(1, 0.6) < 0) = Φ(−1/0.6) = 0.04779.
    let expected = phi(-1.0 / 0.6);
    assert!((expected - 0.04779).abs() < 1e-5, "{expected}");
    let out = t.path().join("out");
    for cmd in [
        vec!["study", "check", s(&spec), "--pilot", "0"],
        vec!["study", "run", s(&spec), "--out", s(&out), "--quiet"],
    ] {
        let o = tether().args(&cmd).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("sample.environment.density_scale"), "{err}");
        assert!(
            err.contains("truncate = true") && err.contains("on_invalid"),
            "{err}"
        );
        let percent = number_before(&err, "% below 0");
        assert!(
            (percent - 100.0 * expected).abs() < 6e-4,
            "{percent} vs {expected}"
        );
    }
    assert!(!out.exists(), "nothing written");
}

#[test]
fn truncate_true_samples_inside_the_range_and_no_case_fails_for_it() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), ", truncate = true");
    let o = tether()
        .args(["study", "check", s(&spec), "--pilot", "0"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(
        words.contains("truncated to the parameter's valid range [0, inf]"),
        "{words}"
    );
    let out = t.path().join("out");
    let r = tether()
        .args(["study", "run", s(&spec), "--out", s(&out), "--quiet"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let canonical = std::fs::read_to_string(out.join("study.toml")).unwrap();
    assert!(canonical.contains("truncate = true"), "{canonical}");
    let rows = density_rows(&out);
    assert_eq!(rows.len(), 48);
    for (x, _, err) in &rows {
        assert!(*x >= 0.0, "{x}");
        assert!(
            !err.as_deref().unwrap_or("").contains("density_scale"),
            "{err:?}"
        );
    }
    // 48 draws of the untruncated normal would hold about 2.3 below 0; the truncated ones still
    // reach the lower tail: some draw lies below the 20 % quantile 1 − 0.6·0.8416 = 0.495.
    assert!(rows.iter().any(|(x, _, _)| *x < 0.495));
}

#[test]
fn on_invalid_fail_keeps_out_of_range_draws_as_failed_rows() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), ", on_invalid = \"fail\"");
    let o = tether()
        .args(["study", "check", s(&spec), "--pilot", "0"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(words.contains("run as failed cases"), "{words}");
    let out = t.path().join("out");
    let r = tether()
        .args(["study", "run", s(&spec), "--out", s(&out), "--quiet"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rows = density_rows(&out);
    assert!(
        rows.iter().any(|(x, _, _)| *x < 0.0),
        "seed 11 draws some below 0"
    );
    for (x, failed, err) in &rows {
        let named = err.as_deref().unwrap_or("").contains("density_scale");
        assert_eq!(*x < 0.0, *failed && named, "density {x}: {err:?}");
    }
}

/// Short cases for the table tests; `TABLE` is replaced by the table's file name.
const TABLE_SPEC: &str = r#"
[study]
name = "table"
seed = 3
design = "table"
cases_per_part = 4

[base]
preset = "paper-thrust"
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[table]
file = "TABLE"
"#;

/// A run table as gmat-sweep writes one: dotted keys, the dataset's own `__` spelling, an
/// integer key, a quoted field, CRLF line ends.
const CSV: &str = "initial.alpha_rad,environment__density_scale,\"tether.modes\"\r\n\
-0.1,1.0,2\r\n-0.05,0.9,3\r\n0.0,1.1,2\r\n0.05,0.8,1\r\n0.1,1.2,3\r\n-0.15,0.7,2\r\n0.12,1.05,1\r\n";

/// Runs a spec into `one` on one thread and into `two` on two.
fn run_on_one_and_two_threads(spec: &Path, one: &Path, two: &Path) {
    for (out, threads) in [(one, "1"), (two, "2")] {
        let args = [
            "study",
            "run",
            s(spec),
            "--out",
            s(out),
            "--threads",
            threads,
            "--quiet",
        ];
        run_ok(&args);
    }
}

/// (alpha, density, modes) of every row, by case id.
fn table_rows(out: &Path) -> Vec<(u64, f64, f64, i64)> {
    let (names, rows) = read_cases(out).unwrap();
    let col = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let (r, a, d, m) = (
        col("replicate"),
        col("initial__alpha_rad"),
        col("environment__density_scale"),
        col("tether__modes"),
    );
    rows.iter()
        .map(|row| match (&row[r], &row[a], &row[d], &row[m]) {
            (Cell::U(r), Cell::F(a), Cell::F(d), Cell::I(m)) => {
                (*r, f64::from_bits(*a), f64::from_bits(*d), *m)
            }
            other => panic!("{other:?}"),
        })
        .collect()
}

/// The CSV's data rows parsed here, independently of the engine.
fn csv_values() -> Vec<(f64, f64, i64)> {
    CSV.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.trim_end().split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn csv_table_rows_are_the_tables_values_across_threads_shards_and_machines() {
    let t = tempfile::tempdir().unwrap();
    let csv = write(t.path(), "runs.csv", CSV);
    let spec = write(
        t.path(),
        "table.toml",
        &TABLE_SPEC.replace("TABLE", "runs.csv"),
    );
    let (one, two, shards) = (
        t.path().join("one"),
        t.path().join("two"),
        t.path().join("sh"),
    );
    run_on_one_and_two_threads(&spec, &one, &two);
    for i in ["0/2", "1/2"] {
        run_ok(&[
            "study",
            "run",
            s(&spec),
            "--out",
            s(&shards),
            "--shard",
            i,
            "--quiet",
        ]);
    }
    let want = csv_values();
    let rows = table_rows(&one);
    assert_eq!(rows.len(), want.len(), "one case per row");
    for ((r, a, d, m), (wa, wd, wm)) in rows.iter().zip(&want) {
        assert_eq!(
            (a.to_bits(), d.to_bits(), *m),
            (wa.to_bits(), wd.to_bits(), *wm),
            "row {r}"
        );
    }
    assert_eq!(
        read_cases(&one).unwrap(),
        read_cases(&two).unwrap(),
        "threads"
    );
    assert_eq!(
        read_cases(&one).unwrap(),
        read_cases(&shards).unwrap(),
        "shards"
    );
    self_contained_and_refused_when_the_table_changes(t.path(), &csv, &spec, &one);
}

/// The study directory is self-contained and its hash covers the file: the SHA-256 of the
/// CSV's bytes (computed here) is in study.toml, and with the CSV gone a resume from the
/// directory's own study.toml (another machine) joins the run.
fn self_contained_and_refused_when_the_table_changes(
    dir: &Path,
    csv: &Path,
    spec: &Path,
    one: &Path,
) {
    let sha: String = sha2::Sha256::digest(CSV.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let toml = std::fs::read_to_string(one.join("study.toml")).unwrap();
    assert!(
        toml.contains(&format!("source_sha256 = \"{sha}\"")),
        "{toml}"
    );
    std::fs::remove_file(csv).unwrap();
    let own = one.join("study.toml");
    run_ok(&[
        "study",
        "run",
        s(&own),
        "--out",
        s(one),
        "--resume",
        "--quiet",
    ]);
    // A changed table is another study, and the refusal says why.
    write(dir, "runs.csv", &CSV.replace("0.12,1.05,1", "0.12,1.06,1"));
    run_refused(
        &[
            "study",
            "run",
            s(spec),
            "--out",
            s(one),
            "--resume",
            "--quiet",
        ],
        "table file changed",
    );
}

use sha2::Digest as _;

#[test]
fn a_table_crossed_with_a_sweep_repeats_its_rows_in_every_cell() {
    let t = tempfile::tempdir().unwrap();
    write(t.path(), "runs.csv", CSV);
    let text =
        TABLE_SPEC.replace("TABLE", "runs.csv") + "[sweep]\n\"thrusters.zeta\" = [5.0, 10.0]\n";
    let spec = write(t.path(), "table.toml", &text);
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let rows = table_rows(&out);
    let want = csv_values();
    assert_eq!(rows.len(), 2 * want.len());
    for (i, (r, a, _, _)) in rows.iter().enumerate() {
        assert_eq!(*r as usize, i % want.len());
        assert_eq!(a.to_bits(), want[i % want.len()].0.to_bits());
    }
}

#[test]
fn parquet_table_rows_are_the_tables_values() {
    use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
    use std::sync::Arc;
    let t = tempfile::tempdir().unwrap();
    let want = csv_values();
    let cols: Vec<(&str, ArrayRef)> = vec![
        (
            "initial.alpha_rad",
            Arc::new(Float64Array::from_iter_values(want.iter().map(|w| w.0))),
        ),
        (
            "environment.density_scale",
            Arc::new(Float64Array::from_iter_values(want.iter().map(|w| w.1))),
        ),
        (
            "tether__modes",
            Arc::new(Int64Array::from_iter_values(want.iter().map(|w| w.2))),
        ),
    ];
    let batch = RecordBatch::try_from_iter(cols).unwrap();
    let path = t.path().join("runs.parquet");
    let mut w = parquet::arrow::ArrowWriter::try_new(
        std::fs::File::create(&path).unwrap(),
        batch.schema(),
        None,
    )
    .unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
    let spec = write(
        t.path(),
        "table.toml",
        &TABLE_SPEC.replace("TABLE", "runs.parquet"),
    );
    let out = t.path().join("out");
    run_ok(&["study", "run", s(&spec), "--out", s(&out), "--quiet"]);
    let rows = table_rows(&out);
    assert_eq!(rows.len(), want.len());
    for ((_, a, d, m), (wa, wd, wm)) in rows.iter().zip(&want) {
        assert_eq!(
            (a.to_bits(), d.to_bits(), *m),
            (wa.to_bits(), wd.to_bits(), *wm)
        );
    }
}

/// `CSV` with a run-id column in front and a quoted note (with a comma) at the end.
fn csv_with_bookkeeping() -> String {
    CSV.lines()
        .enumerate()
        .map(|(i, l)| match i {
            0 => format!("run_id,{l},note\r\n"),
            _ => format!("r{i},{l},\"see log, page {i}\"\r\n"),
        })
        .collect()
}

#[test]
fn a_tables_bookkeeping_columns_are_skipped_by_ignore_and_refused_without_it() {
    let t = tempfile::tempdir().unwrap();
    write(t.path(), "runs.csv", CSV);
    write(t.path(), "ids.csv", &csv_with_bookkeeping());
    let plain = write(
        t.path(),
        "plain.toml",
        &TABLE_SPEC.replace("TABLE", "runs.csv"),
    );
    let spec = |name: &str, ignore: &str| {
        let text = TABLE_SPEC.replace("TABLE", "ids.csv") + ignore;
        write(t.path(), name, &text)
    };
    // Without `ignore` the id column is an unknown key, and the message says what to do.
    let bare = spec("bare.toml", "");
    let err = run_refused(
        &["study", "check", s(&bare), "--pilot", "0"],
        "column `run_id`",
    );
    assert!(
        err.contains("ids.csv") && err.contains("ignore = [\"run_id\"]"),
        "{err}"
    );
    // A name that is not a column is refused, naming it and the header.
    let typo = spec("typo.toml", "ignore = [\"run_id\", \"notes\"]\n");
    let out = t.path().join("typo");
    let err = run_refused(&["study", "run", s(&typo), "--out", s(&out)], "`notes`");
    assert!(
        err.contains("not a column") && err.contains("`note`"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // With both named, the cases are the plain table's, input for input and result for result.
    let ids = spec("ids.toml", "ignore = [\"run_id\", \"note\"]\n");
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    for (sp, out) in [(&plain, &a), (&ids, &b)] {
        run_ok(&["study", "run", s(sp), "--out", s(out), "--quiet"]);
    }
    assert_eq!(table_rows(&a), table_rows(&b));
    let impulses = |out: &Path| {
        let (names, rows) = read_cases(out).unwrap();
        let k = names.iter().position(|n| n == "total_impulse_n_s").unwrap();
        rows.into_iter().map(|r| r[k].clone()).collect::<Vec<_>>()
    };
    assert_eq!(impulses(&a), impulses(&b));
    let canonical = std::fs::read_to_string(b.join("study.toml")).unwrap();
    assert!(!canonical.contains("run_id"), "{canonical}");
}

#[test]
fn bad_tables_are_refused_naming_file_row_column_and_value() {
    let header = "initial.alpha_rad,environment.density_scale\n";
    let cases: &[(&str, Option<&str>, &[&str])] = &[
        ("missing file", None, &["missing.csv", "cannot read"]),
        (
            "unknown column",
            Some("initial.alpha,environment.density_scale\n0.1,1.0\n"),
            &["column `initial.alpha`", "initial.alpha_rad"],
        ),
        (
            "non-numeric",
            Some(&*format!("{header}0.1,1.0\n0.2,heavy\n")),
            &[
                "row 2 (line 3)",
                "column `environment.density_scale`",
                "\"heavy\"",
                "a finite number",
            ],
        ),
        (
            "NaN",
            Some(&*format!("{header}nan,1.0\n")),
            &[
                "row 1",
                "column `initial.alpha_rad`",
                "\"nan\"",
                "a finite number",
            ],
        ),
        (
            "empty cell",
            Some(&*format!("{header}0.1,\n")),
            &["row 1", "an empty cell"],
        ),
        (
            "out of range",
            Some(&*format!("{header}0.1,1.0\n0.1,-2.0\n")),
            &[
                "row 2",
                "column `environment.density_scale`",
                "-2",
                "out of range: expected",
            ],
        ),
        ("empty table", Some(header), &["no rows"]),
        ("empty file", Some(""), &["empty file"]),
        (
            "duplicate column",
            Some("initial.alpha_rad,initial__alpha_rad\n0.1,0.1\n"),
            &["given twice"],
        ),
        (
            "ragged row",
            Some(&*format!("{header}0.1\n")),
            &["line 2", "1 fields: expected 2"],
        ),
    ];
    for (what, csv, want) in cases {
        refused(what, *csv, want);
    }
}

/// A table (None: no file) is refused by `check` and `run` with exit 2, naming the file and
/// each of `want`, and nothing is written.
fn refused(what: &str, csv: Option<&str>, want: &[&str]) {
    let t = tempfile::tempdir().unwrap();
    let name = if csv.is_some() {
        "runs.csv"
    } else {
        "missing.csv"
    };
    if let Some(text) = csv {
        write(t.path(), "runs.csv", text);
    }
    let spec = write(t.path(), "table.toml", &TABLE_SPEC.replace("TABLE", name));
    let out = t.path().join("out");
    for cmd in [
        vec!["study", "check", s(&spec), "--pilot", "0"],
        vec!["study", "run", s(&spec), "--out", s(&out), "--quiet"],
    ] {
        let o = tether().args(&cmd).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(name), "{what}: names the file: {err}");
        for w in want {
            assert!(err.contains(w), "{what}: {w:?} in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!out.exists(), "{what}: nothing written");
}

#[test]
fn table_design_refuses_what_does_not_combine() {
    let t = tempfile::tempdir().unwrap();
    write(t.path(), "runs.csv", CSV);
    let base = TABLE_SPEC.replace("TABLE", "runs.csv");
    let cases = [
        (base.replace("[table]", "[sample]\n\"initial.beta_rad\" = { dist = \"uniform\", lo = 0.0, hi = 0.1 }\n[table]"), "takes its inputs from the table"),
        (base.replace("design = \"table\"", "design = \"table\"\ncases = 5"), "the table has 7 rows"),
        (base.replace("design = \"table\"", "design = \"monte_carlo\"\ncases = 5"), "only with design = \"table\""),
        (base.replace("[table]\nfile = \"runs.csv\"", ""), "`table`: missing"),
        (base.clone() + "[sweep]\n\"initial.alpha_rad\" = [0.0, 0.1]\n", "also a [sweep] axis"),
        (base.replace("design = \"table\"", "design = \"table\"\nscramblings = 2"), "only with design = \"sobol\""),
    ];
    for (text, want) in cases {
        let spec = write(t.path(), "table.toml", &text);
        let o = tether()
            .args(["study", "check", s(&spec), "--pilot", "0"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{want}: {err}");
        assert!(err.contains(want), "{want:?} in {err}");
    }
}

/// A Sobol' study over two uniform keys; `K` and `N` are replaced.
const SOBOL_SPEC: &str = r#"
[study]
name = "rqmc"
seed = 9
design = "sobol"
scramblings = K
cases = N
cases_per_part = 8
[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0
[sample]
"initial.alpha_rad" = { dist = "uniform", lo = -0.2, hi = 0.2 }
"initial.beta_rad" = { dist = "uniform", lo = -0.1, hi = 0.1 }
"#;

#[test]
fn sobol_scramblings_are_balanced_prefixes_with_a_scrambling_column() {
    let t = tempfile::tempdir().unwrap();
    let spec = write(
        t.path(),
        "rqmc.toml",
        &SOBOL_SPEC.replace("K", "4").replace("N", "32"),
    );
    let (one, two) = (t.path().join("one"), t.path().join("two"));
    run_on_one_and_two_threads(&spec, &one, &two);
    let (names, rows) = read_cases(&one).unwrap();
    assert_eq!((names, rows.clone()), read_cases(&two).unwrap(), "threads");
    let (names, _) = read_cases(&one).unwrap();
    assert_eq!(names[3], "scrambling", "{names:?}");
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (ia, ib) = (col("initial__alpha_rad"), col("initial__beta_rad"));
    let unit = |c: &Cell, lo: f64, hi: f64| match c {
        Cell::F(b) => (f64::from_bits(*b) - lo) / (hi - lo),
        other => panic!("{other:?}"),
    };
    let mut strata = [[[false; 8]; 2]; 4];
    for row in &rows {
        let (Cell::U(r), Cell::U(k)) = (&row[2], &row[3]) else {
            panic!("{row:?}")
        };
        assert_eq!(*k, r % 4, "interleaved scramblings");
        // Each scrambling's 8 points put one point in each eighth of each key's range.
        for (d, u) in [unit(&row[ia], -0.2, 0.2), unit(&row[ib], -0.1, 0.1)]
            .into_iter()
            .enumerate()
        {
            let b = (u * 8.0) as usize;
            assert!(
                !strata[*k as usize][d][b],
                "scrambling {k} dim {d} stratum {b}"
            );
            strata[*k as usize][d][b] = true;
        }
    }
    // Independent scramblings: the first points of the four scramblings differ.
    let firsts: std::collections::BTreeSet<u64> = rows[..4]
        .iter()
        .map(|r| match r[ia] {
            Cell::F(b) => b,
            _ => 0,
        })
        .collect();
    assert_eq!(firsts.len(), 4);
    // A count that is not a multiple of K is refused; one that is not K·2^m is a warning.
    for (n, code, want) in [("30", 2, "multiple of 4"), ("24", 0, "6 per scrambling")] {
        let spec = write(
            t.path(),
            "rqmc.toml",
            &SOBOL_SPEC.replace("K", "4").replace("N", n),
        );
        let o = tether()
            .args(["study", "check", s(&spec), "--pilot", "0"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{err}");
        assert!(err.contains(want), "{want:?} in {err}");
    }
}

#[test]
fn a_resized_latin_hypercube_is_refused_saying_why() {
    let t = tempfile::tempdir().unwrap();
    let text = SOBOL_SPEC.replace(
        "design = \"sobol\"\nscramblings = K",
        "design = \"latin_hypercube\"",
    );
    let spec = write(t.path(), "lhs.toml", &text.replace("N", "8"));
    let out = t.path().join("out");
    let o = tether()
        .args(["study", "check", s(&spec), "--pilot", "0"])
        .output()
        .unwrap();
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(
        words.contains("not extendable") && words.contains("conservative"),
        "{words}"
    );
    let o = tether()
        .args(["study", "run", s(&spec), "--out", s(&out)])
        .output()
        .unwrap();
    assert!(o.status.success());
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("conservative") && said.contains("cannot be extended"),
        "run states it: {said}"
    );
    let spec = write(t.path(), "lhs.toml", &text.replace("N", "16"));
    let o = tether()
        .args([
            "study",
            "run",
            s(&spec),
            "--out",
            s(&out),
            "--resume",
            "--quiet",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("Latin hypercube of 8 replicates and this one has 16"),
        "{err}"
    );
    assert!(err.contains("moves every stratum"), "{err}");
}
