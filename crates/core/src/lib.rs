//! `tether-core`: the Banerjee–Kane model of Shuttle-based tethered-satellite retrieval
//! (AIAA 82-1421) — parameters and presets, the corrected equations of motion, the atmosphere,
//! the ODE integrators with event location, and the single-retrieval driver.
//!
//! **Architecture invariant:** this crate does no I/O, knows no file format and starts no
//! threads; everything it returns is plain data.

pub mod atmosphere;
pub mod model;
pub mod ode;
pub mod outcome;
pub mod params;
pub mod simulate;
pub mod state;
mod trig;

pub use model::{AxialLatch, Latches, Model, Outputs, SidePiece};
pub use outcome::{outcomes_help, outcomes_markdown, OUTCOMES};
pub use params::TetherEndAction;
pub use params::{ParamError, Params, Preset, PRESETS};
pub use simulate::{
    check_trajectory_size, run_model, simulate, Event, Outcome, RowKind, RunOptions, Summary,
    Trajectory, DEFAULT_WALL_LIMIT_S, MAX_TRAJECTORY_SAMPLES,
};
pub use state::StateLayout;
