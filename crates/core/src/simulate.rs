//! One retrieval: integrates the model from the initial state to completion, slack, wrap-up, the
//! time limit or a numerical failure; locates every event (termination and latching switches) by
//! root finding on the integrator's dense output and restarts the integrator at each switch;
//! returns a [`Summary`] and, if asked, a [`Trajectory`] sampled at a fixed interval plus every
//! event.

use crate::extremes::Extremes;
use crate::model::{AxialLatch, Latches, Model, Outputs};
use crate::ode::{self, AnyStepper, OdeSystem, SplitSystem, Stepper, StepperOptions, Tolerances};
pub use crate::outcome::Outcome;
use crate::params::{ParamError, Params, TetherEndAction};
use crate::state::StateLayout;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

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

/// Why a trajectory row was recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RowKind {
    /// Regular sample.
    Sample,
    /// Start of the run.
    Start,
    /// In-plane thruster latched on.
    InplaneOn,
    /// Out-of-plane thruster latched on.
    OutofplaneOn,
    /// Tether-aligned thruster latched on.
    AxialOn,
    /// The whole tether deployed: the drum brake stopped the reel (or the run ends there).
    TetherEnd,
    /// The drum brake released (the torque law commands reel-in).
    BrakeRelease,
    /// End of the run (its outcome is in the summary).
    End,
}

impl RowKind {
    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            RowKind::Sample => "sample",
            RowKind::Start => "start",
            RowKind::InplaneOn => "inplane_on",
            RowKind::OutofplaneOn => "outofplane_on",
            RowKind::AxialOn => "axial_on",
            RowKind::TetherEnd => "tether_end",
            RowKind::BrakeRelease => "brake_release",
            RowKind::End => "end",
        }
    }
}

/// What a trajectory column is computed from: the time, the physical state and the outputs.
struct TrajectoryRow<'a> {
    t: f64,
    sl: StateLayout,
    y: &'a [f64],
    out: &'a Outputs,
}

/// One trajectory column: its name (unit in the suffix) and its value at a row.
struct TrajectoryColumn {
    name: &'static str,
    value: fn(&TrajectoryRow) -> f64,
}

/// The trajectory's columns before the modal coordinates `q1_m`…`qν_m`, in file order: names
/// and values from one table, so they cannot be matched wrongly by position.
const TRAJECTORY_COLUMNS: &[TrajectoryColumn] = &[
    TrajectoryColumn {
        name: "t_s",
        value: |r| r.t,
    },
    TrajectoryColumn {
        name: "length_m",
        value: |r| r.y[r.sl.length()],
    },
    TrajectoryColumn {
        name: "length_rate_m_per_s",
        value: |r| r.y[r.sl.reel_rate()],
    },
    TrajectoryColumn {
        name: "alpha_rad",
        value: |r| r.y[r.sl.alpha()],
    },
    TrajectoryColumn {
        name: "beta_rad",
        value: |r| r.y[r.sl.beta()],
    },
    TrajectoryColumn {
        name: "alpha_rate_rad_per_s",
        value: |r| r.y[r.sl.alpha_rate()],
    },
    TrajectoryColumn {
        name: "beta_rate_rad_per_s",
        value: |r| r.y[r.sl.beta_rate()],
    },
    TrajectoryColumn {
        name: "tension_exit_n",
        value: |r| r.out.tension_exit_n,
    },
    TrajectoryColumn {
        name: "tension_sat_n",
        value: |r| r.out.tension_sat_n,
    },
    TrajectoryColumn {
        name: "tension_exit_modal_n",
        value: |r| r.out.tension_exit_modal_n,
    },
    TrajectoryColumn {
        name: "tension_sat_modal_n",
        value: |r| r.out.tension_sat_modal_n,
    },
    TrajectoryColumn {
        name: "thrust_inplane_n",
        value: |r| r.out.thrust_inplane_n,
    },
    TrajectoryColumn {
        name: "thrust_outofplane_n",
        value: |r| r.out.thrust_outofplane_n,
    },
    TrajectoryColumn {
        name: "thrust_axial_n",
        value: |r| r.out.thrust_axial_n,
    },
    TrajectoryColumn {
        name: "commanded_length_m",
        value: |r| r.out.commanded_length_m,
    },
    TrajectoryColumn {
        name: "drum_force_n",
        value: |r| r.out.drum_force_n,
    },
    TrajectoryColumn {
        name: "distance_m",
        value: |r| r.out.distance_m,
    },
    TrajectoryColumn {
        name: "satellite_altitude_m",
        value: |r| r.out.satellite_altitude_m,
    },
    TrajectoryColumn {
        name: "brake_force_n",
        value: |r| r.out.brake_force_n,
    },
    TrajectoryColumn {
        name: "impulse_total_n_s",
        value: |r| {
            r.y[r.sl.impulse_inplane()] + r.y[r.sl.impulse_outofplane()] + r.y[r.sl.impulse_axial()]
        },
    },
];

