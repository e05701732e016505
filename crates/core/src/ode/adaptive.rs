//! The one adaptive step driver shared by every one-step method: [`Adaptive<M>`] owns the
//! state, the step-size controller, the retry loop, the non-finite policy and the accessors;
//! a method ([`RkScheme`]) supplies only its stages, error estimate and dense output.
//!
//! # Policy (the same for every method)
//! * A step is accepted when the error norm is `<= 1` AND the scheme's `accept` (which may
//!   evaluate the first stage of the next step) succeeds; only then is the controller updated.
//! * A non-finite stage, solution or error estimate rejects the step and retries with a ten
//!   times smaller step. After [`MAX_NONFINITE_RETRIES`] such rejections in a row, or when the
//!   step size falls below `h_min` right after one, the step fails with
//!   [`OdeError::NonFinite`]; a finite rejection resets the count.
//! * A finite rejection shrinks h by the controller; after a rejection the next accepted step
//!   may not grow h.
//! * The step that reaches `t_stop` is clipped to end exactly there; if it was clipped from a
//!   larger proposal, that proposal is kept for the next step.

// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

use super::{OdeError, OdeSystem, Stats, Stepper, StepperOptions, Tolerances};

/// Consecutive non-finite rejections after which a step fails with `NonFinite`.
pub const MAX_NONFINITE_RETRIES: u32 = 10;

/// Parameters of the step-size controller (Hairer's DOPRI5/DOP853 controller with optional
/// Lund stabilisation), fixed per method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlParams {
    /// 1 / (order of the error estimate + 1).
    pub expo: f64,
    /// Lund stabilisation exponent (0 = plain I controller).
    pub beta: f64,
    /// Smallest step-size ratio per step.
    pub fac_min: f64,
    /// Largest step-size ratio per step.
    pub fac_max: f64,
    /// Step-size increases by a ratio in `[1, hold_below]` are suppressed (h kept), so that a
    /// method with per-step-size factorisations or matrix functions can reuse them (Hairer's
    /// RADAU5 does the same). 1 = never suppress.
    pub hold_below: f64,
    /// If non-zero, step sizes (other than a step clipped to `t_stop`) are rounded down to
    /// the grid 2^(k / step_grid) s, so that a method can cache per-step-size matrix functions
    /// for the few sizes in use.
    pub step_grid: u32,
    /// Hairer's IORD: the order in the error-per-step model `err ~ h^iord` used by the
    /// automatic first-step estimate.
    pub init_order: i32,
}

/// One attempted step as [`Adaptive`] hands it to a scheme.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    /// Start of the step [s].
    pub t: f64,
    /// Step size [s].
    pub h: f64,
    /// End of the step [s]: `t + h`, or exactly `t_stop` for the step clipped to reach it.
    pub t_new: f64,
    /// State at `t`.
    pub y: &'a [f64],
    /// Tolerances of the error norm.
    pub tol: Tolerances,
}

impl ControlParams {
    /// The controller of the split 4(3) methods (ARK4(3), ExpRK4(3)): exponent 1/4, no Lund
    /// stabilisation, step ratio in [0.2, 5], IORD 4, no hold and no step grid; each method
    /// overrides what it needs.
    pub const SPLIT_ORDER4: ControlParams = ControlParams {
        expo: 0.25,
        beta: 0.0,
        fac_min: 0.2,
        fac_max: 5.0,
        hold_below: 1.0,
        step_grid: 0,
        init_order: 4,
    };
}

