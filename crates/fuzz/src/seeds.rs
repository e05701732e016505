//! The seed corpus each target's mutations start from: the shipped study specs (embedded at
//! build time, so the fuzzer needs no working directory), every preset's parameter file as
//! `tether config` prints it plus a partial one, and one real part file made in-process from a
//! tiny study.

use crate::Target;
use tether_runner::study::dataset::{cases_batch, parquet_bytes, provenance, CaseRow};
use tether_runner::study::spec::Study;

/// The shipped specs, by file name.
pub const SHIPPED_SPECS: &[(&str, &str)] = &[
    (
        "nightly.toml",
        include_str!("../../../studies/nightly.toml"),
    ),
    (
        "threshold-sweep.toml",
        include_str!("../../../studies/threshold-sweep.toml"),
    ),
    (
        "robustness.toml",
        include_str!("../../../studies/robustness.toml"),
    ),
    ("paper.toml", include_str!("../../../studies/paper.toml")),
    (
        "bench-1k.toml",
        include_str!("../../../benches/studies/bench-1k.toml"),
    ),
];

/// A small spec that exercises a sweep, a sample and retention together; also the study
/// behind the Parquet seed.
pub const TINY_SPEC: &str = r#"
[study]
name = "fuzz-tiny"
description = "tiny"
seed = 11
cases_per_part = 4
replicates = 2

[base]
preset = "paper-fast"
[base.set]
"events.time_limit_s" = 200.0

[sweep]
"thrusters.zeta" = [5.0, 10.0]

[sample.initial]
alpha_rad = { dist = "uniform", lo = -0.2, hi = 0.0 }

[trajectories]
first = 1
"#;

/// Seed inputs of a target.
pub fn corpus(target: Target) -> Vec<Vec<u8>> {
    match target {
        Target::Spec => SHIPPED_SPECS
            .iter()
            .map(|(_, s)| *s)
            .chain([TINY_SPEC])
            .map(|s| s.as_bytes().to_vec())
            .collect(),
        Target::Params => param_files(),
        Target::Parquet => vec![tiny_part()],
    }
}

fn param_files() -> Vec<Vec<u8>> {
    let mut out: Vec<Vec<u8>> = tether_core::PRESETS
        .iter()
        .map(|p| tether_runner::config::to_commented_toml(&(p.build)(), p.name).into_bytes())
        .collect();
    out.push(
        b"preset = \"paper-fast\"\n[tether]\nmodes = 3\n[initial]\nalpha_rad = 0.2\n".to_vec(),
    );
    out
}

/// The bytes of part 0 of [`TINY_SPEC`], run in-process (4 short cases).
pub fn tiny_part() -> Vec<u8> {
    let study = Study::from_text(TINY_SPEC, "fuzz seed", None, "fuzz-tiny")
        .expect("the fuzz seed spec is valid");
    let rows: Vec<CaseRow> = study
        .part_range(0)
        .map(|id| {
            let c = study.case(id);
            let summary = c.params.as_ref().ok().and_then(|p| {
                tether_core::simulate(p, &tether_core::RunOptions::default())
                    .ok()
                    .map(|(s, _)| s)
            });
            CaseRow {
                case_id: id,
                cell: c.cell,
                replicate: c.replicate,
                values: c.values,
                error: summary.as_ref().and_then(|s| s.error.clone()),
                summary,
            }
        })
        .collect();
    let batch =
        cases_batch(&study, &rows.iter().collect::<Vec<_>>()).expect("the seed rows form a batch");
    parquet_bytes(&batch, &provenance(&study, 0)).expect("the seed batch encodes")
}
