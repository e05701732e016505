//! Monte Carlo and sweep studies: a TOML spec → a Parquet dataset directory, deterministic
//! whatever the thread count, the shard split or the resume history.
//!
//! # Spec format
//!
//! ```toml
//! # What question the study answers (also in `description`).
//! [study]
//! name = "example"            # default: the file stem; a plain file name (no `/`, no leading `.`)
//! description = "..."
//! seed = 1                    # study seed (u64)
//! design = "latin_hypercube"  # monte_carlo (mc, default) | latin_hypercube (lhs) | sobol
//! cases = 1000                # without [sweep]; with one: replicates = R per cell
//! cases_per_part = 256        # optional: rows per part file (default ceil(N/16) in 16..=256)
//! wall_limit_s = 60           # per-case wall-clock limit, default 600 s (such cases end as
//!                             # `timeout`; only a case that hits it depends on machine speed)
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
//! [sweep]                     # grid axes (cartesian product; the last key in sorted order varies fastest;
//!                             # at most 10000 values per axis, 2^40 cases in all)
//! "thrusters.inplane_threshold_rad" = [-0.25, -0.35, -0.45]
//! "thrusters.outofplane_threshold_rad" = { from = 0.25, to = 0.45, steps = 3 }
//!
//! [trajectories]              # retention of time histories (union of the rules; default none)
//! sample_interval_s = 60      # at most 1e6 samples over events.time_limit_s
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
//! leave the range make `failed` rows with the range error (use `truncated_normal`); `check`
//! warns when more than half of a distribution's probability lies outside the range, and when a
//! Sobol' count is not a power of two. A key may be given once, however spelled (`"a.b" = ...`
//! and `[sample.a] b = ...` are the same key).
//!
//! # Dataset
//!
//! See [`dataset`]. Input columns are named after their key with `.` → `__`
//! (`initial__alpha_rad`); the key's suffix is its SI unit (none: dimensionless).
//!
//! # Many workers, one directory
//!
//! Any number of `tether study run SPEC --out DIR` processes, on one machine or many sharing a
//! file system, started at any moment, cooperate: each claims the next unfinished part with a
//! lease file (see [`lease`]), journals finished rows of the part it works on (see [`journal`]),
//! and publishes the part when complete. `--shard I/N` restricts a run to the parts p with
//! p mod N = I (a static split; not needed for correctness). The dataset checks itself (see
//! [`integrity`]): `tether study status DIR` says whether it is complete, and every reader
//! refuses a dataset with foreign, duplicate or corrupt files. `tether study merge OUT DIR...`
//! combines datasets of one study written to separate directories. See `docs/cluster.md`.

pub mod claim;
pub mod compare;
pub mod dataset;
pub mod design;
pub mod envelope;
pub mod exec;
pub mod expr;
pub mod figures;
pub mod frame;
pub mod history;
pub mod html;
pub mod init;
pub mod integrity;
pub mod intervals;
pub mod journal;
pub mod layout;
pub mod lease;
pub mod manifest;
pub mod merge;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod provenance;
pub mod rank;
pub mod rerun;
pub mod saltelli;
pub mod sensitivity;
pub mod spec;
pub mod status;
pub mod stop;
pub mod summarize;
pub mod writer;