/// The method-specific part of a one-step method: stages, error estimate, dense output.
/// [`Adaptive`] calls these in the order `start` (after each reset), then per attempt
/// `attempt` and, if the error is acceptable, `accept`.
pub trait RkScheme<S: OdeSystem + ?Sized> {
    /// Evaluates whatever the first step needs at (t, y) (at least f(t, y)) and makes the
    /// dense output the constant `y`. Counts its evaluations in `stats`. Returns false if any
    /// of it is non-finite.
    fn start(&mut self, sys: &mut S, t: f64, y: &[f64], stats: &mut Stats) -> bool;
    /// Writes f(t₀, y₀) as computed by the last `start` into `f0`.
    fn start_derivative(&self, f0: &mut [f64]);
    /// Evaluates the full right-hand side f(t, y) into `f` (for the first-step estimate; the
    /// driver counts it). By default the system's `rhs`.
    fn eval_full(&mut self, sys: &mut S, t: f64, y: &[f64], f: &mut [f64]) {
        sys.rhs(t, y, f);
    }
    /// Computes the step `at` into `y_new` and returns its error norm, or NaN if a stage,
    /// `y_new` or the error estimate is not finite.
    fn attempt(&mut self, sys: &mut S, at: &Step<'_>, y_new: &mut [f64], stats: &mut Stats) -> f64;
    /// Completes the acceptable step `at` to `y_new`: builds the dense output over
    /// [t, t_new] and prepares the next step's first stage. Returns false (the step is then
    /// rejected as non-finite) if a value it evaluates is not finite.
    fn accept(&mut self, sys: &mut S, at: &Step<'_>, y_new: &[f64], stats: &mut Stats) -> bool;
    /// Dense output at `theta` = (t − t_prev)/h of the last accepted step (extrapolates outside
    /// [0, 1]; after `start`, the constant starting state).
    fn interpolate(&self, theta: f64, out: &mut [f64]);
}

/// Constructors and fixed properties of a scheme (independent of the system type).
pub trait SchemeInfo {
    /// Allocates every buffer of the scheme for dimension `dim`.
    fn new(dim: usize) -> Self;
    /// The controller parameters.
    fn control() -> ControlParams;
}

/// A one-step method `M` under the shared adaptive step-size control. All buffers are allocated
/// in [`Adaptive::new`]; `reset`, `step` and `interpolate` never allocate.
#[derive(Clone, Debug)]
pub struct Adaptive<M> {
    n: usize,
    opts: StepperOptions,
    ctrl: Controller,
    hold_below: f64,
    step_grid: u32,
    init_order: i32,
    st: StepState,
    t: f64,
    t_prev: f64,
    h_acc: f64,
    y: Vec<f64>,
    y_new: Vec<f64>,
    /// Scratch of the first-step estimate: f(t₀, y₀) and f(t₀ + h, y₀ + h f₀).
    f0: Vec<f64>,
    f1: Vec<f64>,
    pub(super) scheme: M,
    stats: Stats,
}

impl<M: SchemeInfo> Adaptive<M> {
    /// Allocates a stepper for systems of dimension `dim`. Call [`Stepper::reset`] before
    /// stepping (a stepper that was never reset starts from t = 0, y = 0).
    pub fn new(dim: usize, opts: StepperOptions) -> Self {
        let c = M::control();
        Adaptive {
            n: dim,
            opts,
            ctrl: Controller::new(c.expo, c.beta, c.fac_min, c.fac_max),
            hold_below: c.hold_below,
            step_grid: c.step_grid,
            init_order: c.init_order,
            st: StepState::new(),
            t: 0.0,
            t_prev: 0.0,
            h_acc: 0.0,
            y: vec![0.0; dim],
            y_new: vec![0.0; dim],
            f0: vec![0.0; dim],
            f1: vec![0.0; dim],
            scheme: M::new(dim),
            stats: Stats::default(),
        }
    }
}

impl<M> Adaptive<M> {
    /// The options in use.
    pub fn options(&self) -> &StepperOptions {
        &self.opts
    }

    /// Size of the last accepted step (0 right after a reset).
    pub fn h_last(&self) -> f64 {
        self.h_acc
    }

    /// Proposed size of the next step.
    pub fn h_next(&self) -> f64 {
        self.st.h
    }

    /// Starts at the current (t, y): the scheme's first stage, the first step size, a fresh
    /// controller.
    fn start<S: OdeSystem + ?Sized>(&mut self, sys: &mut S)
    where
        M: RkScheme<S>,
    {
        self.start_with(sys, None);
    }

    /// [`Self::start`] with the first step `kept` (capped at `h_max`) when given, else
    /// `h_init` or the automatic estimate.
    fn start_with<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, kept: Option<f64>)
    where
        M: RkScheme<S>,
    {
        assert_eq!(
            sys.dim(),
            self.n,
            "system dimension differs from the stepper's"
        );
        let finite = self.scheme.start(sys, self.t, &self.y, &mut self.stats);
        self.st.bad_start = !finite || !all_finite(&self.y);
        self.st.h = match kept.or(self.opts.h_init) {
            Some(h) => h.min(self.opts.h_max),
            None if self.st.bad_start => 0.0,
            None => self.first_step(sys),
        };
        self.ctrl.reset();
        self.st.attempts = 0;
        self.st.last_rejected = false;
        self.st.initialized = true;
        self.t_prev = self.t;
        self.h_acc = 0.0;
    }

    /// Hairer's automatic first step (one extra evaluation of f).
    fn first_step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S) -> f64
    where
        M: RkScheme<S>,
    {
        self.stats.rhs_evals += 1;
        self.scheme.start_derivative(&mut self.f0);
        let scheme = &mut self.scheme;
        initial_step(
            sys,
            |sys, t, y, f| scheme.eval_full(sys, t, y, f),
            self.t,
            &self.y,
            &self.f0,
            self.init_order,
            &self.opts.tol,
            self.opts.h_max,
            &mut self.y_new,
            &mut self.f1,
        )
    }

