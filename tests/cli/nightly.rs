//! The nightly statistics from the outside: `study compare` (exit 0 across seeds, exit 1 naming
//! the impulse shift when the side-thrust limit drops from 5 N to 4 N, bit-identical rows for
//! the same spec and seed, the differing case and column when a row changes, exit 2 on bad
//! input), `study summarize` as a tool (several keys, bins, formats, provenance), `study
//! report` (the page and its PNGs with their sizes; the README thumbnail regenerated bit for
//! bit), and `study run --history` (dated runs, comparison, history rows).
//!
//! The baseline is `results/report/demo.toml` (240 fast cases), run once per test process.

use crate::{repo, s, tether};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tether_runner::study::dataset::{list_parts, read_file};

/// Runs tether; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let o = tether().args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

fn demo_spec() -> String {
    std::fs::read_to_string(repo().join("results/report/demo.toml")).unwrap()
}

/// Runs a spec text into `out`.
fn run_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(&spec, text).unwrap();
    let out = dir.join(name);
    let (code, _, err) = run(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&out),
        "--force",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    out
}

/// The demo study, run once per test process.
fn baseline() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("nightly-tests");
        std::fs::create_dir_all(&dir).unwrap();
        run_spec(&dir, "baseline", &demo_spec())
    })
}

#[test]
fn compare_across_seeds_passes() {
    let t = tempfile::tempdir().unwrap();
    let other = run_spec(
        t.path(),
        "seed2",
        &demo_spec().replace("seed = 1", "seed = 2"),
    );
    let (code, out, err) = run(&["study", "compare", s(baseline()), s(&other), "--json"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["same_spec_and_seed"], false);
    assert!(v["rows"].is_null());
    assert_eq!(v["regressions"].as_array().unwrap().len(), 0);
    let imp = v["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["output"] == "total_impulse_n_s")
        .unwrap();
    assert_eq!(imp["mean_shift"]["method"], "welch_t");
    assert_eq!(imp["quantiles"][0]["method"], "order_statistic_product");
    assert!(imp["ks"]["p_value"].as_f64().unwrap() > 0.01);
    let seed = v["provenance_diff"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["field"] == "seed")
        .unwrap();
    assert_eq!(
        (seed["baseline"].as_str(), seed["candidate"].as_str()),
        (Some("1"), Some("2"))
    );
}

#[test]
fn compare_catches_a_lower_side_thrust_limit() {
    let t = tempfile::tempdir().unwrap();
    let text = demo_spec().replace(
        "\"initial.length_m\" = 30000.0",
        "\"initial.length_m\" = 30000.0\n\"thrusters.side_limit_n\" = 4.0",
    );
    let four = run_spec(t.path(), "side4", &text);
    let (code, out, err) = run(&["study", "compare", s(baseline()), s(&four)]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(out.contains("verdict: REGRESSION"), "{out}");
    assert!(out.contains("total_impulse_n_s: mean shifted -"), "{out}");
    // A wide enough tolerance and no distribution gate let it pass.
    let tol = t.path().join("loose.toml");
    std::fs::write(&tol, "distribution_alpha = 0.0\n[mean]\ndefault = 0.5\n").unwrap();
    let (code, out, _) = run(&[
        "study",
        "compare",
        s(baseline()),
        s(&four),
        "--tolerances",
        s(&tol),
    ]);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn compare_same_spec_and_seed_is_bit_identical_and_names_a_moved_row() {
    let t = tempfile::tempdir().unwrap();
    let again = t.path().join("again");
    let spec = t.path().join("demo.toml");
    std::fs::write(&spec, demo_spec()).unwrap();
    let (code, _, err) = run(&[
        "study",
        "run",
        s(&spec),
        "--out",
        s(&again),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, _) = run(&["study", "compare", s(baseline()), s(&again)]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("bit-identical (240 cases)"), "{out}");
    // Move one value of case 3 by one ulp, keeping the part's provenance metadata.
    let (_, part) = list_parts(&again.join("cases")).unwrap().remove(0);
    nudge(&part, "total_impulse_n_s", 3);
    let (code, out, _) = run(&["study", "compare", s(baseline()), s(&again), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["rows"]["bit_identical"], false);
    assert_eq!(v["rows"]["differing_cases"], serde_json::json!([3]));
    assert_eq!(
        v["rows"]["differing_columns"],
        serde_json::json!(["total_impulse_n_s"])
    );
    assert_eq!(code, 0, "a one-ulp change is no statistical regression");
}

/// Rewrites a part file with row `row` of `column` moved to the next float.
fn nudge(path: &Path, column: &str, row: usize) {
    use arrow_array::{Array, Float64Array, RecordBatch};
    use parquet::file::reader::FileReader;
    let reader =
        parquet::file::reader::SerializedFileReader::new(std::fs::File::open(path).unwrap())
            .unwrap();
    let kv: Vec<(String, String)> = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .filter(|e| e.key != "ARROW:schema")
        .map(|e| (e.key.clone(), e.value.clone().unwrap_or_default()))
        .collect();
    let b = read_file(path, None).unwrap().remove(0);
    let i = b.schema().index_of(column).unwrap();
    let old = b.column(i).as_any().downcast_ref::<Float64Array>().unwrap();
    let new: Float64Array = (0..old.len())
        .map(|r| {
            (!old.is_null(r)).then(|| {
                if r == row {
                    f64::from_bits(old.value(r).to_bits() + 1)
                } else {
                    old.value(r)
                }
            })
        })
        .collect();
    let mut cols = b.columns().to_vec();
    cols[i] = std::sync::Arc::new(new);
    let nb = RecordBatch::try_new(b.schema(), cols).unwrap();
    let bytes = tether_runner::study::dataset::parquet_bytes(&nb, &kv).unwrap();
    std::fs::write(path, &bytes).unwrap();
    // Re-record the part's checksum, as a run of another engine build would have: the dataset
    // stays consistent, so the comparison (not the integrity check) must find the change.
    let record = path
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .join("parts")
        .join(path.file_name().unwrap())
        .with_extension("json");
    let mut r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    r["cases_sha256"] = tether_runner::study::layout::sha256(&bytes).into();
    r["cases_bytes"] = (bytes.len() as u64).into();
    std::fs::write(&record, serde_json::to_string_pretty(&r).unwrap()).unwrap();
}

#[test]
fn compare_refuses_bad_input_with_exit_2() {
    let t = tempfile::tempdir().unwrap();
    let (code, _, err) = run(&["study", "compare", s(t.path()), s(baseline())]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a study dataset"), "{err}");
    let tol = t.path().join("tol.toml");
    std::fs::write(&tol, "[mean]\ntotal_impulse_n_s = \"two\"\n").unwrap();
    let (code, _, err) = run(&[
        "study",
        "compare",
        s(baseline()),
        s(baseline()),
        "--tolerances",
        s(&tol),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("tol.toml"), "{err}");
    let (code, _, err) = run(&[
        "study",
        "compare",
        s(baseline()),
        s(baseline()),
        "--max-mean-shift",
        "-1",
    ]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn summarize_groups_bins_and_formats() {
    let base = baseline();
    let (code, out, err) = run(&[
        "study",
        "summarize",
        s(base),
        "--by",
        "initial.alpha_rad,environment.density_scale",
        "--bins",
        "initial.alpha_rad=2",
        "--bins",
        "environment.density_scale=0,1,10",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["provenance"]["seed"], "1");
    assert_eq!(v["provenance"]["spec_sha256"].as_str().unwrap().len(), 64);
    let groups = v["groups"].as_array().unwrap();
    // 2 alpha bins x 2 density bins (lognormal(0, 0.4) draws lie in (0, 10)).
    assert_eq!(groups.len(), 4, "{out}");
    assert_eq!(
        groups
            .iter()
            .map(|g| g["cases"].as_u64().unwrap())
            .sum::<u64>(),
        240
    );
    let g = &groups[0];
    assert!(g["group"]["environment__density_scale"]
        .as_str()
        .unwrap()
        .starts_with("[0, 1)"));
    assert_eq!(
        g["not_completed"]["population"],
        "all cases of the group (failed counted as an outcome)"
    );
    let rt = &g["outputs"]["retrieval_time_s"];
    assert_eq!(rt["mean"]["method"], "student_t");
    assert_eq!(rt["quantiles"][1]["method"], "order_statistic_exact");
    let (_, csv, _) = run(&["study", "summarize", s(base), "--format", "csv", "--bca"]);
    assert!(
        csv.starts_with("group,quantity,estimate,lower95,upper95,n,method,population\n"),
        "{csv}"
    );
    assert!(csv.contains("bca_bootstrap"), "{csv}");
    let (_, md, _) = run(&["study", "summarize", s(base), "--format", "markdown"]);
    assert!(md.contains("| all | P(completed) |"), "{md}");
    let (code, _, err) = run(&["study", "summarize", s(base), "--bins", "x=0"]);
    assert_eq!(code, 2, "{err}");
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn report_writes_the_page_and_its_figures() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("report");
    let thumb = t.path().join("thumbnail.png");
    let (code, stdout, err) = run(&[
        "study",
        "report",
        s(baseline()),
        "--out",
        s(&out),
        "--thumbnail",
        s(&thumb),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.trim(), out.join("index.html").display().to_string());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page must need no network"
    );
    let imgs: Vec<&str> = html
        .split("<img src=\"")
        .skip(1)
        .map(|r| r.split('"').next().unwrap())
        .collect();
    assert!(imgs.len() >= 5, "{imgs:?}");
    for f in imgs {
        let tag = html
            .split(&format!("<img src=\"{f}\" width=\""))
            .nth(1)
            .unwrap();
        let w: u32 = tag.split('"').next().unwrap().parse().unwrap();
        let h: u32 = tag
            .split("height=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(png_size(&out.join(f)), (w, h), "{f}");
    }
    for needle in [
        "Provenance",
        "wilson",
        "student_t",
        "order_statistic_exact",
        "Spearman",
        "spec sha256",
    ] {
        assert!(html.contains(needle), "{needle}");
    }
    // The README thumbnail is this command's output for the demo study, bit for bit
    // (regenerate with the commands at the top of results/report/demo.toml).
    assert_eq!(png_size(&thumb), (640, 280));
    let committed = std::fs::read(repo().join("results/report/thumbnail.png")).unwrap();
    assert!(
        committed == std::fs::read(&thumb).unwrap(),
        "results/report/thumbnail.png is stale"
    );
}

#[test]
fn history_runs_compare_and_append() {
    let t = tempfile::tempdir().unwrap();
    let spec = t.path().join("small.toml");
    std::fs::write(&spec, demo_spec().replace("cases = 240", "cases = 40")).unwrap();
    let hist = t.path().join("nightly");
    for _ in 0..2 {
        let (code, out, err) = run(&["study", "run", s(&spec), "--history", s(&hist)]);
        assert_eq!(code, 0, "{out}\n{err}");
        assert!(out.contains("report: "), "{out}");
    }
    let mut runs: Vec<PathBuf> = std::fs::read_dir(&hist)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    runs.sort();
    assert_eq!(runs.len(), 2, "{runs:?}");
    let first = runs[0].file_name().unwrap().to_string_lossy().to_string();
    assert_eq!(first.len(), 10, "a dated directory: {first}");
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(runs[1].join("compare.json")).unwrap())
            .unwrap();
    assert_eq!(c["rows"]["bit_identical"], true);
    assert!(runs[1].join("report/versus.png").is_file());
    let rows = read_file(&hist.join("history.parquet"), None).unwrap();
    assert_eq!(rows.iter().map(|b| b.num_rows()).sum::<usize>(), 2);
    let b = &rows[rows.len() - 1];
    let verdict = b
        .column(b.schema().index_of("verdict").unwrap())
        .as_any()
        .downcast_ref::<arrow_array::StringArray>()
        .unwrap();
    assert_eq!(
        verdict.value(arrow_array::Array::len(verdict) - 1),
        "bit-identical"
    );
    assert!(b.schema().index_of("p_not_completed_upper95").is_ok());
    assert!(b
        .schema()
        .index_of("total_impulse_n_s_mean_lower95")
        .is_ok());
}
