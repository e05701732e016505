//! `tether-fuzz`: structure-aware fuzzing of everything a user hands to `tether`, on the stable
//! toolchain (no cargo-fuzz, no nightly). Three targets:
//!
//! - [`Target::Spec`]: study specs through `study check` validation ([`Study::from_text`]); an
//!   accepted spec must also round-trip (its `study.toml` re-validates to the same hash), have
//!   unique column names, and build the inputs of its first, middle and last case; one in
//!   [`RUN_EVERY`] accepted specs also runs its case 0 under a wall-clock budget.
//! - [`Target::Params`]: parameter files through `tether config`/`simulate` validation; an
//!   accepted file must round-trip through the commented TOML that `tether config` prints, and
//!   one in [`RUN_EVERY`] is simulated under a wall-clock budget.
//! - [`Target::Parquet`]: part files with flipped, cut or spliced bytes through the Parquet
//!   reader the runner uses.
//!
//! Inputs are made by [`mutate`] from a seed corpus ([`seeds`]): the shipped study specs, every
//! preset's parameter file and a real part file. A run is deterministic for a given seed, so a
//! finding is reproduced by its seed and execution number, and every finding is also saved as a
//! file under `corpus/` that the regression test replays.

pub mod mutate;
pub mod rng;
pub mod seeds;
pub mod targets;

pub use targets::{run_one, Target, Verdict};

/// One in this many accepted inputs is also simulated (with a wall-clock budget).
pub const RUN_EVERY: u64 = 32;

/// Wall-clock budget of one simulated case inside the fuzzer [s].
pub const RUN_WALL_LIMIT_S: f64 = 1.0;

/// An execution slower than this is reported as a hang [s].
pub const HANG_S: f64 = 10.0;

/// What a campaign found.
#[derive(Debug, Default)]
pub struct Report {
    /// Executions made.
    pub executions: u64,
    /// Inputs accepted by validation.
    pub accepted: u64,
    /// Inputs rejected with an error (the expected way to fail).
    pub rejected: u64,
    /// Inputs that were also simulated.
    pub simulated: u64,
    /// Slowest execution [s].
    pub slowest_s: f64,
    /// Panics, broken properties and hangs, each with the input that caused it.
    pub findings: Vec<Finding>,
}

/// One problem found.
#[derive(Debug, Clone)]
pub struct Finding {
    /// Target.
    pub target: Target,
    /// Execution number within the campaign.
    pub execution: u64,
    /// What went wrong.
    pub what: String,
    /// The input.
    pub input: Vec<u8>,
}

/// Runs `executions` mutated inputs of `target` from seed `seed`; stops collecting findings
/// after `max_findings` (the campaign itself goes on, so the execution count stays exact).
pub fn campaign(target: Target, seed: u64, executions: u64, max_findings: usize) -> Report {
    let corpus = seeds::corpus(target);
    let mut rng = rng::SplitMix64::new(seed ^ target.salt());
    let mut report = Report::default();
    for execution in 0..executions {
        let base = &corpus[rng.below(corpus.len() as u64) as usize];
        let input = mutate::mutate(target, base, &mut rng);
        let simulate = rng.below(RUN_EVERY) == 0;
        let started = std::time::Instant::now();
        let verdict = run_one(target, &input, simulate);
        let took = started.elapsed().as_secs_f64();
        report.executions += 1;
        report.slowest_s = report.slowest_s.max(took);
        let problem = match verdict {
            Verdict::Accepted { simulated } => {
                report.accepted += 1;
                report.simulated += u64::from(simulated);
                None
            }
            Verdict::Rejected => {
                report.rejected += 1;
                None
            }
            Verdict::Broken(what) => Some(what),
        };
        let problem = problem.or_else(|| (took > HANG_S).then(|| format!("hang: {took:.1} s")));
        if let Some(what) = problem {
            if report.findings.len() < max_findings {
                report.findings.push(Finding {
                    target,
                    execution,
                    what,
                    input,
                });
            }
        }
    }
    report
}

thread_local! {
    /// True while this thread runs a target (whose panics are findings, not messages).
    static IN_TARGET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with panic messages silenced on this thread (see [`quiet_panics`]).
pub(crate) fn in_target<T>(f: impl FnOnce() -> T) -> T {
    IN_TARGET.with(|c| c.set(true));
    let r = f();
    IN_TARGET.with(|c| c.set(false));
    r
}

/// Silences the panic message of a panic inside a target, which is caught and reported as a
/// finding; any other panic (a failing assertion of a test) still prints as usual.
pub fn quiet_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_TARGET.with(|c| c.get()) {
                previous(info);
            }
        }));
    });
}
