//! One retrieval: integrates the model from the initial state to completion, slack, wrap-up, the
//! time limit or a numerical failure; locates every event (termination and latching switches) by
//! root finding on the integrator's dense output and restarts the integrator at each switch;
//! returns a [`Summary`] and, if asked, a [`Trajectory`] sampled at a fixed interval plus every
//! event.

use crate::model::{Latches, Model, Outputs};
use crate::ode::{
    self, AnyStepper, OdeError, OdeSystem, SplitSystem, Stepper, StepperOptions, Tolerances,
};
use crate::params::{ParamError, Params};
use serde::{Deserialize, Serialize};

/// How a retrieval ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Deployed length reached `events.completion_length_m`.
    Completed,
    /// Tension fell to zero (run stopped there).
    Slack,
    /// |α| or |β| passed `events.wrapup_limit_rad`.
    Wrapup,
    /// `events.time_limit_s` reached first.
    Timeout,
    /// Numerical failure (non-finite state, step size underflow, step budget).
    Failed,
}

impl Outcome {
    /// Lower-case name as used in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Slack => "slack",
            Outcome::Wrapup => "wrapup",
            Outcome::Timeout => "timeout",
            Outcome::Failed => "failed",
        }
    }
}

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
    /// Minimum of the control tension over the accepted steps and events [N].
    pub min_tension_n: f64,
    /// Maximum |α| [rad].
    pub max_abs_alpha_rad: f64,
    /// Maximum |β| [rad].
    pub max_abs_beta_rad: f64,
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
            RowKind::End => "end",
        }
    }
}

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
        let mut names: Vec<String> = [
            "t_s",
            "length_m",
            "length_rate_m_per_s",
            "alpha_rad",
            "beta_rad",
            "alpha_rate_rad_per_s",
            "beta_rate_rad_per_s",
            "tension_exit_n",
            "tension_sat_n",
            "tension_exit_modal_n",
            "tension_sat_modal_n",
            "thrust_inplane_n",
            "thrust_outofplane_n",
            "thrust_axial_n",
            "commanded_length_m",
            "drum_force_n",
            "distance_m",
            "impulse_total_n_s",
        ]
        .iter()
        .map(|s| s.to_string())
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
        let nu = self.nu;
        let vals = [
            t,
            y[0],
            y[nu + 3],
            y[nu + 1],
            y[nu + 2],
            y[2 * nu + 4],
            y[2 * nu + 5],
            o.tension_exit_n,
            o.tension_sat_n,
            o.tension_exit_modal_n,
            o.tension_sat_modal_n,
            o.thrust_inplane_n,
            o.thrust_outofplane_n,
            o.thrust_axial_n,
            o.commanded_length_m,
            o.drum_force_n,
            o.distance_m,
            y[2 * nu + 6] + y[2 * nu + 7] + y[2 * nu + 8],
        ];
        for (c, v) in vals.iter().enumerate() {
            self.columns[c].push(*v);
        }
        for i in 0..nu {
            self.columns[vals.len() + i].push(y[1 + i]);
        }
        self.kind.push(kind);
    }
}