/// A time history: columns of equal length. Units in the column names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Number of modes (columns `q1_m`…).
    pub nu: usize,
    /// Row kind.
    pub kind: Vec<RowKind>,
    /// Column names in order, then the values row-major by column: `columns[c][row]`.
    pub names: Vec<String>,
    /// Column data.
    pub columns: Vec<Vec<f64>>,
}

impl Trajectory {
    fn new(nu: usize) -> Self {
        let mut names: Vec<String> = TRAJECTORY_COLUMNS
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        for i in 0..nu {
            names.push(format!("q{}_m", i + 1));
        }
        let columns = vec![Vec::new(); names.len()];
        Trajectory {
            nu,
            kind: Vec::new(),
            names,
            columns,
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.kind.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.kind.is_empty()
    }

    /// Column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    fn push(&mut self, kind: RowKind, t: f64, y: &[f64], o: &Outputs) {
        let sl = StateLayout::new(self.nu);
        let row = TrajectoryRow { t, sl, y, out: o };
        for (col, c) in self.columns.iter_mut().zip(TRAJECTORY_COLUMNS) {
            col.push((c.value)(&row));
        }
        let first_mode = TRAJECTORY_COLUMNS.len();
        for (i, col) in self.columns[first_mode..].iter_mut().enumerate() {
            col.push(y[sl.modal(i)]);
        }
        self.kind.push(kind);
    }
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

/// The model as an ODE system in scaled variables (so one absolute tolerance fits all
/// components): physical = scale ⊙ internal; angle rates are scaled by ω.
pub struct ScaledSystem<'a> {
    model: &'a Model,
    /// Current latches.
    pub latches: Latches,
    scale: Vec<f64>,
    yp: Vec<f64>,
    dyp: Vec<f64>,
    /// Outputs of the last evaluation.
    pub out: Outputs,
    /// Evaluations so far.
    pub evals: u64,
    a_lin: Vec<f64>,
    /// The last [`CACHE_SLOTS`] evaluations (time, latches, internal state, outputs), so that
    /// the driver's event and output evaluation at a step end reuses the stepper's own stage
    /// there (Dopri5's FSAL stage, DOP853's end-point stage) instead of repeating it.
    cache: [CacheSlot; CACHE_SLOTS],
    cache_next: usize,
}

/// Number of remembered evaluations: DOP853 evaluates 3 dense-output stages after its
/// end-point stage, and the driver evaluates the step midpoint before the step end.
const CACHE_SLOTS: usize = 5;

#[derive(Clone)]
struct CacheSlot {
    t: f64,
    latches: Latches,
    y: [f64; CACHE_DIM],
    out: Outputs,
    valid: bool,
}

/// Largest state dimension (2·MAX_MODES + 9).
const CACHE_DIM: usize = 2 * crate::params::MAX_MODES + 9;

impl<'a> ScaledSystem<'a> {
    /// Wraps a model.
    pub fn new(model: &'a Model) -> Self {
        let n = model.dim();
        let sl = model.layout();
        let mut scale = vec![1.0; n];
        scale[sl.alpha_rate()] = model.omega;
        scale[sl.beta_rate()] = model.omega;
        let a_lin = linear_matrix(model, &scale);
        ScaledSystem {
            model,
            latches: Latches::default(),
            scale,
            yp: vec![0.0; n],
            dyp: vec![0.0; n],
            out: Outputs::default(),
            evals: 0,
            a_lin,
            cache: std::array::from_fn(|_| CacheSlot {
                t: f64::NAN,
                latches: Latches::default(),
                y: [0.0; CACHE_DIM],
                out: Outputs::default(),
                valid: false,
            }),
            cache_next: 0,
        }
    }

    /// Physical state from internal.
    pub fn to_physical(&self, y: &[f64], out: &mut [f64]) {
        for i in 0..y.len() {
            out[i] = y[i] * self.scale[i];
        }
    }

    /// Internal state from physical.
    pub fn to_internal(&self, y: &[f64], out: &mut [f64]) {
        for i in 0..y.len() {
            out[i] = y[i] / self.scale[i];
        }
    }

    /// Evaluates the model at internal state `y`, leaving outputs in `self.out` and the physical
    /// state in `self.yp`.
    fn eval(&mut self, t: f64, y: &[f64]) {
        self.scale_in(y);
        self.model.evaluate(
            t,
            &self.yp,
            &self.latches,
            &mut self.dyp,
            &mut self.out,
            None,
        );
        self.evals += 1;
        let slot = &mut self.cache[self.cache_next];
        self.cache_next = (self.cache_next + 1) % CACHE_SLOTS;
        slot.t = t;
        slot.latches = self.latches;
        slot.y[..y.len()].copy_from_slice(y);
        slot.out = self.out;
        slot.valid = true;
    }

    /// `self.yp = scale ⊙ y`. Only the two angle rates have a scale other than 1 (and x·1 = x
    /// exactly), so only they are multiplied.
    #[inline(always)]
    fn scale_in(&mut self, y: &[f64]) {
        let sl = self.model.layout();
        self.yp.copy_from_slice(y);
        for i in [sl.alpha_rate(), sl.beta_rate()] {
            self.yp[i] = y[i] * self.scale[i];
        }
    }

