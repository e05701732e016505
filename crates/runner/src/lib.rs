//! `tether-runner`: everything around one retrieval — the command line, parameter files,
//! trajectory and dataset output, Monte Carlo studies and the paper's figures.
//!
//! **Architecture invariant:** all I/O, threads and file formats live here; the physics lives
//! in `tether-core`.

pub mod atomic;
pub mod cli;
pub mod config;
pub mod docs;
pub mod paper;
pub mod report;
pub mod study;
pub mod traj_io;

/// `println!` for command output: a closed pipe (`tether … | head`) ends the program quietly
/// instead of panicking; other write errors propagate with `?`.
#[macro_export]
macro_rules! outln {
    () => { $crate::cli::emit("\n")? };
    ($($arg:tt)*) => { $crate::cli::emit(&format!("{}\n", format_args!($($arg)*)))? };
}

/// `print!` counterpart of [`outln!`].
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::emit(&format!($($arg)*))? };
}

/// Marks an error as bad user input (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Marks a dataset that is consistent but not complete (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Incomplete(pub String);

/// A run stopped by a signal: exit code 128 + the signal, as a shell reports it.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Interrupted {
    /// The signal (SIGINT 2, SIGTERM 15).
    pub signal: i32,
    /// What was kept and how to continue.
    pub message: String,
}

/// A comparison found a regression (exit code 1, after the comparison was printed).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Regression(pub String);

/// Exit code for an error: 2 for bad input (parameters, study specs, usage, unusable paths,
/// inconsistent datasets), 3 for an incomplete dataset, 128 + signal for a run stopped by a
/// signal, 1 for runtime faults.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    for cause in err.chain() {
        if let Some(i) = cause.downcast_ref::<Interrupted>() {
            return 128 + i.signal;
        }
        if cause.is::<config::ConfigError>() || cause.is::<InputError>() {
            return 2;
        }
        if cause.is::<Incomplete>() {
            return 3;
        }
    }
    1
}