    /// Takes the accepted step of size `h` (error norm `err`) ending at `t_new`.
    fn commit(&mut self, h: f64, t_new: f64, err: f64, last: bool) {
        let mut ratio = self.ctrl.accepted(err);
        if self.st.last_rejected {
            ratio = ratio.min(1.0);
        }
        if (1.0..=self.hold_below).contains(&ratio) {
            ratio = 1.0;
        }
        self.t_prev = self.t;
        self.t = t_new;
        self.h_acc = h;
        let proposal = h * ratio;
        self.st.h = if last && ratio >= 1.0 {
            proposal.max(self.st.h)
        } else {
            proposal
        };
        self.st.last_rejected = false;
        self.stats.steps += 1;
        std::mem::swap(&mut self.y, &mut self.y_new);
    }
}

impl<S: OdeSystem + ?Sized, M: RkScheme<S>> Stepper<S> for Adaptive<M> {
    fn reset(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        assert_eq!(y0.len(), self.n, "state length differs from the stepper's");
        self.t = t0;
        self.y.copy_from_slice(y0);
        self.start(sys);
    }

    fn restart(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        assert_eq!(y0.len(), self.n, "state length differs from the stepper's");
        let proposal = self.st.h;
        let kept =
            (self.stats.steps > 0 && proposal.is_finite() && proposal > 0.0).then_some(proposal);
        self.t = t0;
        self.y.copy_from_slice(y0);
        self.start_with(sys, kept);
    }

    fn step(&mut self, sys: &mut S, t_stop: f64) -> Result<(), OdeError> {
        if !self.st.initialized {
            self.start(sys);
        }
        if self.st.bad_start {
            return Err(OdeError::NonFinite { t: self.t });
        }
        if self.t >= t_stop {
            return Ok(());
        }
        let mut streak = 0u32;
        loop {
            let at = plan_attempt(
                self.st.h,
                &mut self.st.attempts,
                &self.opts,
                self.step_grid,
                self.t,
                t_stop,
                streak,
            )?;
            let h = at.h;
            let step = Step {
                t: self.t,
                h,
                t_new: if at.last { t_stop } else { self.t + h },
                y: &self.y,
                tol: self.opts.tol,
            };
            let err = self
                .scheme
                .attempt(sys, &step, &mut self.y_new, &mut self.stats);
            if err.is_finite()
                && err <= 1.0
                && self.scheme.accept(sys, &step, &self.y_new, &mut self.stats)
            {
                self.commit(h, step.t_new, err, at.last);
                return Ok(());
            }
            self.stats.rejected += 1;
            self.st.last_rejected = true;
            if err.is_finite() && err > 1.0 {
                streak = 0;
                self.st.h = h * self.ctrl.rejected(err);
            } else {
                streak += 1;
                if streak > MAX_NONFINITE_RETRIES {
                    return Err(OdeError::NonFinite { t: self.t });
                }
                self.st.h = 0.1 * h;
            }
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.h_acc;
        let theta = if h > 0.0 { (t - self.t_prev) / h } else { 0.0 };
        self.scheme.interpolate(theta, out);
    }
    fn stats(&self) -> Stats {
        self.stats
    }

    fn set_max_step(&mut self, h_max: f64) {
        self.opts.h_max = h_max;
    }

    fn set_step_budget(&mut self, max_steps: u64) {
        self.opts.max_steps = max_steps;
    }
}

// ---------------------------------------------------------------------------------------------
// Shared numerics.
// ---------------------------------------------------------------------------------------------

/// True when every element is finite.
pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Hairer's RMS error norm of the error estimate `err` of the step from `y0` to `y1`, against
/// the weights [`Tolerances::scale`]; NaN when `y1` or `err` is not finite (the driver then
/// rejects the step as non-finite).
pub(super) fn checked_error_norm<S: OdeSystem + ?Sized>(
    sys: &S,
    err: &[f64],
    y0: &[f64],
    y1: &[f64],
    tol: &Tolerances,
) -> f64 {
    if !(all_finite(y1) && all_finite(err)) {
        return f64::NAN;
    }
    let mut s = 0.0;
    for i in 0..err.len() {
        let r = err[i] / tol.scale(sys, i, y0[i], y1[i]);
        s += r * r;
    }
    (s / err.len().max(1) as f64).sqrt()
}

/// Makes a dense-output buffer (the starting state followed by the coefficient vectors) the
/// constant `y`: what every scheme interpolates between `start` and the first step.
pub(super) fn constant_dense(dense: &mut [f64], y: &[f64]) {
    dense[..y.len()].copy_from_slice(y);
    dense[y.len()..].fill(0.0);
}

/// The `start` of an explicit FSAL method: `k1` = f(t, y) (one counted evaluation), the dense
/// output `dense` the constant `y`. Returns false if `k1` is not finite.
pub(super) fn start_explicit<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    k1: &mut [f64],
    dense: &mut [f64],
    stats: &mut Stats,
) -> bool {
    sys.rhs(t, y, k1);
    stats.rhs_evals += 1;
    constant_dense(dense, y);
    all_finite(k1)
}

