//! One retrieval: integrates the model from the initial state to completion, slack, wrap-up, the
//! time limit or a numerical failure; locates every event (termination and latching switches) by
//! root finding on the integrator's dense output and restarts the integrator at each switch;
//! returns a [`Summary`] and, if asked, a [`Trajectory`] sampled at a fixed interval plus every
//! event.
//!
//! The event path is the crate's one event locator, [`crate::ode::EventLocator`]: the driver
//! (`driver.rs`) hands it the stepper, the scaled system (`scaled.rs`) and the run's tracker
//! (`tracker.rs`, the [`crate::ode::EventHandler`] holding the event functions of `events.rs`,
//! the per-step extremes of `extremes.rs` and the trajectory samples of `trajectory.rs`), and
//! acts on each event it returns. This module holds the run's inputs and results and the entry
//! points [`simulate`] and [`run_model`].

mod driver;
mod events;
pub mod extremes;
mod scaled;
mod tracker;
mod trajectory;

use crate::model::Model;
pub use crate::outcome::Outcome;
use crate::params::{ParamError, Params};
pub use events::{Event, BRAKE_RELEASE_HYSTERESIS_N};
pub use scaled::ScaledSystem;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
pub use trajectory::{RowKind, Trajectory};

/// Summary of one retrieval. Times in s, lengths in m, impulses in N·s, tensions in N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// How the run ended.
    pub outcome: Outcome,
    /// Time the run ended [s].
    pub end_time_s: f64,
    /// Time to reach the completion length [s] (completed runs only).
    pub retrieval_time_s: Option<f64>,
    /// Time of slack [s] (slack runs only; also the first slack if `stop_at_slack` is false).
    pub slack_time_s: Option<f64>,
    /// Deployed length at slack [m].
    pub slack_length_m: Option<f64>,
    /// Deployed length at the end [m].
    pub final_length_m: f64,
    /// Total impulse ∫(|F₁| + |F₂| + τ) dt [N·s].
    pub total_impulse_n_s: f64,
    /// In-plane side-thruster impulse ∫|F₁| dt [N·s].
    pub impulse_inplane_n_s: f64,
    /// Out-of-plane side-thruster impulse ∫|F₂| dt [N·s].
    pub impulse_outofplane_n_s: f64,
    /// Tether-aligned thruster impulse ∫τ dt [N·s].
    pub impulse_axial_n_s: f64,
    /// First firing of the in-plane thruster [s].
    pub first_fire_inplane_s: Option<f64>,
    /// First firing of the out-of-plane thruster [s].
    pub first_fire_outofplane_s: Option<f64>,
    /// First firing of the tether-aligned thruster [s].
    pub first_fire_axial_s: Option<f64>,
    /// Deployed length when the tether-aligned thruster first fired [m].
    pub axial_on_length_m: Option<f64>,
    /// Minimum of the control tension over the trajectory [N] (step ends, events and each
    /// step's midpoint on the dense output, see `extremes.rs`).
    pub min_tension_n: f64,
    /// Maximum tension over both stations (drum exit and satellite) [N].
    pub max_tension_n: f64,
    /// Maximum |α| over the trajectory [rad].
    pub max_abs_alpha_rad: f64,
    /// Maximum |β| over the trajectory [rad].
    pub max_abs_beta_rad: f64,
    /// Maximum deployed (unstretched) length over the trajectory [m]; never above
    /// `tether.length_m`.
    pub max_length_m: f64,
    /// Minimum satellite altitude over the trajectory [m].
    pub min_satellite_altitude_m: f64,
    /// Times the whole tether was deployed (drum stops at the tether end).
    pub tether_end_count: u64,
    /// First time the whole tether was deployed [s].
    pub first_tether_end_s: Option<f64>,
    /// Kinetic energy lost in the drum brake over all its stops [J].
    pub brake_energy_lost_j: f64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations (integrator stages, event functions and outputs).
    pub rhs_evals: u64,
    /// Error text of a failed run.
    pub error: Option<String>,
}

