//! The fuzzer's short mode, run by the test suite: a fixed-seed campaign per target, and every
//! input in `crates/fuzz/corpus/` (past findings, kept as regression tests) replayed. The long
//! mode is the `tether-fuzz` binary (README, "Tests").

use tether_fuzz::{campaign, quiet_panics, run_one, Target, Verdict};

/// Executions per target in CI: enough to reach every mutation kind many times, a few
/// seconds per target.
const SHORT: u64 = 4_000;

fn short_campaign(target: Target) {
    quiet_panics();
    let r = campaign(target, 20261215, SHORT, 5);
    let shown: Vec<String> = r
        .findings
        .iter()
        .map(|f| {
            format!(
                "execution {}: {}\n--- input ---\n{}",
                f.execution,
                f.what,
                String::from_utf8_lossy(&f.input)
            )
        })
        .collect();
    assert!(shown.is_empty(), "{}", shown.join("\n\n"));
    assert_eq!(r.executions, SHORT);
    // A fuzzer that only produces rejected inputs tests nothing past the parser.
    assert!(
        r.accepted * 20 >= SHORT || target == Target::Parquet,
        "{}: only {} of {SHORT} inputs accepted",
        target.name(),
        r.accepted
    );
}

#[test]
fn specs() {
    short_campaign(Target::Spec);
}

#[test]
fn parameter_files() {
    short_campaign(Target::Params);
}

#[test]
fn part_files() {
    short_campaign(Target::Parquet);
}

#[test]
fn corpus_of_past_findings_stays_fixed() {
    quiet_panics();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let mut replayed = 0;
    for target in Target::ALL {
        let Ok(dir) = std::fs::read_dir(root.join(target.name())) else {
            continue;
        };
        for entry in dir.flatten() {
            let input = std::fs::read(entry.path()).expect("corpus file readable");
            if let Verdict::Broken(what) = run_one(target, &input, true) {
                panic!("{}: {what}", entry.path().display());
            }
            replayed += 1;
        }
    }
    eprintln!("replayed {replayed} corpus inputs");
}
