//! Criterion benches of the study runner (issue 5):
//!
//! * `study/batch64`: cases 0..64 of `benches/studies/bench-1k.toml` through the study
//!   runner's own `run_case` (sampling, parameter build, retrieval, row), one after the other;
//! * `study/parquet_100k`: the Parquet writer (`cases_batch` + `parquet_bytes`, the same
//!   calls a study makes per part) on 100 000 rows (64 real rows repeated with new ids).
//!
//! CI smoke run: `cargo bench -p tether-runner --bench study -- --test`
// criterion_group! generates an undocumented pub fn.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;
use tether_runner::study::dataset::{cases_batch, parquet_bytes, provenance, CaseRow};
use tether_runner::study::exec::run_case;
use tether_runner::study::spec::Study;

const SPEC: &str = include_str!("studies/bench-1k.toml");

fn study() -> Study {
    Study::from_text(SPEC, "benches/studies/bench-1k.toml", None, "bench-1k").expect("spec")
}

fn bench_study(c: &mut Criterion) {
    let s = study();
    let mut g = c.benchmark_group("study");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("batch64", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for id in 0..64 {
                let r = run_case(&s, id, false);
                sum += r.row.summary.map_or(0.0, |x| x.end_time_s);
            }
            black_box(sum)
        })
    });
    let seed: Vec<CaseRow> = (0..64).map(|id| run_case(&s, id, false).row).collect();
    let rows: Vec<CaseRow> = (0..100_000u64)
        .map(|id| {
            let mut r = seed[(id % 64) as usize].clone();
            r.case_id = id;
            r.replicate = id;
            r
        })
        .collect();
    let meta = provenance(&s, 0);
    let rows: Vec<&_> = rows.iter().collect();
    g.bench_function("parquet_100k", |b| {
        b.iter(|| {
            let batch = cases_batch(&s, &rows).expect("batch");
            black_box(parquet_bytes(&batch, &meta).expect("parquet").len())
        })
    });
    g.finish();
}

criterion_group!(benches, bench_study);
criterion_main!(benches);
