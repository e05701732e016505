//! The sample-size tables of docs/statistics.md, printed as Markdown (the docs embed them as
//! generated blocks that `tether docs --check` re-runs): `--zero-event` gives the replicates
//! with no event that prove P(event) < c by each one-sided bound; `--quantile` the smallest
//! sample whose order statistics bracket quantile p at each confidence.
//!
//! `cargo run --release -p tether-stats --example sample_size_tables -- --zero-event|--quantile`

use tether_stats::proportions::{zero_event_n, BoundMethod};
use tether_stats::quantiles::quantile_interval_min_n;

fn zero_event_table() {
    println!("| P(event) < c | Wilson 95 % | Wilson 97.5 % | Clopper–Pearson 95 % | Clopper–Pearson 97.5 % |");
    println!("|---|---|---|---|---|");
    for c in [0.001, 0.01, 0.05, 0.10, 0.215] {
        let cell = |conf, m| zero_event_n(c, conf, m).expect("c and the confidence are valid");
        println!(
            "| {c} | {} | {} | {} | {} |",
            cell(0.95, BoundMethod::Wilson),
            cell(0.975, BoundMethod::Wilson),
            cell(0.95, BoundMethod::ClopperPearson),
            cell(0.975, BoundMethod::ClopperPearson)
        );
    }
}

fn quantile_table() {
    println!("| quantile p | 90 % | 95 % | 99 % |");
    println!("|---|---|---|---|");
    for p in [0.01, 0.05, 0.10, 0.25, 0.5, 0.75, 0.90, 0.95, 0.99] {
        let cell = |conf| quantile_interval_min_n(p, conf).expect("p and the confidence are valid");
        println!("| {p} | {} | {} | {} |", cell(0.90), cell(0.95), cell(0.99));
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("--zero-event") => zero_event_table(),
        Some("--quantile") => quantile_table(),
        other => {
            eprintln!("{other:?}: expected --zero-event or --quantile");
            std::process::exit(2);
        }
    }
}