    /// Outputs (in `self.out`) and physical state (in `self.yp`) at internal state `y`: from
    /// the cache when the same (t, y, latches) was evaluated recently (bit-for-bit the same
    /// result, as the model is a pure function of them), else by a fresh evaluation.
    fn eval_outputs(&mut self, t: f64, y: &[f64]) {
        let n = y.len();
        let hit = self.cache.iter().position(|c| {
            c.valid
                && c.t.to_bits() == t.to_bits()
                && c.latches == self.latches
                && c.y[..n]
                    .iter()
                    .zip(y)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        });
        match hit {
            Some(k) => {
                self.out = self.cache[k].out;
                self.scale_in(y);
            }
            None => self.eval(t, y),
        }
    }
}

impl OdeSystem for ScaledSystem<'_> {
    fn dim(&self) -> usize {
        self.scale.len()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.eval(t, y);
        // As in `scale_in`: x / 1 = x exactly, so only the angle rates are divided.
        dydt.copy_from_slice(&self.dyp);
        let sl = self.model.layout();
        for i in [sl.alpha_rate(), sl.beta_rate()] {
            dydt[i] = self.dyp[i] / self.scale[i];
        }
    }
}

impl SplitSystem for ScaledSystem<'_> {
    /// The linear modal block: q̇ = u_q and the elastic terms −M⁻¹(K q + C q̇) in the (u₁, q̈)
    /// rows (constant because the mass matrix, stiffness and damping are constant).
    fn linear_part(&self, a: &mut [f64]) {
        a.copy_from_slice(&self.a_lin);
    }
    fn nonlinear(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.rhs(t, y, out);
        let n = y.len();
        let sl = self.model.layout();
        // Only the rows of q and of (u₁, q̇) are non-zero in A, and only the columns of q and
        // q̇ (not u₁).
        for r in sl.modal_coords().chain(sl.axial_rates()) {
            let row = &self.a_lin[r * n..(r + 1) * n];
            let mut v = 0.0;
            for c in sl.modal_coords().chain(sl.modal_rates()) {
                v += row[c] * y[c];
            }
            out[r] -= v;
        }
    }
}

/// The constant linear part A of the scaled system (row-major).
fn linear_matrix(model: &Model, scale: &[f64]) -> Vec<f64> {
    let n = model.dim();
    let nu = model.nu;
    let sl = model.layout();
    let mut a = vec![0.0; n * n];
    let cratio = model.params.tether.damping_pa_s / model.params.tether.elastic_modulus_pa;
    for i in 0..nu {
        a[sl.modal(i) * n + sl.modal_rate(i)] = 1.0;
    }
    let coefs = model.elastic_accel_coefs();
    for (row, coef) in sl.axial_rates().zip(coefs.iter()) {
        for j in 0..nu {
            let mut kq = 0.0;
            for (i, c) in coef.iter().enumerate() {
                kq += c * model.stiffness[i * nu + j];
            }
            a[row * n + sl.modal(j)] = -kq;
            a[row * n + sl.modal_rate(j)] = -kq * cratio;
        }
    }
    for r in 0..n {
        for c in 0..n {
            a[r * n + c] *= scale[c] / scale[r];
        }
    }
    a
}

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

/// The located events. Each has an event function g ([`event_values`]); the event is a
/// crossing of g from > 0 to ≤ 0 (for [`Event::TetherEnd`] also from 0 to < 0, as a run may
/// start with the whole tether out), located on the dense output to `solver.event_tol_s`.
/// An event that does not apply (a latch already on, a brake already off) has g = 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Retrieval complete: g = ℓ − `events.completion_length_m`.
    Completion,
    /// Slack: g = control tension.
    Slack,
    /// In-plane wrap-up: g = `events.wrapup_limit_rad` − |α|.
    WrapupAlpha,
    /// Out-of-plane wrap-up: g = `events.wrapup_limit_rad` − |β|.
    WrapupBeta,
    /// Whole tether deployed while the brake is off: g = L − ℓ.
    TetherEnd,
    /// Brake release while it holds: g = brake force + [`BRAKE_RELEASE_HYSTERESIS_N`].
    BrakeRelease,
    /// Satellite below the floor: g = altitude − `events.min_satellite_altitude_m`.
    AltitudeFloor,
    /// Tether breaks: g = `tether.breaking_load_n` − max(exit, satellite tension).
    TetherBreak,
    /// In-plane thruster latches on: g = α − threshold.
    InplaneOn,
    /// Out-of-plane thruster latches on: g = threshold − |β|.
    OutofplaneOn,
    /// Tether-aligned thruster latches on: g = control tension − threshold.
    AxialOn,
}

/// Number of [`Event`]s.
const N_EV: usize = 11;

/// The brake releases once the torque law pulls in at least this much harder than the tether
/// pulls out [N]: the hysteresis that keeps a hold from chattering (after a release u̇₁ < 0, so
/// ℓ leaves L before it can come back).
pub const BRAKE_RELEASE_HYSTERESIS_N: f64 = 1.0;

