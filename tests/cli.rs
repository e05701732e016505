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