/// Options of one run besides the parameters.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Record a trajectory sampled at this interval [s] (plus every event); None: no trajectory.
    /// At most [`MAX_TRAJECTORY_SAMPLES`] samples over `events.time_limit_s`.
    pub sample_interval_s: Option<f64>,
    /// Wall-clock budget [s]: a run still going after it ends as `timeout` with an error text
    /// saying so. Checked every [`WALL_CHECK_STEPS`] steps. None: no limit (the run is then
    /// fully deterministic). The runner's default is [`DEFAULT_WALL_LIMIT_S`].
    pub wall_limit_s: Option<f64>,
    /// Cancellation: once the flag is set, the run stops at its next step and ends as
    /// `failed` with the error "cancelled". Checked every step.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Default per-run wall-clock limit of the runner (`tether simulate`, a study case) [s]. A run
/// within the default step budget (`solver.max_steps` = 5e6 attempts, a few µs each) ends well
/// before it, so with default solver settings results stay deterministic; the limit ends runs
/// whose step budget was raised or whose steps are pathologically expensive.
pub const DEFAULT_WALL_LIMIT_S: f64 = 600.0;

/// Steps between two reads of the clock for the wall-clock limit.
pub const WALL_CHECK_STEPS: u32 = 64;

/// Largest trajectory a run records, in samples over `events.time_limit_s`
/// (`time_limit_s / sample_interval_s`): a history is held in memory until its run ends, at
/// about 8 B × 30 columns per sample, so this bounds one history to about 0.25 GB.
pub const MAX_TRAJECTORY_SAMPLES: f64 = 1e6;

/// Why a run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulateError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The requested trajectory would exceed [`MAX_TRAJECTORY_SAMPLES`].
    #[error(
        "a trajectory sampled every {sample_interval_s} s over events.time_limit_s = \
         {time_limit_s} s has up to {samples:.3e} samples: expected at most \
         {MAX_TRAJECTORY_SAMPLES:e} (a sample interval >= {min_interval_s:.3e} s)"
    )]
    TrajectoryTooLarge {
        /// Requested interval [s].
        sample_interval_s: f64,
        /// Simulated-time limit [s].
        time_limit_s: f64,
        /// Samples it would take.
        samples: f64,
        /// Smallest interval allowed [s].
        min_interval_s: f64,
    },
}

/// Refuses a trajectory of more than [`MAX_TRAJECTORY_SAMPLES`] samples.
pub fn check_trajectory_size(
    time_limit_s: f64,
    sample_interval_s: f64,
) -> Result<(), SimulateError> {
    let samples = time_limit_s / sample_interval_s;
    if samples.is_nan() || samples > MAX_TRAJECTORY_SAMPLES {
        return Err(SimulateError::TrajectoryTooLarge {
            sample_interval_s,
            time_limit_s,
            samples,
            min_interval_s: time_limit_s / MAX_TRAJECTORY_SAMPLES,
        });
    }
    Ok(())
}
/// Runs one retrieval.
pub fn simulate(
    params: &Params,
    opts: &RunOptions,
) -> Result<(Summary, Option<Trajectory>), SimulateError> {
    params.validate()?;
    if let Some(dt) = opts.sample_interval_s {
        check_trajectory_size(params.events.time_limit_s, dt)?;
    }
    let model = Model::new(params);
    Ok(run_model(&model, opts))
}

/// Runs one retrieval of an already built model.
pub fn run_model(model: &Model, opts: &RunOptions) -> (Summary, Option<Trajectory>) {
    driver::Driver::new(model, opts).run()
}

/// A summary before the run: outcome `timeout` until something ends it.
fn empty_summary(length_m: f64) -> Summary {
    Summary {
        outcome: Outcome::Timeout,
        end_time_s: 0.0,
        retrieval_time_s: None,
        slack_time_s: None,
        slack_length_m: None,
        final_length_m: length_m,
        total_impulse_n_s: 0.0,
        impulse_inplane_n_s: 0.0,
        impulse_outofplane_n_s: 0.0,
        impulse_axial_n_s: 0.0,
        first_fire_inplane_s: None,
        first_fire_outofplane_s: None,
        first_fire_axial_s: None,
        axial_on_length_m: None,
        min_tension_n: f64::NAN,
        max_tension_n: f64::NAN,
        max_abs_alpha_rad: 0.0,
        max_abs_beta_rad: 0.0,
        max_length_m: length_m,
        min_satellite_altitude_m: f64::NAN,
        tether_end_count: 0,
        first_tether_end_s: None,
        brake_energy_lost_j: 0.0,
        steps: 0,
        rejected_steps: 0,
        rhs_evals: 0,
        error: None,
    }
}