impl Event {
    /// Every event, in index order.
    pub const ALL: [Event; N_EV] = [
        Event::Completion,
        Event::Slack,
        Event::WrapupAlpha,
        Event::WrapupBeta,
        Event::TetherEnd,
        Event::BrakeRelease,
        Event::AltitudeFloor,
        Event::TetherBreak,
        Event::InplaneOn,
        Event::OutofplaneOn,
        Event::AxialOn,
    ];

    fn index(self) -> usize {
        self as usize
    }

    /// True when g went from `g0` to `g1` across this event's zero.
    fn crossed(self, g0: f64, g1: f64) -> bool {
        (g0 > 0.0 && g1 <= 0.0) || (self == Event::TetherEnd && g0 == 0.0 && g1 < 0.0)
    }
}

/// Values of every event function, indexed by [`Event`].
type EventValues = [f64; N_EV];

/// Event functions at physical state y with the outputs of the model there.
fn event_values(
    model: &Model,
    latches: &Latches,
    y: &[f64],
    out: &Outputs,
    slack_seen: bool,
    g: &mut EventValues,
) {
    let p = &model.params;
    let tension = model.control_tension(out);
    let (alpha, beta) = (y[model.i_alpha()], y[model.i_beta()]);
    let off = 1.0;
    let mut set = |e: Event, v: f64| g[e.index()] = v;
    set(
        Event::Completion,
        if p.drum.locked {
            off
        } else {
            y[StateLayout::LENGTH] - p.events.completion_length_m
        },
    );
    set(
        Event::Slack,
        if p.events.stop_at_slack || !slack_seen {
            tension
        } else {
            off
        },
    );
    set(Event::WrapupAlpha, p.events.wrapup_limit_rad - alpha.abs());
    set(Event::WrapupBeta, p.events.wrapup_limit_rad - beta.abs());
    set(
        Event::TetherEnd,
        if p.drum.locked || latches.brake {
            off
        } else {
            p.tether.length_m - y[StateLayout::LENGTH]
        },
    );
    set(
        Event::BrakeRelease,
        if latches.brake {
            out.brake_force_n + BRAKE_RELEASE_HYSTERESIS_N
        } else {
            off
        },
    );
    set(
        Event::AltitudeFloor,
        out.satellite_altitude_m - p.events.min_satellite_altitude_m,
    );
    set(
        Event::TetherBreak,
        p.tether.breaking_load_n - model.max_station_tension(out),
    );
    let th = &p.thrusters;
    set(
        Event::InplaneOn,
        if th.inplane && !latches.inplane {
            alpha - th.inplane_threshold_rad
        } else {
            off
        },
    );
    set(
        Event::OutofplaneOn,
        if th.outofplane && !latches.outofplane {
            th.outofplane_threshold_rad - beta.abs()
        } else {
            off
        },
    );
    set(
        Event::AxialOn,
        if th.axial && latches.axial.is_none() {
            tension - th.axial_tension_threshold_n
        } else {
            off
        },
    );
}

/// Outputs and event values at internal state `yi`; the physical state is left in `yp`.
fn eval_events(
    sys: &mut ScaledSystem,
    t: f64,
    yi: &[f64],
    slack_seen: bool,
    g: &mut EventValues,
    yp: &mut [f64],
) {
    sys.eval_outputs(t, yi);
    yp.copy_from_slice(&sys.yp);
    event_values(sys.model, &sys.latches, yp, &sys.out, slack_seen, g);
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
    let mut d = Driver::new(model, opts);
    let mut terminal = d.start();
    let wall_start = std::time::Instant::now();
    let mut steps_since_check = 0u32;
    while terminal.is_none() {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            d.fail(d.t, format!("cancelled at t = {} s", d.t));
            break;
        }
        if let Some(limit) = opts.wall_limit_s {
            steps_since_check += 1;
            if steps_since_check >= WALL_CHECK_STEPS {
                steps_since_check = 0;
                if wall_start.elapsed().as_secs_f64() > limit {
                    let msg = format!("wall-clock limit of {limit} s reached at t = {} s", d.t);
                    d.out_of_budget(msg);
                    break;
                }
            }
        }
        match d.stepper.step(&mut d.sys, model.params.events.time_limit_s) {
            Ok(()) => terminal = d.after_step(),
            Err(ode::OdeError::TooManySteps { t, max_steps }) => {
                d.out_of_budget(format!(
                    "step budget solver.max_steps = {max_steps} used up at t = {t} s"
                ));
                break;
            }
            Err(e) => {
                let msg = d.explain_failure(e.to_string(), d.t == 0.0);
                d.fail(d.t, msg);
                break;
            }
        }
    }
    d.finish(terminal)
}

/// The state of one run between steps.
struct Driver<'m> {
    model: &'m Model,
    sys: ScaledSystem<'m>,
    stepper: AnyStepper,
    summary: Summary,
    ext: Extremes,
    traj: Option<Trajectory>,
    slack_seen: bool,
    /// Time of `yi` [s].
    t: f64,
    /// Internal state at `t`.
    yi: Vec<f64>,
    /// Physical state scratch (the last evaluated point).
    yp: Vec<f64>,
    /// Internal state scratch for interpolation.
    y_tmp: Vec<f64>,
    /// Event values at `t`.
    g_prev: EventValues,
    /// Control tension at `t` [N].
    tension_prev: f64,
    dt_sample: f64,
    next_sample: f64,
}

