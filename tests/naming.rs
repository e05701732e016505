//! The unit-suffix convention of ARCHITECTURE.md ("Units and names"), checked on every name a
//! user sees: each parameter key's suffix is derived from its unit in the parameter table, and no key,
//! output column or trajectory column ends in a contraction that reads as an SI prefix.

use tether_core::params::PARAMS;
use tether_core::{simulate, Params, RunOptions};
use tether_runner::study::dataset::OUTPUT_COLUMNS;

/// Contractions the convention forbids (they read as ns, ps, or are opaque).
const FORBIDDEN: &[&str] = &[
    "ns", "ps", "mps", "radps", "pas", "kgpm", "kgm2", "m3ps2", "nps",
];

/// The suffix a unit string implies: factors joined by `_`, `/` spelled `per`, `^k` as `k`;
/// `1/s` is `per_s`. None for dimensionless (`-`) and unitless (`""`) keys.
fn suffix_of(unit: &str) -> Option<String> {
    if unit.is_empty() || unit == "-" {
        return None;
    }
    let factors = |side: &str| -> Vec<String> {
        side.split(['*', ' ', '·'])
            .filter(|f| !f.is_empty() && *f != "1")
            .map(|f| f.replace('^', "").to_lowercase())
            .collect()
    };
    let (num, den) = unit.split_once('/').unwrap_or((unit, ""));
    let mut parts = factors(num);
    let den = factors(den);
    if !den.is_empty() {
        parts.push("per".into());
        parts.extend(den);
    }
    Some(parts.join("_"))
}

fn last_token(name: &str) -> &str {
    name.rsplit(['_', '.']).next().unwrap_or(name)
}

#[test]
fn suffix_rule_reads_units_as_written() {
    assert_eq!(suffix_of("m^3/s^2").as_deref(), Some("m3_per_s2"));
    assert_eq!(suffix_of("1/s").as_deref(), Some("per_s"));
    assert_eq!(suffix_of("Pa*s").as_deref(), Some("pa_s"));
    assert_eq!(suffix_of("kg*m^2").as_deref(), Some("kg_m2"));
    assert_eq!(suffix_of("-"), None);
}

#[test]
fn every_parameter_key_ends_in_the_suffix_of_its_unit() {
    for d in PARAMS {
        match suffix_of(d.unit) {
            Some(sfx) => assert!(
                d.key.ends_with(&format!("_{sfx}")),
                "`{}` has unit {:?} and so should end in `_{sfx}`",
                d.key,
                d.unit
            ),
            None => assert!(
                !FORBIDDEN.contains(&last_token(d.key)),
                "`{}` ends in a forbidden contraction",
                d.key
            ),
        }
    }
}

#[test]
fn no_output_or_trajectory_column_uses_a_contraction() {
    let mut p = Params::paper_fast();
    p.events.time_limit_s = 60.0;
    let opts = RunOptions {
        sample_interval_s: Some(30.0),
        ..RunOptions::default()
    };
    let (_, traj) = simulate(&p, &opts).expect("paper-fast validates");
    let traj = traj.expect("a trajectory was asked for");
    let names = OUTPUT_COLUMNS
        .iter()
        .map(|c| c.name.to_string())
        .chain(traj.names.iter().cloned());
    let mut checked = 0;
    for n in names {
        assert!(
            !FORBIDDEN.contains(&last_token(&n)),
            "column `{n}` ends in a contraction that reads as an SI prefix"
        );
        checked += 1;
    }
    assert!(checked > 30, "only {checked} names checked");
}
