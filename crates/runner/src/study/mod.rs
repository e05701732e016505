//! Monte Carlo and sweep studies: a TOML spec → a Parquet dataset directory, deterministic
//! whatever the thread count, the shard split or the resume history.
//!
//! # Spec format
//!
//! ```toml
//! # What question the study answers (also in `description`).
//! [study]
//! name = "example"            # default: the file stem
//! description = "..."
//! seed = 1                    # study seed (u64)
//! design = "latin_hypercube"  # monte_carlo (mc, default) | latin_hypercube (lhs) | sobol
//! cases = 1000                # without [sweep]; with one: replicates = R per cell
//! cases_per_part = 256        # optional: rows per part file (default ceil(N/16) in 16..=1024)
//! wall_limit_s = 60           # optional per-case wall-clock limit (such cases are `failed`;
//!                             # this makes rows depend on machine speed)
//!
//! [base]
//! preset = "paper-thrust"     # or config = "params.toml" (relative to the spec); default paper-thrust
//! [base.set]                  # overrides of any parameter key (quoted dotted keys or nested tables)
//! "initial.length_m" = 10e3
//!
//! [sample]                    # a distribution for any parameter key
//! "initial.alpha_rad" = { dist = "normal", mean = -0.1, std = 0.02 }
//! "initial.beta_rad" = { dist = "truncated_normal", mean = 0.1, std = 0.03, lo = 0.0, hi = 0.3 }
//! "environment.density_scale" = { dist = "lognormal", mu = 0.0, sigma = 0.3 }
//! "tether.elastic_modulus_pa" = { dist = "uniform", lo = 4e10, hi = 6e10 }
//! "tether.modes" = { dist = "choice", values = [2, 3, 4], weights = [1, 2, 1] }
//! "thrusters.zeta" = 10.0     # fixed (same as { dist = "fixed", value = 10.0 }), recorded as a column
//!
//! [sweep]                     # grid axes (cartesian product; the last key in sorted order varies fastest)
//! "thrusters.inplane_threshold_rad" = [-0.25, -0.35, -0.45]
//! "thrusters.outofplane_threshold_rad" = { from = 0.25, to = 0.45, steps = 3 }
//!
//! [trajectories]              # retention of time histories (union of the rules; default none)
//! sample_interval_s = 60
//! first = 5                   # case ids 0..5
//! ids = [17, 42]
//! failed = true
//! slack = true
//! ```
//!
//! Case id = cell · R + replicate. The random numbers of replicate r come from streams keyed by
//! (seed, r, key) — see [`design`] — so replicate r draws the same dispersions in every sweep
//! cell (common random numbers), and adding a sampled key leaves the others' draws unchanged
//! (Monte Carlo, LHS; for Sobol' the dimension of a key is its rank among the sampled keys).
//! Values that violate a parameter's range are rejected when the spec is checked if they are
//! certain (fixed values, choices, bounds, means); tail draws of an unbounded distribution that
//! leave the range make `failed` rows with the range error (use `truncated_normal`).
//!
//! # Dataset
//!
//! See [`dataset`]. Input columns are named after their key with `.` → `__`
//! (`initial__alpha_rad`); the key's suffix is its SI unit (none: dimensionless).
//!
//! # Sharding
//!
//! `--shard I/N` (0 ≤ I < N) runs the parts p with p mod N = I. Without it,
//! `SLURM_ARRAY_TASK_ID`/`SLURM_ARRAY_TASK_COUNT` (relative to `SLURM_ARRAY_TASK_MIN`), or
//! `JOB_COMPLETION_INDEX` with `TETHER_SHARD_COUNT`, are used. Shards may share one output
//! directory (each writes `manifest-shard-I-of-N.json`), or write their own and be merged by
//! copying the `cases/` files together.

pub mod compare;
pub mod dataset;
pub mod design;
pub mod exec;
pub mod figures;
pub mod history;
pub mod html;
pub mod rerun;
pub mod spec;
pub mod summarize;
pub mod table;

use crate::InputError;
use clap::Args;
use spec::Study;
use std::path::PathBuf;

/// The embedded default study (`studies/nightly.toml`).
pub const NIGHTLY: &str = include_str!("../../../../studies/nightly.toml");