impl<'m> Driver<'m> {
    fn new(model: &'m Model, opts: &RunOptions) -> Self {
        let p = &model.params;
        let n = model.dim();
        let sopts = StepperOptions {
            tol: Tolerances {
                rtol: p.solver.rtol,
                atol: p.solver.atol,
            },
            h_init: None,
            h_max: p.solver.max_step_s,
            h_min: 1e-10,
            max_steps: p.solver.max_steps,
        };
        let dt_sample = opts.sample_interval_s.unwrap_or(f64::INFINITY);
        Driver {
            model,
            sys: ScaledSystem::new(model),
            stepper: AnyStepper::new(p.solver.method, n, sopts),
            summary: empty_summary(p.initial.length_m),
            ext: Extremes::default(),
            traj: opts.sample_interval_s.map(|_| Trajectory::new(model.nu)),
            slack_seen: false,
            t: 0.0,
            yi: vec![0.0; n],
            yp: vec![0.0; n],
            y_tmp: vec![0.0; n],
            g_prev: [0.0; N_EV],
            tension_prev: f64::NAN,
            dt_sample,
            next_sample: dt_sample,
        }
    }

    /// Re-evaluates the event values at (`t`, `yi`) after a latch or state change.
    fn refresh(&mut self) {
        eval_events(
            &mut self.sys,
            self.t,
            &self.yi,
            self.slack_seen,
            &mut self.g_prev,
            &mut self.yp,
        );
        self.tension_prev = self.model.control_tension(&self.sys.out);
    }

    fn g(&self, e: Event) -> f64 {
        self.g_prev[e.index()]
    }

