//! End-to-end tests of the `tether` binary, run from the outside with assert_cmd: one harness,
//! one module per command family (in `tests/cli/`).

#[path = "cli/cluster.rs"]
mod cluster;
#[path = "cli/designs.rs"]
mod designs;
#[path = "cli/hardening.rs"]
mod hardening;
#[path = "cli/nightly.rs"]
mod nightly;
#[path = "cli/simulate.rs"]
mod simulate;
#[path = "cli/stopping.rs"]
mod stopping;
#[path = "cli/study.rs"]
mod study;
#[path = "cli/tuning.rs"]
mod tuning;

// The harness every module shares: the binary, paths as arguments, spec files, runs.

use std::path::{Path, PathBuf};

/// The `tether` binary as an assert_cmd command.
pub(crate) fn tether() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("tether").expect("tether binary")
}

/// Path of the `tether` binary (for `std::process::Command`, e.g. to spawn and kill).
pub(crate) fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("tether")
}

/// The repository root.
pub(crate) fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A path as a command-line argument.
pub(crate) fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes `text` to `dir/name` and returns the path.
pub(crate) fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `tether ARGS`.
pub(crate) fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(bin())
        .args(args)
        .output()
        .unwrap()
}

/// Runs `tether ARGS`, which must succeed; its standard output.
pub(crate) fn run_ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "tether {args:?}: {}{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Runs `tether ARGS`, which must be refused with exit code 2 and a message containing
/// `needle`; its standard error.
pub(crate) fn run_refused(args: &[&str], needle: &str) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "tether {args:?}: {err}");
    assert!(
        err.contains(needle),
        "tether {args:?}: expected {needle:?} in: {err}"
    );
    err
}