use crate::{InputError, Regression};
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
    /// Validate a study spec and say in plain words what it will run and what precision and
    /// run time its case count gives (from a short calibration run).
    Check {
        /// Study spec (TOML).
        spec: PathBuf,
        /// Cases of the calibration run (spread over the design; 0: none).
        #[arg(long, value_name = "N", default_value_t = 8)]
        pilot: u64,
    },
    /// Probabilities of every outcome (Wilson), means (Student t, optional BCa) and quantiles
    /// (exact order-statistic intervals) of the outputs, grouped by one or more keys.
    Summarize(summarize::SummarizeArgs),
    /// Compare two runs (provenance, bit identity, proportions, distributions): exit 0 no
    /// regression, 1 regression, 2 bad input.
    Compare(compare::CompareArgs),
    /// Write the HTML report with its PNG figures (DIR/report/index.html by default).
    Report(html::ReportArgs),
    /// Is the dataset complete? Verifies every part; exit 0 complete, 3 incomplete, 2 inconsistent.
    Status {
        /// Dataset directory.
        dir: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Combine datasets of one study written to separate directories into OUT.
    Merge {
        /// Output dataset directory (created, or an existing dataset of the same study).
        out: PathBuf,
        /// Input dataset directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// Rank sweep cells by an objective under probabilistic constraints, with paired
    /// differences against a baseline cell.
    Rank(rank::RankArgs),
    /// Probability of an event in bins of one or two inputs (failure map), with Wilson
    /// intervals and conditional means.
    Envelope(envelope::EnvelopeArgs),
    /// Rank correlations and PRCCs of each output with each sampled or swept input.
    Sensitivity(sensitivity::SensitivityArgs),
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
        /// Accept an incomplete dataset (the case's part must be on disk).
        #[arg(long)]
        allow_incomplete: bool,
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
    /// Worker threads; default SLURM_CPUS_PER_TASK, else the CPUs this process may use
    /// (affinity, cgroup quota); more than those are clamped.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run only the parts p with p mod N = I (a static split), e.g. `--shard 0/4`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Verify every finished part's checksum before joining (a plain run checks sizes).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Remove what an earlier study wrote into the output directory first (never other files;
    /// refused while another worker is live).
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
        StudyCmd::Run(a) => run_cmd(&a),
        StudyCmd::Check { spec, pilot } => {
            let s = Study::from_file(&spec)?;
            for w in s.warnings() {
                eprintln!("warning: {w}");
            }
            crate::out!("{}", plan::report(&s, &spec.display().to_string(), pilot)?);
            Ok(())
        }
        StudyCmd::Summarize(a) => summarize::run(&a),
        StudyCmd::Rank(a) => rank::run(&a),
        StudyCmd::Envelope(a) => envelope::run(&a),
        StudyCmd::Sensitivity(a) => sensitivity::run(&a),
        StudyCmd::Compare(a) => {
            if compare::run(&a)? {
                return Err(Regression(
                    "the candidate regressed against the baseline (see the table)".into(),
                )
                .into());
            }
            Ok(())
        }
        StudyCmd::Report(a) => html::run(&a),
        StudyCmd::Rerun {
            dir,
            case,
            trajectory,
            allow_incomplete,
        } => {
            let d = integrity::open_verified(&dir, allow_incomplete)?;
            frame::warn_incomplete(&d);
            rerun::run(&dir, case, trajectory.as_deref())
        }
        StudyCmd::Status { dir, json } => status::run(&dir, json),
        StudyCmd::Merge { out, dirs } => merge::run(&out, &dirs),
    }
}

/// `tether study run`: runs the study into its directory, then records it in the history
/// (a regression is an error) or writes the report.
fn run_cmd(a: &RunArgs) -> anyhow::Result<()> {
    let study = load(a.spec.as_deref())?;
    if !a.quiet {
        for w in study.warnings() {
            eprintln!("warning: {w}");
        }
    }
    let threads = threads(a.threads, &|k| std::env::var(k).ok())?;
    let shard = match a.shard.as_deref() {
        Some(s) => Some(exec::Shard::parse(s, "--shard")?),
        None => None,
    };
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
            return Err(Regression(format!(
                "{}: tonight's run regressed against the previous one (see its compare.json)",
                out.display()
            ))
            .into());
        }
    } else if shard.is_none() && !a.quiet {
        html::write_and_announce(&out)?;
    }
    Ok(())
}

/// The CPUs this process may use: `std::thread::available_parallelism` honours the CPU
/// affinity mask (Slurm's task binding, `taskset`) and cgroup quotas (containers).
fn machine_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Worker threads: `--threads` (clamped to the machine), else `SLURM_CPUS_PER_TASK`, else
/// the machine's count.
pub fn threads(arg: Option<usize>, env: &dyn Fn(&str) -> Option<String>) -> anyhow::Result<usize> {
    let machine = machine_threads();
    match arg {
        Some(0) => Err(InputError("--threads 0: expected at least 1".into()).into()),
        Some(n) if n > machine => {
            eprintln!(
                "--threads {n}: this process may use {machine} CPU(s) (affinity, cgroup quota); using {machine}"
            );
            Ok(machine)
        }
        Some(n) => Ok(n),
        None => match env("SLURM_CPUS_PER_TASK") {
            Some(v) => match v.trim().parse::<usize>() {
                Ok(n) if n > 0 => Ok(n.min(machine)),
                _ => Err(InputError(format!(
                    "environment SLURM_CPUS_PER_TASK={v:?}: expected a positive integer"
                ))
                .into()),
            },
            None => Ok(machine),
        },
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn threads_follow_slurm_and_stay_within_the_machine() {
        let machine = super::machine_threads();
        let none = |_: &str| None;
        let slurm = |k: &str| (k == "SLURM_CPUS_PER_TASK").then(|| "1".to_string());
        assert_eq!(super::threads(None, &none).unwrap(), machine);
        assert_eq!(super::threads(None, &slurm).unwrap(), 1);
        assert_eq!(super::threads(Some(1), &slurm).unwrap(), 1);
        assert_eq!(super::threads(Some(usize::MAX), &none).unwrap(), machine);
        assert!(super::threads(Some(0), &none).is_err());
        let bad = |_: &str| Some("two".to_string());
        assert!(super::threads(None, &bad).is_err());
    }

    #[test]
    fn embedded_nightly_is_valid() {
        let s = super::load(None).unwrap();
        assert_eq!(s.name(), "nightly");
        assert!(s.total() >= 1000);
    }
}