    /// The initial state, the latches and the drum brake already met at t = 0, the start row
    /// and the immediate terminations.
    fn start(&mut self) -> Option<(Outcome, f64)> {
        let y0 = self.model.initial_state();
        self.sys.to_internal(&y0, &mut self.yi);
        self.refresh();
        loop {
            let mut changed = false;
            for e in [Event::InplaneOn, Event::OutofplaneOn, Event::AxialOn] {
                if self.g(e) <= 0.0 {
                    self.latch(e);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            self.refresh();
        }
        self.ext.track(self.model, &self.yp, &self.sys.out);
        self.push_row(RowKind::Start);
        let p = &self.model.params;
        if self.g(Event::Slack) <= 0.0 && p.events.stop_at_slack {
            return Some((Outcome::Slack, 0.0));
        }
        if self.g(Event::WrapupAlpha) <= 0.0 || self.g(Event::WrapupBeta) <= 0.0 {
            return Some((Outcome::Wrapup, 0.0));
        }
        if let Some(o) = self.floor_or_break() {
            return Some((o, 0.0));
        }
        if self.g(Event::TetherEnd) <= 0.0 && self.paying_out_at_start() {
            if let Some(o) = self.tether_end() {
                return Some((o, 0.0));
            }
        }
        self.stepper.reset(&mut self.sys, self.t, &self.yi);
        None
    }

    /// Altitude floor or breaking load already passed at the current point.
    fn floor_or_break(&self) -> Option<Outcome> {
        if self.g(Event::AltitudeFloor) <= 0.0 {
            Some(Outcome::AltitudeFloor)
        } else if self.g(Event::TetherBreak) <= 0.0 {
            Some(Outcome::TetherBroken)
        } else {
            None
        }
    }

    /// At t = 0 with the whole tether out: is the reel paying out (u₁ > 0, or u₁ = 0 and
    /// u̇₁ ≥ 0)? Then the brake engages at once.
    fn paying_out_at_start(&mut self) -> bool {
        let iu = self.model.i_reel_rate();
        let mut dy = vec![0.0; self.yi.len()];
        self.sys.rhs(self.t, &self.yi, &mut dy);
        let u1 = self.yi[iu];
        u1 > 0.0 || (u1 == 0.0 && dy[iu] >= 0.0)
    }

    /// Ends the run as `timeout` because its wall-clock or step budget ran out.
    fn out_of_budget(&mut self, msg: String) {
        self.summary.outcome = Outcome::Timeout;
        self.summary.error = Some(msg);
        self.summary.end_time_s = self.t;
    }

    /// A failure message, with the violated constraint of the initial state when the run
    /// fails before its first accepted step.
    fn explain_failure(&self, msg: String, at_start: bool) -> String {
        if !at_start {
            return msg;
        }
        match self.model.initial_state_problem() {
            Some(why) => format!("{msg}: the initial state is not usable: {why}"),
            None => msg,
        }
    }

    fn fail(&mut self, t: f64, msg: String) {
        self.summary.outcome = Outcome::Failed;
        self.summary.error = Some(msg);
        self.summary.end_time_s = t;
    }

    fn push_row(&mut self, kind: RowKind) {
        if let Some(tr) = self.traj.as_mut() {
            tr.push(kind, self.t, &self.yp, &self.sys.out);
        }
    }

    /// Processes one accepted step: event search on the step's dense output (its two ends and
    /// its midpoint), interior extremes, trajectory samples, then the earliest event.
    fn after_step(&mut self) -> Option<(Outcome, f64)> {
        let a = Stepper::<ScaledSystem>::t_prev(&self.stepper);
        let b = Stepper::<ScaledSystem>::t(&self.stepper);
        self.yi
            .copy_from_slice(Stepper::<ScaledSystem>::y(&self.stepper));
        if self.yi.iter().any(|v| !v.is_finite()) {
            let msg = self.explain_failure(format!("non-finite state at t = {b} s"), a == 0.0);
            self.fail(b, msg);
            return None;
        }
        // The midpoint first, so that the step end (evaluated by the stepper itself) is still
        // in the evaluation cache afterwards.
        let tm = 0.5 * (a + b);
        let mut g_mid = [0.0; N_EV];
        Stepper::<ScaledSystem>::interpolate(&self.stepper, tm, &mut self.y_tmp);
        eval_events(
            &mut self.sys,
            tm,
            &self.y_tmp,
            self.slack_seen,
            &mut g_mid,
            &mut self.yp,
        );
        let out_mid = self.sys.out;
        let mut g_end = [0.0; N_EV];
        eval_events(
            &mut self.sys,
            b,
            &self.yi,
            self.slack_seen,
            &mut g_end,
            &mut self.yp,
        );
        let tensions = [
            self.tension_prev,
            self.model.control_tension(&out_mid),
            self.model.control_tension(&self.sys.out),
        ];
        let first = self.earliest_event([(a, self.g_prev), (tm, g_mid), (b, g_end)]);
        let t_upto = first.map_or(b, |(_, tr)| tr);
        self.refine_tension_dip(a, b, t_upto, tensions);
        self.track_interior(a, b, t_upto, &out_mid);
        self.take_samples(t_upto);
        match first {
            None => {
                self.t = b;
                self.refresh();
                self.ext.track(self.model, &self.yp, &self.sys.out);
                (self.t >= self.model.params.events.time_limit_s).then_some((Outcome::Timeout, b))
            }
            Some((e, tr)) => self.at_event(e, tr),
        }
    }

    /// The earliest event crossing among the sub-intervals of the step, located by root finding
    /// on the dense output.
    fn earliest_event(&mut self, pts: [(f64, EventValues); 3]) -> Option<(Event, f64)> {
        let mut first: Option<(Event, f64)> = None;
        for e in Event::ALL {
            let k = e.index();
            let bracket = pts
                .windows(2)
                .find(|w| e.crossed(w[0].1[k], w[1].1[k]))
                .map(|w| (w[0].0, w[0].1[k], w[1].0, w[1].1[k]));
            let Some((lo, glo, hi, ghi)) = bracket else {
                continue;
            };
            if first.is_some_and(|(_, tf)| tf <= lo) {
                continue;
            }
            let root = self.locate(k, lo, glo, hi, ghi);
            if first.is_none_or(|(_, tf)| root < tf) {
                first = Some((e, root));
            }
        }
        first
    }

    fn locate(&mut self, k: usize, lo: f64, glo: f64, hi: f64, ghi: f64) -> f64 {
        let (stepper, sys, y_tmp, yp) =
            (&self.stepper, &mut self.sys, &mut self.y_tmp, &mut self.yp);
        let slack_seen = self.slack_seen;
        let f = |tt: f64| -> f64 {
            Stepper::<ScaledSystem>::interpolate(stepper, tt, y_tmp);
            let mut gg = [0.0; N_EV];
            eval_events(sys, tt, y_tmp, slack_seen, &mut gg, yp);
            gg[k]
        };
        ode::root::illinois(f, lo, glo, hi, ghi, self.model.params.solver.event_tol_s)
    }

    /// State-only extremes at ¼, ½ and ¾ of the step and the tensions at its midpoint, for the
    /// points before `t_upto` (the first event, or the step end).
    fn track_interior(&mut self, a: f64, b: f64, t_upto: f64, out_mid: &Outputs) {
        for frac in [0.25, 0.5, 0.75] {
            let ts = a + frac * (b - a);
            if ts >= t_upto {
                break;
            }
            Stepper::<ScaledSystem>::interpolate(&self.stepper, ts, &mut self.y_tmp);
            self.sys.to_physical(&self.y_tmp, &mut self.yp);
            self.ext.track_state(self.model, &self.yp);
            if frac == 0.5 {
                self.ext.track_outputs(self.model, out_mid);
            }
        }
    }

    /// A new lowest tension inside the step is located by golden-section search on the dense
    /// output, to 10⁻³ of the step, so that a dip between the sample points is not missed. The
    /// trigger: the parabola through the tensions at the step's start, midpoint and end has its
    /// vertex inside the step, below those three values and below every earlier point. That is
    /// rare (a local minimum that is also the lowest so far), so it costs few evaluations.
    fn refine_tension_dip(&mut self, a: f64, b: f64, t_upto: f64, tension: [f64; 3]) {
        let [ta, tm, tb] = tension;
        let h = 0.5 * (b - a);
        let curvature = (ta - 2.0 * tm + tb) / (h * h);
        // Not convex (or not finite): no interior minimum.
        if curvature.is_nan() || curvature <= 0.0 {
            return;
        }
        let slope = (tb - ta) / (2.0 * h);
        let vertex = a + h - slope / curvature;
        let lowest = tm - slope * slope / (2.0 * curvature);
        let dip = vertex > a
            && vertex < b.min(t_upto)
            && lowest < ta.min(tm).min(tb)
            && lowest < self.ext.min_tension_n;
        if !dip {
            return;
        }
        const INV_PHI: f64 = 0.618_033_988_749_894_9;
        let (mut lo, mut hi) = (a, b.min(t_upto));
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let (mut f1, mut f2) = (self.tension_at(x1), self.tension_at(x2));
        while hi - lo > 1e-3 * (b - a) {
            if f1 < f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - INV_PHI * (hi - lo);
                f1 = self.tension_at(x1);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + INV_PHI * (hi - lo);
                f2 = self.tension_at(x2);
            }
        }
    }

    /// Control tension at time `ts` of the current step's dense output; tracked as an extreme.
    fn tension_at(&mut self, ts: f64) -> f64 {
        Stepper::<ScaledSystem>::interpolate(&self.stepper, ts, &mut self.y_tmp);
        self.sys.eval_outputs(ts, &self.y_tmp);
        self.ext.track_outputs(self.model, &self.sys.out);
        self.model.control_tension(&self.sys.out)
    }

    /// Trajectory samples up to `t_upto`.
    fn take_samples(&mut self, t_upto: f64) {
        let Some(tr) = self.traj.as_mut() else {
            return;
        };
        while self.next_sample <= t_upto {
            let ts = self.next_sample;
            Stepper::<ScaledSystem>::interpolate(&self.stepper, ts, &mut self.y_tmp);
            let mut gg = [0.0; N_EV];
            eval_events(
                &mut self.sys,
                ts,
                &self.y_tmp,
                self.slack_seen,
                &mut gg,
                &mut self.yp,
            );
            tr.push(RowKind::Sample, ts, &self.yp, &self.sys.out);
            self.next_sample += self.dt_sample;
        }
    }

    /// Moves to the located event at `tr` and acts on it.
    fn at_event(&mut self, e: Event, tr: f64) -> Option<(Outcome, f64)> {
        Stepper::<ScaledSystem>::interpolate(&self.stepper, tr, &mut self.yi);
        self.t = tr;
        self.refresh();
        if e != Event::TetherEnd {
            self.ext.track(self.model, &self.yp, &self.sys.out);
        }
        let terminal = match e {
            Event::Completion => {
                self.summary.retrieval_time_s = Some(tr);
                Some(Outcome::Completed)
            }
            Event::Slack => {
                if self.summary.slack_time_s.is_none() {
                    self.summary.slack_time_s = Some(tr);
                    self.summary.slack_length_m = Some(self.yp[StateLayout::LENGTH]);
                }
                self.slack_seen = true;
                self.model
                    .params
                    .events
                    .stop_at_slack
                    .then_some(Outcome::Slack)
            }
            Event::WrapupAlpha | Event::WrapupBeta => Some(Outcome::Wrapup),
            Event::AltitudeFloor => Some(Outcome::AltitudeFloor),
            Event::TetherBreak => Some(Outcome::TetherBroken),
            Event::TetherEnd => self.tether_end(),
            Event::BrakeRelease => {
                self.release_brake();
                None
            }
            Event::InplaneOn | Event::OutofplaneOn | Event::AxialOn => {
                self.latch(e);
                self.refresh();
                self.push_row(match e {
                    Event::InplaneOn => RowKind::InplaneOn,
                    Event::OutofplaneOn => RowKind::OutofplaneOn,
                    _ => RowKind::AxialOn,
                });
                None
            }
        };
        // Slack that does not stop the run changes nothing in the right-hand side: the stepper
        // goes on from its own step end.
        if terminal.is_none() && e != Event::Slack {
            self.stepper.reset(&mut self.sys, self.t, &self.yi);
        }
        terminal.map(|o| (o, tr))
    }

    /// Switches a thruster latch on at the current point.
    fn latch(&mut self, e: Event) {
        let t = self.t;
        match e {
            Event::InplaneOn => {
                self.sys.latches.inplane = true;
                self.summary.first_fire_inplane_s = Some(t);
            }
            Event::OutofplaneOn => {
                self.sys.latches.outofplane = true;
                self.summary.first_fire_outofplane_s = Some(t);
            }
            _ => {
                self.sys.latches.axial = Some(AxialLatch {
                    since_s: t,
                    length_m: self.yp[StateLayout::LENGTH],
                });
                self.summary.first_fire_axial_s = Some(t);
                self.summary.axial_on_length_m = Some(self.yp[StateLayout::LENGTH]);
            }
        }
    }

    /// The whole tether is out at the current point: end the run (`stop`) or stop the drum
    /// with the brake (`brake`), releasing it at once if the law already commands reel-in.
    fn tether_end(&mut self) -> Option<Outcome> {
        let model = self.model;
        self.summary.tether_end_count += 1;
        self.summary.first_tether_end_s.get_or_insert(self.t);
        self.sys.to_physical(&self.yi, &mut self.yp);
        match model.params.events.at_tether_end {
            TetherEndAction::Stop => {
                // The located point lies within the event tolerance past the end.
                self.yp[StateLayout::LENGTH] =
                    self.yp[StateLayout::LENGTH].min(model.params.tether.length_m);
                self.sys.to_internal(&self.yp, &mut self.yi);
                self.refresh();
                self.ext.track(model, &self.yp, &self.sys.out);
                Some(Outcome::TetherEnd)
            }
            TetherEndAction::Brake => {
                let stop = model.apply_drum_stop(&mut self.yp);
                self.summary.brake_energy_lost_j += stop.energy_lost_j;
                self.sys.to_internal(&self.yp, &mut self.yi);
                self.sys.latches.brake = true;
                self.refresh();
                self.ext.track(model, &self.yp, &self.sys.out);
                self.push_row(RowKind::TetherEnd);
                if self.g(Event::BrakeRelease) <= 0.0 {
                    self.release_brake();
                }
                // The impact load may break the tether or the stop may end the run at once.
                self.floor_or_break()
            }
        }
    }

    /// Releases the brake; the held reel is at rest (u₁ = 0 exactly, whatever an IMEX
    /// method's split did to the unused u₁ component during the hold).
    fn release_brake(&mut self) {
        let iu = self.model.i_reel_rate();
        self.yi[iu] = 0.0;
        self.sys.latches.brake = false;
        self.refresh();
        self.push_row(RowKind::BrakeRelease);
    }

    /// The final row and the summary's totals.
    fn finish(mut self, terminal: Option<(Outcome, f64)>) -> (Summary, Option<Trajectory>) {
        let nu = self.model.nu;
        if let Some((outcome, tt)) = terminal {
            self.summary.outcome = outcome;
            self.summary.end_time_s = tt;
        }
        let s = &mut self.summary;
        let mut d = vec![0.0; self.yi.len()];
        self.sys.rhs(s.end_time_s, &self.yi, &mut d);
        self.sys.to_physical(&self.yi, &mut self.yp);
        let yp = &self.yp;
        if let Some(tr) = self.traj.as_mut() {
            if s.outcome != Outcome::Failed || yp.iter().all(|v| v.is_finite()) {
                tr.push(RowKind::End, s.end_time_s, yp, &self.sys.out);
            }
        }
        let sl = StateLayout::new(nu);
        s.final_length_m = yp[sl.length()];
        s.impulse_inplane_n_s = yp[sl.impulse_inplane()];
        s.impulse_outofplane_n_s = yp[sl.impulse_outofplane()];
        s.impulse_axial_n_s = yp[sl.impulse_axial()];
        s.total_impulse_n_s =
            s.impulse_inplane_n_s + s.impulse_outofplane_n_s + s.impulse_axial_n_s;
        let stats = Stepper::<ScaledSystem>::stats(&self.stepper);
        s.steps = stats.steps;
        s.rejected_steps = stats.rejected;
        s.rhs_evals = self.sys.evals;
        let x = &self.ext;
        s.min_tension_n = Extremes::finite_or_nan(x.min_tension_n);
        s.max_tension_n = Extremes::finite_or_nan(x.max_tension_n);
        s.max_abs_alpha_rad = x.max_abs_alpha_rad;
        s.max_abs_beta_rad = x.max_abs_beta_rad;
        s.max_length_m = Extremes::finite_or_nan(x.max_length_m);
        s.min_satellite_altitude_m = Extremes::finite_or_nan(x.min_satellite_altitude_m);
        (self.summary, self.traj)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The trajectory's names come from the column table, are unique, carry an SI unit suffix,
    /// and each column's values follow its name: a run's `length_m` column ends at the
    /// summary's final length and `t_s` at its end time.
    #[test]
    fn trajectory_columns_are_named_from_one_table() {
        let tr = Trajectory::new(3);
        assert_eq!(tr.names.len(), TRAJECTORY_COLUMNS.len() + 3);
        let mut seen = std::collections::HashSet::new();
        for n in &tr.names {
            assert!(seen.insert(n.clone()), "duplicate column {n}");
            let unit_ok = ["_s", "_m", "_rad", "_n", "_n_s", "_m_per_s", "_rad_per_s"]
                .iter()
                .any(|u| n.ends_with(u));
            assert!(unit_ok, "column {n} has no unit suffix");
        }
        let mut p = Params::paper_thrust();
        p.events.time_limit_s = 2000.0;
        let opts = RunOptions {
            sample_interval_s: Some(500.0),
            ..RunOptions::default()
        };
        let (s, tr) = simulate(&p, &opts).expect("valid preset");
        let tr = tr.expect("trajectory asked for");
        let last = |name: &str| *tr.column(name).and_then(|c| c.last()).expect("column");
        assert_eq!(last("length_m"), s.final_length_m);
        assert_eq!(last("t_s"), s.end_time_s);
        assert_eq!(last("impulse_total_n_s"), s.total_impulse_n_s);
    }
}