/// `tether study` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum StudyCmd {
    /// Run a study into a dataset directory (default: the embedded nightly study).
    Run(RunArgs),
    /// Validate a study spec and report its cases.
    Check {
        /// Study spec (TOML).
        spec: PathBuf,
    },
    /// Probabilities of every outcome (Wilson), means (Student t, optional BCa) and quantiles
    /// (exact order-statistic intervals) of the outputs, grouped by one or more keys.
    Summarize(summarize::SummarizeArgs),
    /// Compare two runs (provenance, bit identity, proportions, distributions): exit 0 no
    /// regression, 1 regression, 2 bad input.
    Compare(compare::CompareArgs),
    /// Write the HTML report with its PNG figures (DIR/report/index.html by default).
    Report(html::ReportArgs),
    /// Re-run one case of a dataset and show that its row is reproduced bit for bit.
    Rerun {
        /// Dataset directory.
        dir: PathBuf,
        /// Case id.
        #[arg(long = "case", value_name = "ID")]
        case: u64,
        /// Also write the case's time history (.parquet or .csv).
        #[arg(long, value_name = "FILE")]
        trajectory: Option<PathBuf>,
    },
}

/// `tether study run` arguments.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Study spec (TOML); default: the embedded nightly study.
    pub spec: Option<PathBuf>,
    /// Output directory; default `runs/NAME`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads; default all cores.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run shard I of N (0-based), e.g. `--shard 0/4`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Finish an interrupted run of the same spec.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// No progress and no summary.
    #[arg(long)]
    pub quiet: bool,
    /// Nightly layout: run into DIR/<UTC date>, compare with the previous run there, append a
    /// row to DIR/history.parquet and write the report (exit 1 on a regression).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "resume", "shard"])]
    pub history: Option<PathBuf>,
}

fn load(spec: Option<&std::path::Path>) -> anyhow::Result<Study> {
    match spec {
        Some(p) => Study::from_file(p),
        None => Study::from_text(NIGHTLY, "embedded studies/nightly.toml", None, "nightly"),
    }
}

/// Runs a study subcommand.
pub fn run(cmd: StudyCmd) -> anyhow::Result<()> {
    match cmd {
        StudyCmd::Run(a) => {
            let study = load(a.spec.as_deref())?;
            let threads = match a.threads {
                Some(0) => return Err(InputError("--threads 0: expected at least 1".into()).into()),
                Some(n) => n,
                None => std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1),
            };
            let shard = exec::Shard::resolve(a.shard.as_deref(), &|k| std::env::var(k).ok())?;
            let out = match &a.history {
                Some(h) => history::new_run_dir(h)?,
                None => a
                    .out
                    .clone()
                    .unwrap_or_else(|| PathBuf::from("runs").join(study.name())),
            };
            exec::run_study(
                &study,
                &exec::RunConfig {
                    out: out.clone(),
                    threads,
                    shard,
                    resume: a.resume,
                    force: a.force,
                    quiet: a.quiet,
                },
            )?;
            if let Some(h) = &a.history {
                if history::record(h, &out, a.quiet)? {
                    std::process::exit(1);
                }
            } else if shard.is_none() && !a.quiet {
                html::write_and_announce(&out)?;
            }
            Ok(())
        }
        StudyCmd::Check { spec } => {
            let s = Study::from_file(&spec)?;
            crate::outln!("{}: study `{}` is valid", spec.display(), s.name());
            if !s.description().is_empty() {
                crate::outln!(
                    "  question: {}",
                    s.description()
                        .split_whitespace()
                        .collect::<Vec<_>>()
                        .join(" ")
                );
            }
            crate::outln!("  design {}, seed {}", s.design().as_str(), s.seed());
            crate::outln!(
                "  cases: {} = {} cell(s) x {} replicate(s), in {} part(s) of {}",
                s.total(),
                s.cells(),
                s.replicates(),
                s.parts(),
                s.cases_per_part()
            );
            for (k, v) in s.axes() {
                crate::outln!(
                    "  sweep  {k}: {}",
                    v.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            for (k, d) in s.samples() {
                crate::outln!("  sample {k}: {d:?}");
            }
            crate::outln!(
                "  input columns: {}",
                s.inputs()
                    .iter()
                    .map(|c| c.column.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            crate::outln!("  spec sha256 {}", s.hash());
            Ok(())
        }
        StudyCmd::Summarize(a) => summarize::run(&a),
        StudyCmd::Compare(a) => {
            if compare::run(&a)? {
                std::process::exit(1);
            }
            Ok(())
        }
        StudyCmd::Report(a) => html::run(&a),
        StudyCmd::Rerun {
            dir,
            case,
            trajectory,
        } => rerun::run(&dir, case, trajectory.as_deref()),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn embedded_nightly_is_valid() {
        let s = super::load(None).unwrap();
        assert_eq!(s.name(), "nightly");
        assert!(s.total() >= 1000);
    }
}