/// Splits `v` into `K` consecutive blocks of length `n` (the last takes the rest).
#[inline]
pub(super) fn blocks_mut<const K: usize>(v: &mut [f64], n: usize) -> [&mut [f64]; K] {
    let mut rest = v;
    std::array::from_fn(|i| {
        let tail = std::mem::take(&mut rest);
        let at = if i + 1 == K { tail.len() } else { n };
        let (block, tail) = tail.split_at_mut(at);
        rest = tail;
        block
    })
}

/// `out = a x` for a row-major square `a` of the size of `x`.
pub(super) fn matvec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (i, o) in out.iter_mut().enumerate() {
        let row = &a[i * n..(i + 1) * n];
        *o = row.iter().zip(x).map(|(r, v)| r * v).sum();
    }
}

/// `f += a x` for a row-major square `a` of the size of `x` (each product summed before it
/// is added): f(t, y) = A y + N(t, y) of a split system from N in `f`.
pub(super) fn add_matvec(a: &[f64], x: &[f64], f: &mut [f64]) {
    let n = x.len();
    for (i, o) in f.iter_mut().enumerate() {
        let row = &a[i * n..(i + 1) * n];
        *o += row.iter().zip(x).map(|(r, v)| r * v).sum::<f64>();
    }
}

/// Hairer's starting step size (HNI / `hinit` of DOPRI5/DOP853), with RMS norms.
/// `iord` is Hairer's IORD, the order used in the error-per-step model `err ~ h^iord` (5 for
/// DOPRI5, 8 for DOP853, 4 for ARK4(3)). Uses one evaluation of `f`. `y1`, `f1` are scratch.
#[allow(clippy::too_many_arguments)]
fn initial_step<S: OdeSystem + ?Sized>(
    sys: &mut S,
    mut f: impl FnMut(&mut S, f64, &[f64], &mut [f64]),
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    iord: i32,
    tol: &Tolerances,
    h_max: f64,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64 {
    let n = y0.len().max(1) as f64;
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..y0.len() {
        let sk = tol.scale(sys, i, y0[i], y0[i]);
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    dnf = (dnf / n).sqrt();
    dny = (dny / n).sqrt();
    let mut h = if dnf <= 1e-5 || dny <= 1e-5 {
        1e-6
    } else {
        0.01 * dny / dnf
    };
    h = h.min(h_max);
    for i in 0..y0.len() {
        y1[i] = y0[i] + h * f0[i];
    }
    f(sys, t0 + h, y1, f1);
    let mut der2 = 0.0;
    for i in 0..y0.len() {
        let sk = tol.scale(sys, i, y0[i], y0[i]);
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    der2 = (der2 / n).sqrt() / h;
    let der12 = der2.max(dnf);
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / iord as f64)
    };
    let h = (100.0 * h).min(h1).min(h_max);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        1e-6_f64.min(h_max)
    }
}