/// Options of one run besides the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    /// Record a trajectory sampled at this interval [s] (plus every event); None: no trajectory.
    pub sample_interval_s: Option<f64>,
    /// Wall-clock budget [s]: a run still going after it ends as `failed` with an error text.
    /// Checked every 256 steps. None: no limit (the run is then fully deterministic).
    pub wall_limit_s: Option<f64>,
}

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
/// end-point stage.
const CACHE_SLOTS: usize = 4;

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
        let nu = model.nu;
        let mut scale = vec![1.0; n];
        scale[2 * nu + 4] = model.omega;
        scale[2 * nu + 5] = model.omega;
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
        let nu = self.model.nu;
        self.yp.copy_from_slice(y);
        for i in [2 * nu + 4, 2 * nu + 5] {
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
        let nu = self.model.nu;
        for i in [2 * nu + 4, 2 * nu + 5] {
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
        let nu = self.model.nu;
        // Only the rows of q and of (u₁, q̇) are non-zero in A.
        for r in (1..=nu).chain(nu + 3..=2 * nu + 3) {
            let row = &self.a_lin[r * n..(r + 1) * n];
            let mut v = 0.0;
            for c in (1..=nu).chain(nu + 4..=2 * nu + 3) {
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
    let mut a = vec![0.0; n * n];
    let cratio = model.params.tether.damping_pa_s / model.params.tether.elastic_modulus_pa;
    for i in 0..nu {
        a[(1 + i) * n + nu + 4 + i] = 1.0;
    }
    let coefs = model.elastic_accel_coefs();
    for (k, coef) in coefs.iter().enumerate() {
        let row = nu + 3 + k;
        for j in 0..nu {
            let mut kq = 0.0;
            for (i, c) in coef.iter().enumerate() {
                kq += c * model.stiffness[i * nu + j];
            }
            a[row * n + 1 + j] = -kq;
            a[row * n + nu + 4 + j] = -kq * cratio;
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
}

const EV_COMPLETE: usize = 0;
const EV_SLACK: usize = 1;
const EV_WRAP_A: usize = 2;
const EV_WRAP_B: usize = 3;
const EV_IN: usize = 4;
const EV_OUT: usize = 5;
const EV_AXIAL: usize = 6;
const N_EV: usize = 7;

/// Event functions g_k (a crossing of zero from above is the event) at physical state y.
fn event_values(
    model: &Model,
    latches: &Latches,
    y: &[f64],
    out: &Outputs,
    slack_seen: bool,
    g: &mut [f64; N_EV],
) {
    let p = &model.params;
    let nu = model.nu;
    let tension = model.control_tension(out);
    g[EV_COMPLETE] = y[0] - p.events.completion_length_m;
    g[EV_SLACK] = if p.events.stop_at_slack || !slack_seen {
        tension
    } else {
        1.0
    };
    g[EV_WRAP_A] = p.events.wrapup_limit_rad - y[nu + 1].abs();
    g[EV_WRAP_B] = p.events.wrapup_limit_rad - y[nu + 2].abs();
    g[EV_IN] = if p.thrusters.inplane && !latches.inplane {
        y[nu + 1] - p.thrusters.inplane_threshold_rad
    } else {
        1.0
    };
    g[EV_OUT] = if p.thrusters.outofplane && !latches.outofplane {
        p.thrusters.outofplane_threshold_rad - y[nu + 2].abs()
    } else {
        1.0
    };
    g[EV_AXIAL] = if p.thrusters.axial && latches.axial.is_none() {
        tension - p.thrusters.axial_tension_threshold_n
    } else {
        1.0
    };
    if p.drum.locked {
        g[EV_COMPLETE] = 1.0;
    }
}

/// Runs one retrieval.
pub fn simulate(
    params: &Params,
    opts: &RunOptions,
) -> Result<(Summary, Option<Trajectory>), SimulateError> {
    params.validate()?;
    let model = Model::new(params);
    Ok(run_model(&model, opts))
}

/// Runs one retrieval of an already built model.
pub fn run_model(model: &Model, opts: &RunOptions) -> (Summary, Option<Trajectory>) {
    let p = &model.params;
    let nu = model.nu;
    let n = model.dim();
    let mut sys = ScaledSystem::new(model);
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
    let mut stepper = AnyStepper::new(p.solver.method, n, sopts);

    let y0 = model.initial_state();
    let mut yi = vec![0.0; n];
    let mut yp = vec![0.0; n];
    let mut y_tmp = vec![0.0; n];
    let mut traj = opts.sample_interval_s.map(|_| Trajectory::new(nu));

    let mut summary = Summary {
        outcome: Outcome::Timeout,
        end_time_s: 0.0,
        retrieval_time_s: None,
        slack_time_s: None,
        slack_length_m: None,
        final_length_m: y0[0],
        total_impulse_n_s: 0.0,
        impulse_inplane_n_s: 0.0,
        impulse_outofplane_n_s: 0.0,
        impulse_axial_n_s: 0.0,
        first_fire_inplane_s: None,
        first_fire_outofplane_s: None,
        first_fire_axial_s: None,
        axial_on_length_m: None,
        min_tension_n: f64::INFINITY,
        max_abs_alpha_rad: 0.0,
        max_abs_beta_rad: 0.0,
        steps: 0,
        rejected_steps: 0,
        rhs_evals: 0,
        error: None,
    };

    let t_end = p.events.time_limit_s;
    let mut t = 0.0;
    sys.to_internal(&y0, &mut yi);
    let mut g_prev = [0.0; N_EV];
    let mut g_new = [0.0; N_EV];
    let mut slack_seen = false;

    // Latches already met at t = 0.
    let eval_events = |sys: &mut ScaledSystem,
                       t: f64,
                       yi: &[f64],
                       slack_seen: bool,
                       g: &mut [f64; N_EV],
                       yp: &mut [f64]| {
        sys.eval_outputs(t, yi);
        yp.copy_from_slice(&sys.yp);
        event_values(sys.model, &sys.latches, yp, &sys.out, slack_seen, g);
    };
    eval_events(&mut sys, t, &yi, slack_seen, &mut g_prev, &mut yp);
    loop {
        let mut changed = false;
        if g_prev[EV_IN] <= 0.0 {
            sys.latches.inplane = true;
            summary.first_fire_inplane_s = Some(t);
            changed = true;
        }
        if g_prev[EV_OUT] <= 0.0 {
            sys.latches.outofplane = true;
            summary.first_fire_outofplane_s = Some(t);
            changed = true;
        }
        if g_prev[EV_AXIAL] <= 0.0 {
            sys.latches.axial = Some((t, yp[0]));
            summary.first_fire_axial_s = Some(t);
            summary.axial_on_length_m = Some(yp[0]);
            changed = true;
        }
        if !changed {
            break;
        }
        eval_events(&mut sys, t, &yi, slack_seen, &mut g_prev, &mut yp);
    }
    track(&mut summary, model, &yp, &sys.out);
    if let Some(tr) = traj.as_mut() {
        tr.push(RowKind::Start, t, &yp, &sys.out);
    }
    let dt_sample = opts.sample_interval_s.unwrap_or(f64::INFINITY);
    let mut next_sample = dt_sample;

    // Immediate termination checks at t = 0.
    let mut terminal: Option<(Outcome, f64)> = None;
    if g_prev[EV_SLACK] <= 0.0 && p.events.stop_at_slack {
        terminal = Some((Outcome::Slack, 0.0));
    }
    if g_prev[EV_WRAP_A] <= 0.0 || g_prev[EV_WRAP_B] <= 0.0 {
        terminal = Some((Outcome::Wrapup, 0.0));
    }

    stepper.reset(&mut sys, t, &yi);
    let t_tol = p.solver.event_tol_s;

    let wall_start = std::time::Instant::now();
    let mut steps_since_check = 0u32;
    while terminal.is_none() {
        if let Some(limit) = opts.wall_limit_s {
            steps_since_check += 1;
            if steps_since_check >= 256 {
                steps_since_check = 0;
                if wall_start.elapsed().as_secs_f64() > limit {
                    summary.outcome = Outcome::Failed;
                    summary.error = Some(format!(
                        "wall-clock limit of {limit} s reached at t = {t} s"
                    ));
                    summary.end_time_s = t;
                    break;
                }
            }
        }
        let res: Result<(), OdeError> = stepper.step(&mut sys, t_end);
        if let Err(e) = res {
            summary.outcome = Outcome::Failed;
            summary.error = Some(e.to_string());
            summary.end_time_s = t;
            break;
        }
        let (t_prev_step, t_new) = (
            Stepper::<ScaledSystem>::t_prev(&stepper),
            Stepper::<ScaledSystem>::t(&stepper),
        );
        yi.copy_from_slice(Stepper::<ScaledSystem>::y(&stepper));
        if yi.iter().any(|v| !v.is_finite()) {
            summary.outcome = Outcome::Failed;
            summary.error = Some(format!("non-finite state at t = {t_new} s"));
            summary.end_time_s = t_new;
            break;
        }
        eval_events(&mut sys, t_new, &yi, slack_seen, &mut g_new, &mut yp);

        // Earliest crossing among the events (from > 0 to <= 0).
        let mut first: Option<(usize, f64)> = None;
        for k in 0..N_EV {
            if g_prev[k] > 0.0 && g_new[k] <= 0.0 {
                let (a, b, ga) = (t_prev_step, t_new, g_prev[k]);
                let gb = g_new[k];
                let root = {
                    let mut f = |tt: f64| -> f64 {
                        Stepper::<ScaledSystem>::interpolate(&stepper, tt, &mut y_tmp);
                        let mut gg = [0.0; N_EV];
                        eval_events(&mut sys, tt, &y_tmp, slack_seen, &mut gg, &mut yp);
                        gg[k]
                    };
                    ode::root::illinois(&mut f, a, ga, b, gb, t_tol)
                };
                if first.map_or(true, |(_, tf)| root < tf) {
                    first = Some((k, root));
                }
            }
        }

        // Samples up to the event or the step end.
        let t_upto = first.map_or(t_new, |(_, tr)| tr);
        if let Some(tr) = traj.as_mut() {
            while next_sample <= t_upto {
                Stepper::<ScaledSystem>::interpolate(&stepper, next_sample, &mut y_tmp);
                let mut gg = [0.0; N_EV];
                eval_events(&mut sys, next_sample, &y_tmp, slack_seen, &mut gg, &mut yp);
                tr.push(RowKind::Sample, next_sample, &yp, &sys.out);
                next_sample += dt_sample;
            }
        }

        match first {
            None => {
                t = t_new;
                g_prev = g_new;
                eval_events(&mut sys, t, &yi, slack_seen, &mut g_prev, &mut yp);
                track(&mut summary, model, &yp, &sys.out);
                if t >= t_end {
                    terminal = Some((Outcome::Timeout, t));
                }
            }
            Some((k, tr)) => {
                Stepper::<ScaledSystem>::interpolate(&stepper, tr, &mut yi);
                t = tr;
                eval_events(&mut sys, t, &yi, slack_seen, &mut g_prev, &mut yp);
                track(&mut summary, model, &yp, &sys.out);
                match k {
                    EV_COMPLETE => {
                        summary.retrieval_time_s = Some(t);
                        terminal = Some((Outcome::Completed, t));
                    }
                    EV_SLACK => {
                        if summary.slack_time_s.is_none() {
                            summary.slack_time_s = Some(t);
                            summary.slack_length_m = Some(yp[0]);
                        }
                        slack_seen = true;
                        if p.events.stop_at_slack {
                            terminal = Some((Outcome::Slack, t));
                        }
                    }
                    EV_WRAP_A | EV_WRAP_B => terminal = Some((Outcome::Wrapup, t)),
                    _ => {
                        let kind = match k {
                            EV_IN => {
                                sys.latches.inplane = true;
                                summary.first_fire_inplane_s = Some(t);
                                RowKind::InplaneOn
                            }
                            EV_OUT => {
                                sys.latches.outofplane = true;
                                summary.first_fire_outofplane_s = Some(t);
                                RowKind::OutofplaneOn
                            }
                            _ => {
                                sys.latches.axial = Some((t, yp[0]));
                                summary.first_fire_axial_s = Some(t);
                                summary.axial_on_length_m = Some(yp[0]);
                                RowKind::AxialOn
                            }
                        };
                        eval_events(&mut sys, t, &yi, slack_seen, &mut g_prev, &mut yp);
                        if let Some(trj) = traj.as_mut() {
                            trj.push(kind, t, &yp, &sys.out);
                        }
                        stepper.reset(&mut sys, t, &yi);
                    }
                }
            }
        }
    }

    if let Some((outcome, tt)) = terminal {
        summary.outcome = outcome;
        summary.end_time_s = tt;
    }
    // Final state.
    let mut d = vec![0.0; n];
    sys.rhs(summary.end_time_s, &yi, &mut d);
    sys.to_physical(&yi, &mut yp);
    if let Some(tr) = traj.as_mut() {
        if summary.outcome != Outcome::Failed || yp.iter().all(|v| v.is_finite()) {
            tr.push(RowKind::End, summary.end_time_s, &yp, &sys.out);
        }
    }
    summary.final_length_m = yp[0];
    summary.impulse_inplane_n_s = yp[2 * nu + 6];
    summary.impulse_outofplane_n_s = yp[2 * nu + 7];
    summary.impulse_axial_n_s = yp[2 * nu + 8];
    summary.total_impulse_n_s =
        summary.impulse_inplane_n_s + summary.impulse_outofplane_n_s + summary.impulse_axial_n_s;
    let stats = Stepper::<ScaledSystem>::stats(&stepper);
    summary.steps = stats.steps;
    summary.rejected_steps = stats.rejected;
    summary.rhs_evals = sys.evals;
    if !summary.min_tension_n.is_finite() {
        summary.min_tension_n = f64::NAN;
    }
    (summary, traj)
}

fn track(s: &mut Summary, model: &Model, yp: &[f64], out: &Outputs) {
    let nu = model.nu;
    let tension = model.control_tension(out);
    if tension.is_finite() {
        s.min_tension_n = s.min_tension_n.min(tension);
    }
    s.max_abs_alpha_rad = s.max_abs_alpha_rad.max(yp[nu + 1].abs());
    s.max_abs_beta_rad = s.max_abs_beta_rad.max(yp[nu + 2].abs());
}