/// Step-size controller of Hairer's DOPRI5/DOP853 (optionally PI/Lund-stabilised).
#[derive(Clone, Debug)]
struct Controller {
    safety: f64,
    fac_min: f64,
    fac_max: f64,
    /// 1 / (order of the error estimate + 1).
    expo: f64,
    /// Lund stabilisation exponent (0 = plain I controller).
    beta: f64,
    err_old: f64,
}

impl Controller {
    fn new(expo: f64, beta: f64, fac_min: f64, fac_max: f64) -> Self {
        Controller {
            safety: 0.9,
            fac_min,
            fac_max,
            expo,
            beta,
            err_old: 1e-4,
        }
    }
    fn reset(&mut self) {
        self.err_old = 1e-4;
    }
    /// Ratio h_new / h after an accepted step with error norm `err <= 1`.
    fn accepted(&mut self, err: f64) -> f64 {
        let fac11 = err.powf(self.expo - 0.75 * self.beta);
        let fac = fac11 / self.err_old.powf(self.beta) / self.safety;
        self.err_old = err.max(1e-4);
        let r = 1.0 / fac;
        if r.is_nan() {
            1.0
        } else {
            r.clamp(self.fac_min, self.fac_max)
        }
    }
    /// Ratio h_new / h after a rejected step with error norm `err > 1`.
    fn rejected(&self, err: f64) -> f64 {
        let fac11 = err.powf(self.expo - 0.75 * self.beta);
        (self.safety / fac11).clamp(self.fac_min, 1.0)
    }
}

/// Step-size bookkeeping of the retry loop.
#[derive(Clone, Debug)]
struct StepState {
    /// Proposed size of the next step.
    h: f64,
    /// Attempts since the last reset.
    attempts: u64,
    /// The last attempt was rejected.
    last_rejected: bool,
    /// The initial state or derivative was non-finite.
    bad_start: bool,
    /// `reset` has been called.
    initialized: bool,
}

impl StepState {
    fn new() -> Self {
        StepState {
            h: 0.0,
            attempts: 0,
            last_rejected: false,
            bad_start: false,
            initialized: false,
        }
    }
}

/// Outcome of choosing the size of the next attempt.
pub(super) struct Attempt {
    /// Size of the attempt.
    pub(super) h: f64,
    /// Clipped to end exactly at `t_stop`.
    pub(super) last: bool,
}

/// The largest 2^(k / grid) (k an integer) not above h > 0.
fn round_down_to_grid(h: f64, grid: u32) -> f64 {
    let g = grid as f64;
    let q = 2f64.powf((h.log2() * g).floor() / g);
    // Guard against powf rounding up past h.
    if q > h {
        2f64.powf(((h.log2() * g).floor() - 1.0) / g)
    } else {
        q
    }
}

/// Chooses the next attempt's step size from the proposed `h` (at most `h_max`, rounded down
/// to the 2^(k/grid) grid unless 0, clipped to end at `t_stop`), counting it in `attempts`, or
/// fails (budget spent, step too small). Every stepper's retry loop uses it (the Runge–Kutta
/// driver and Adams), so they share one budget and one too-small policy.
pub(super) fn plan_attempt(
    h_proposed: f64,
    attempts: &mut u64,
    opts: &StepperOptions,
    grid: u32,
    t: f64,
    t_stop: f64,
    nonfinite_streak: u32,
) -> Result<Attempt, OdeError> {
    if *attempts >= opts.max_steps {
        return Err(OdeError::TooManySteps {
            t,
            max_steps: opts.max_steps,
        });
    }
    let mut h = h_proposed.min(opts.h_max);
    let last = t + 1.01 * h >= t_stop;
    if grid > 0 && !last && h > 0.0 {
        h = round_down_to_grid(h, grid);
    }
    if last {
        h = t_stop - t;
    } else if h < opts.h_min || h <= 16.0 * f64::EPSILON * t.abs() || h.is_nan() {
        return Err(if nonfinite_streak > 0 {
            OdeError::NonFinite { t }
        } else {
            OdeError::StepSizeTooSmall { t, h }
        });
    }
    *attempts += 1;
    Ok(Attempt { h, last })
}
