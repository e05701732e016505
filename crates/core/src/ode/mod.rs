//! ODE integrators for `tether`: the system traits ([`OdeSystem`], [`SplitSystem`]), the
//! one-step [`Stepper`] interface with dense output, the one adaptive step driver
//! ([`Adaptive`], in `adaptive.rs`) and the methods it drives ([`Dopri5`], [`Dop853`], the IMEX
//! [`Ark436`], the exponential [`ExpRk43`] with the φ-functions of `phi.rs`; each method file
//! holds only its tableau, stages, error estimate and dense output), and an event-locating
//! driver ([`solve_until`] with the preallocated
//! [`EventLocator`]).
//!
//! # Conventions
//! * Integration runs forward in time only (`t_stop > t`).
//! * The error norm is Hairer's RMS norm
//!   `sqrt(mean_i (err_i / (atol + rtol * m_i))^2)`; a step is accepted when it is `<= 1`.
//!   The magnitude `m_i` is the system's [`OdeSystem::tolerance_magnitude`] of the component
//!   at both ends of the step, by default `max(|y_i|, |y_new_i|)`; a system whose events
//!   measure a component from an offset (the tether end at ℓ = L) narrows it there. Every
//!   method, its first-step estimate and its controller read it through
//!   [`Tolerances::scale`], the one place the weights are formed.
//! * Every buffer is allocated in the constructors (`Dopri5::new`, `Dop853::new`,
//!   `Ark436::new`, `ExpRk43::new`, `EventLocator::new`). `reset`, `step`, `interpolate` and
//!   `solve_until` never allocate.
//! * Numerical failure is reported as an [`OdeError`], never as a panic. Panics are reserved for
//!   programming errors (a state slice whose length differs from the stepper's dimension).
//! * A step that produces a non-finite stage, solution or error estimate is rejected and
//!   retried with a ten times smaller step; after 10 such retries in a row, or when the step
//!   size underflows right after such a rejection, [`OdeError::NonFinite`] is returned (one
//!   policy for every method, in [`Adaptive`]).

// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

pub mod adams;
pub mod adaptive;
pub mod ark;
pub mod dop853;
pub mod dopri5;
pub mod events;
pub mod exprk;
pub(crate) mod kernels;
pub mod phi;
pub mod root;
pub mod test_problems;

pub use adaptive::Adaptive;
pub use ark::Ark436;
pub use dop853::Dop853;
pub use dopri5::Dopri5;
pub use events::{solve_until, Direction, EventHandler, EventLocator, Probe, StepSpan, StopReason};
pub use exprk::ExpRk43;

/// A first-order system y' = f(t, y). `&mut self` so systems may keep scratch buffers and counters.
pub trait OdeSystem {
    /// Dimension of the state vector.
    fn dim(&self) -> usize;
    /// Writes f(t, y) into `dydt` (both slices have length `dim()`).
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]);
    /// The magnitude against which the relative tolerance weighs component `i` over a step
    /// from `y0` to `y1` (the values of that component at its two ends): by default
    /// `max(|y0|, |y1|)`, Hairer's choice. A system overrides it for a component whose
    /// absolute error matters relative to some other reference than zero.
    #[inline]
    fn tolerance_magnitude(&self, i: usize, y0: f64, y1: f64) -> f64 {
        let _ = i;
        y0.abs().max(y1.abs())
    }
}

/// A system split as y' = A y + N(t, y) with A CONSTANT (dim x dim, row-major), for IMEX methods.
pub trait SplitSystem: OdeSystem {
    /// Writes the constant linear part A (row-major, dim*dim). Called once per reset.
    fn linear_part(&self, a: &mut [f64]);
    /// N(t, y) = f(t, y) - A y. Implementations may compute it more cheaply than rhs - A y.
    fn nonlinear(&mut self, t: f64, y: &[f64], out: &mut [f64]);
}

/// Mixed absolute/relative tolerances, applied per component.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (in the state's units).
    pub atol: f64,
}

impl Tolerances {
    /// The error weight `atol + rtol * m` of component `i` over a step from `y0` to `y1`, with
    /// `m` the system's [`OdeSystem::tolerance_magnitude`]; a first-step estimate passes the
    /// starting value twice.
    #[inline]
    pub fn scale<S: OdeSystem + ?Sized>(&self, sys: &S, i: usize, y0: f64, y1: f64) -> f64 {
        self.atol + self.rtol * sys.tolerance_magnitude(i, y0, y1)
    }
}

impl Default for Tolerances {
    /// `rtol = 1e-6`, `atol = 1e-9`.
    fn default() -> Self {
        Tolerances {
            rtol: 1e-6,
            atol: 1e-9,
        }
    }
}

/// Options common to all steppers.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepperOptions {
    /// Local error tolerances.
    pub tol: Tolerances,
    /// First step size after each `reset`; `None` selects it by Hairer's algorithm (one extra
    /// RHS evaluation per reset).
    pub h_init: Option<f64>,
    /// Largest step size (s). `f64::INFINITY` for no limit.
    pub h_max: f64,
    /// Smallest step size (s); a step that would need to be smaller (other than the last step
    /// clipped to `t_stop`) fails with [`OdeError::StepSizeTooSmall`]. A floor of
    /// `16 * EPSILON * |t|` always applies.
    pub h_min: f64,
    /// Largest number of step attempts (accepted + rejected) since the last `reset`.
    pub max_steps: u64,
}

impl Default for StepperOptions {
    /// Default tolerances, automatic first step, no step bounds, 10^7 steps per reset.
    fn default() -> Self {
        StepperOptions {
            tol: Tolerances::default(),
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            max_steps: 10_000_000,
        }
    }
}

impl StepperOptions {
    /// Default options with `rtol` and `atol` set.
    pub fn with_tol(rtol: f64, atol: f64) -> Self {
        StepperOptions {
            tol: Tolerances { rtol, atol },
            ..Default::default()
        }
    }
}

/// Work counters, cumulative since the stepper's construction (not cleared by `reset`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts.
    pub rejected: u64,
    /// Right-hand-side evaluations: calls of `OdeSystem::rhs` for the explicit methods, calls of
    /// `SplitSystem::nonlinear` for [`Ark436`] and [`ExpRk43`] (for the latter including the
    /// difference Jacobian at each reset). Includes those done by `reset` (initial
    /// derivative and the automatic first-step estimate).
    pub rhs_evals: u64,
    /// LU factorisations of `I - h*gamma*A` (only [`Ark436`]; 0 otherwise).
    pub lu_decomps: u64,
    /// Computations of the φ-functions of A for a new step size (only [`ExpRk43`]; 0
    /// otherwise).
    pub matrix_functions: u64,
}

/// Failures of an integration.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum OdeError {
    /// The step size fell below `h_min` (or below the floating-point resolution of `t`).
    #[error("step size {h:e} s too small at t = {t} s")]
    StepSizeTooSmall {
        /// Time where the step was attempted.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The state or its derivative contains NaN or infinity.
    #[error("non-finite state or derivative at t = {t} s")]
    NonFinite {
        /// Time of the last finite state.
        t: f64,
    },
    /// `max_steps` step attempts since the last reset were exhausted.
    #[error("more than {max_steps} steps before t = {t} s")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit that was hit.
        max_steps: u64,
    },
}

/// One-step integrator with dense output. All buffers allocated in `new`; `step` and `interpolate` never allocate.
pub trait Stepper<S: OdeSystem + ?Sized> {
    /// (Re)starts at `t0`, `y0` (used after a latching switch): evaluates the initial
    /// derivative, chooses the first step and forgets the step-size history. A non-finite `y0`
    /// or initial derivative makes the next `step` return [`OdeError::NonFinite`].
    ///
    /// # Panics
    /// If `y0.len()` or `sys.dim()` differs from the stepper's dimension.
    fn reset(&mut self, sys: &mut S, t0: f64, y0: &[f64]);
    /// [`Self::reset`] for a restart inside a run (after a latching switch), whose first step
    /// is the size the step-size controller proposed last (at most `h_max`) instead of a new
    /// estimate: the time scale the steps must follow is the same on both sides of a switch,
    /// and an estimate from the derivative alone starts a method whose steps the stiff modes
    /// do not limit (exprk43: 0.005–0.04 s against 20–60 s) some seven steps and seven matrix
    /// functions below it. A step that is too large is rejected and shrunk as any other. With
    /// no accepted step since construction, or for a method whose order restarts too (Adams),
    /// the same as `reset`.
    fn restart(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        self.reset(sys, t0, y0);
    }
    /// Advance by one ACCEPTED step (retrying rejected ones internally) without passing t_stop.
    /// Returns Err on failure. The step that reaches `t_stop` ends exactly at `t_stop`. If
    /// `t() >= t_stop` already, returns `Ok(())` without stepping.
    fn step(&mut self, sys: &mut S, t_stop: f64) -> Result<(), OdeError>;
    /// End of last accepted step.
    fn t(&self) -> f64;
    /// Start of last accepted step (equals `t()` right after `reset`).
    fn t_prev(&self) -> f64;
    /// State at `t()`.
    fn y(&self) -> &[f64];
    /// Dense output anywhere in [t_prev, t]; order as high as the method allows.
    /// (Outside that interval the polynomial is extrapolated.)
    fn interpolate(&self, t: f64, out: &mut [f64]);
    /// Cumulative since construction (not reset by reset()), so a driver can sum work across restarts.
    fn stats(&self) -> Stats;
    /// Replaces [`StepperOptions::h_max`] (s) for the steps from here on, the first step
    /// estimate of the next `reset` included: a driver whose restarts change the time scale
    /// the steps must resolve sets it before each `reset`.
    fn set_max_step(&mut self, h_max: f64);
    /// Replaces [`StepperOptions::max_steps`], the attempts allowed after the next `reset`: a
    /// driver whose budget covers a whole run of restarts sets what is left of it before each.
    fn set_step_budget(&mut self, max_steps: u64);
}

/// Choice of integration method (for configuration files).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Dormand–Prince 5(4), explicit, FSAL, 4th-order dense output ([`Dopri5`]). 6 RHS
    /// evaluations per step.
    Dopri5,
    /// Hairer's DOP853: explicit order 8 with a 5(3) error estimate and 7th-order dense output
    /// ([`Dop853`]). 12 RHS evaluations per step plus 3 for dense output.
    Dop853,
    /// Kennedy–Carpenter ARK4(3)6L\[2\]SA IMEX additive Runge–Kutta ([`Ark436`]): the linear part
    /// `A y` of a [`SplitSystem`] is treated implicitly (L-stable ESDIRK), the rest explicitly.
    /// 6 evaluations of `N` and 5 linear solves per step.
    Ark436,
    /// Hochbruck–Ostermann exponential Runge–Kutta 4(3) ([`ExpRk43`]): the linear part `A y`
    /// of a [`SplitSystem`] is integrated exactly through its φ-functions, `N` explicitly in
    /// five stages; step sizes follow the variation of `N`, not the eigenvalues of A.
    /// 5 evaluations of `N` per step.
    #[serde(rename = "exprk43")]
    ExpRk43,
    /// Shampine–Gordon variable-step, variable-order Adams–Bashforth–Moulton PECE, orders
    /// 1–12 ([`adams::Adams`]), restarting at order 1 after each reset. 2 RHS evaluations per
    /// step.
    Adams,
}

/// Any of the steppers, chosen at run time from a [`Method`]. Implements [`Stepper`] for
/// [`SplitSystem`]s (the explicit methods then just call `rhs`).
// One stepper per run: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyStepper {
    /// See [`Dopri5`].
    Dopri5(Dopri5),
    /// See [`Dop853`].
    Dop853(Dop853),
    /// See [`Ark436`].
    Ark436(Ark436),
    /// See [`ExpRk43`].
    ExpRk43(ExpRk43),
    /// See [`adams::Adams`].
    Adams(adams::Adams),
}

impl AnyStepper {
    /// Allocates the stepper selected by `method` for systems of dimension `dim`.
    pub fn new(method: Method, dim: usize, opts: StepperOptions) -> Self {
        match method {
            Method::Dopri5 => AnyStepper::Dopri5(Dopri5::new(dim, opts)),
            Method::Dop853 => AnyStepper::Dop853(Dop853::new(dim, opts)),
            Method::Ark436 => AnyStepper::Ark436(Ark436::new(dim, opts)),
            Method::ExpRk43 => AnyStepper::ExpRk43(ExpRk43::new(dim, opts)),
            Method::Adams => AnyStepper::Adams(adams::Adams::new(dim, opts)),
        }
    }
}

macro_rules! any_dispatch {
    ($self:ident, $s:ident => $e:expr) => {
        match $self {
            AnyStepper::Dopri5($s) => $e,
            AnyStepper::Dop853($s) => $e,
            AnyStepper::Ark436($s) => $e,
            AnyStepper::ExpRk43($s) => $e,
            AnyStepper::Adams($s) => $e,
        }
    };
}

impl<S: SplitSystem + ?Sized> Stepper<S> for AnyStepper {
    fn reset(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        any_dispatch!(self, s => s.reset(sys, t0, y0))
    }
    fn restart(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        any_dispatch!(self, s => s.restart(sys, t0, y0))
    }
    fn step(&mut self, sys: &mut S, t_stop: f64) -> Result<(), OdeError> {
        any_dispatch!(self, s => s.step(sys, t_stop))
    }
    fn t(&self) -> f64 {
        any_dispatch!(self, s => <_ as Stepper<S>>::t(s))
    }
    fn t_prev(&self) -> f64 {
        any_dispatch!(self, s => <_ as Stepper<S>>::t_prev(s))
    }
    fn y(&self) -> &[f64] {
        any_dispatch!(self, s => <_ as Stepper<S>>::y(s))
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) {
        any_dispatch!(self, s => <_ as Stepper<S>>::interpolate(s, t, out))
    }
    fn stats(&self) -> Stats {
        any_dispatch!(self, s => <_ as Stepper<S>>::stats(s))
    }
    fn set_max_step(&mut self, h_max: f64) {
        any_dispatch!(self, s => <_ as Stepper<S>>::set_max_step(s, h_max))
    }
    fn set_step_budget(&mut self, max_steps: u64) {
        any_dispatch!(self, s => <_ as Stepper<S>>::set_step_budget(s, max_steps))
    }
}

// ---------------------------------------------------------------------------------------------
// Event location: in `events.rs`.
// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::test_problems::*;
    use super::*;
    use std::f64::consts::PI;

    fn opts(tol: f64) -> StepperOptions {
        StepperOptions::with_tol(tol, tol)
    }

    /// Runs `f` for a stepper of each method on a split harmonic oscillator.
    fn for_each_method(tol: f64, mut f: impl FnMut(Method, &mut AnyStepper)) {
        for m in [Method::Dopri5, Method::Dop853, Method::Ark436] {
            let mut st = AnyStepper::new(m, 2, opts(tol));
            f(m, &mut st);
        }
    }

    /// An oscillator x = c + cos t about a large offset c = 10⁴, with x's tolerance magnitude
    /// either the default max(|y₀|, |y₁|) (≈ 10⁴) or 1 (what a system that measures x from c
    /// would give, as `ScaledSystem` does for the length near the tether end); the velocity's
    /// is 10⁴ in both, so that only x's weight limits the steps.
    struct Offset {
        osc: SplitOscillator,
        magnitude: Option<f64>,
    }

    const OFFSET: f64 = 1e4;

    impl OdeSystem for Offset {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
            let x = [y[0] - OFFSET, y[1]];
            self.osc.rhs(t, &x, dydt);
        }
        fn tolerance_magnitude(&self, i: usize, y0: f64, y1: f64) -> f64 {
            match (i, self.magnitude) {
                (0, Some(m)) => m,
                (0, None) => y0.abs().max(y1.abs()),
                _ => OFFSET,
            }
        }
    }

    impl SplitSystem for Offset {
        fn linear_part(&self, a: &mut [f64]) {
            a.fill(0.0);
        }
        fn nonlinear(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
            self.rhs(t, y, out);
        }
    }

    /// Every method, the adaptive Runge–Kutta schemes and Adams.
    const ALL_METHODS: [Method; 5] = [
        Method::Dopri5,
        Method::Dop853,
        Method::Ark436,
        Method::ExpRk43,
        Method::Adams,
    ];

    /// Resets `st` at (`t0`, `y0`) and steps to `t1`; returns the state there and the longest
    /// step taken.
    fn longest_step(
        st: &mut AnyStepper,
        sys: &mut SplitOscillator,
        (t0, y0): (f64, &[f64]),
        t1: f64,
    ) -> (Vec<f64>, f64) {
        st.reset(sys, t0, y0);
        let mut longest: f64 = 0.0;
        while Stepper::<SplitOscillator>::t(st) < t1 {
            st.step(sys, t1).unwrap();
            let h = Stepper::<SplitOscillator>::t(st) - Stepper::<SplitOscillator>::t_prev(st);
            longest = longest.max(h);
        }
        (Stepper::<SplitOscillator>::y(st).to_vec(), longest)
    }

    #[test]
    fn every_method_keeps_to_a_largest_step_set_before_a_reset() {
        // At rtol 1e-3 on the oscillator the methods step about 0.3–2 (ExpRk43 treats it
        // exactly and would take one step to t = 20). A limit of 0.1 set before the reset must
        // bound every step after it, the first step estimate included; lifting it again must
        // let the steps grow past it.
        for m in ALL_METHODS {
            let mut sys = SplitOscillator::new(1.0, 0.5);
            let mut st = AnyStepper::new(m, 2, StepperOptions::with_tol(1e-3, 1e-6));
            let y0 = sys.y0();
            Stepper::<SplitOscillator>::set_max_step(&mut st, 0.1);
            let (y, longest) = longest_step(&mut st, &mut sys, (0.0, &y0), 5.0);
            // (t − t_prev rounds: 1e-12 of slack.)
            assert!(longest <= 0.1 + 1e-12, "{m:?}: a step of {longest}");
            assert!(
                longest > 0.05,
                "{m:?}: the limit was not reached ({longest})"
            );
            Stepper::<SplitOscillator>::set_max_step(&mut st, f64::INFINITY);
            let (_, longest) = longest_step(&mut st, &mut sys, (5.0, &y), 20.0);
            assert!(
                longest > 0.2,
                "{m:?}: the lifted limit still binds ({longest})"
            );
        }
    }

    #[test]
    fn a_restart_takes_the_step_the_run_would_have_taken_next() {
        // After five steps, a copy of the stepper steps on while the original restarts at
        // the same point: the one-step methods' first step after the restart must be the
        // copy's next step (the controller's proposal), and with a largest step set before
        // the restart, that limit; Adams, whose order restarts at 1, must start as a reset
        // does.
        for m in ALL_METHODS {
            let mut sys = SplitOscillator::new(1.0, 0.5);
            let mut st = AnyStepper::new(m, 2, StepperOptions::with_tol(1e-6, 1e-9));
            let y0 = sys.y0();
            st.reset(&mut sys, 0.0, &y0);
            for _ in 0..5 {
                st.step(&mut sys, 100.0).unwrap();
            }
            let t = Stepper::<SplitOscillator>::t(&st);
            let y = Stepper::<SplitOscillator>::y(&st).to_vec();
            let first_step = |mut s: AnyStepper, sys: &mut SplitOscillator, how: &str| {
                match how {
                    "restart" => s.restart(sys, t, &y),
                    "reset" => s.reset(sys, t, &y),
                    _ => {}
                }
                s.step(sys, 100.0).unwrap();
                Stepper::<SplitOscillator>::t(&s) - t
            };
            let next = first_step(st.clone(), &mut sys, "on");
            let restarted = first_step(st.clone(), &mut sys, "restart");
            let reset = first_step(st.clone(), &mut sys, "reset");
            if m == Method::Adams {
                assert_eq!(restarted, reset, "{m:?}");
            } else {
                assert_eq!(restarted, next, "{m:?}");
                assert_ne!(reset, next, "{m:?}: the test cannot tell the two apart");
                let mut capped = st.clone();
                Stepper::<SplitOscillator>::set_max_step(&mut capped, 0.25 * next);
                let h = first_step(capped, &mut sys, "restart");
                // (t + h) − t rounds h by up to an ulp of t.
                assert!(
                    (h - 0.25 * next).abs() < 1e-12,
                    "{m:?}: {h} against {next} / 4"
                );
            }
        }
    }

    #[test]
    fn every_method_weighs_the_error_by_the_systems_tolerance_magnitude() {
        // At rtol 1e-6 the default weight of x is ~1e-2 (rtol·10⁴), the system's magnitude 1
        // makes it 1e-6. Each method (error norm, first step, Adams' order estimates) must
        // read it: more steps and a smaller error at t = 20 (a method that ignored it would
        // take the same steps).
        for m in ALL_METHODS {
            let run = |magnitude: Option<f64>| {
                let mut sys = Offset {
                    osc: SplitOscillator::new(1.0, 0.5),
                    magnitude,
                };
                let mut st = AnyStepper::new(m, 2, StepperOptions::with_tol(1e-6, 1e-9));
                let y0 = sys.osc.y0();
                st.reset(&mut sys, 0.0, &[y0[0] + OFFSET, y0[1]]);
                while Stepper::<Offset>::t(&st) < 20.0 {
                    st.step(&mut sys, 20.0).unwrap();
                }
                let mut exact = [0.0; 2];
                sys.osc.exact(20.0, &mut exact);
                let err = (Stepper::<Offset>::y(&st)[0] - OFFSET - exact[0]).abs();
                (Stepper::<Offset>::stats(&st).steps, err)
            };
            let ((n_default, e_default), (n_narrow, e_narrow)) = (run(None), run(Some(1.0)));
            assert!(
                n_narrow > 2 * n_default,
                "{m:?}: steps {n_narrow} vs {n_default}"
            );
            assert!(
                e_narrow < 1e-2 * e_default,
                "{m:?}: error {e_narrow:e} vs {e_default:e}"
            );
        }
    }

    #[test]
    fn event_oscillator_zero_crossings_to_1e_9() {
        // x = cos t crosses zero falling at pi/2 and rising at 3 pi/2 (exact).
        for_each_method(1e-10, |m, st| {
            let mut sys = SplitOscillator::new(1.0, 0.5);
            let mut loc = EventLocator::new(2, 2);
            let init = sys.y0();
            st.reset(&mut sys, 0.0, &init);
            let dirs = [Direction::Falling, Direction::Rising];
            let ev = |_: &mut SplitOscillator, _t: f64, y: &[f64], g: &mut [f64]| {
                g[0] = y[0];
                g[1] = y[0];
            };
            let r = solve_until(st, &mut sys, 10.0, &dirs, 1e-12, ev, &mut loc).unwrap();
            let StopReason::RootFound { index, t } = r else {
                panic!("{m:?}: no root")
            };
            assert_eq!(index, 0);
            assert!((t - PI / 2.0).abs() < 1e-9, "{m:?}: {t}");
            // Far side: x(t) <= 0 at the returned time.
            let mut y = [0.0; 2];
            Stepper::<SplitOscillator>::interpolate(st, t, &mut y);
            assert!(y[0] <= 0.0, "{m:?}");
            st.reset(&mut sys, t, &y);
            let r = solve_until(st, &mut sys, 10.0, &dirs, 1e-12, ev, &mut loc).unwrap();
            let StopReason::RootFound { index, t } = r else {
                panic!("{m:?}: no second root")
            };
            assert_eq!(index, 1);
            assert!((t - 1.5 * PI).abs() < 1e-9, "{m:?}: {t}");
        });
    }

    #[test]
    fn event_free_fall_ground_impact() {
        // y = h0 - g t^2/2 = 0 at t = sqrt(2 h0 / g) (exact); h0 = 100 m, g = 9.81 m/s^2.
        let mut sys = FreeFall::new(9.81, 100.0);
        let t_exact = sys.impact_time();
        let mut st = Dop853::new(2, opts(1e-8));
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let mut loc = EventLocator::new(2, 1);
        let r = solve_until(
            &mut st,
            &mut sys,
            100.0,
            &[Direction::Falling],
            1e-11,
            |_: &mut FreeFall, _t: f64, y: &[f64], g: &mut [f64]| g[0] = y[0],
            &mut loc,
        )
        .unwrap();
        match r {
            StopReason::RootFound { index: 0, t } => {
                assert!((t - t_exact).abs() < 1e-9, "{t} vs {t_exact}");
                assert!(t >= t_exact - 1e-12, "returned before the crossing");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn event_resume_without_reset_finds_next_root_in_same_step() {
        // With h_max = 3 and tolerance 1e-3, x = cos t crosses 0.5 (t = pi/3) and 0
        // (t = pi/2) inside one step; both must be reported, in order.
        let mut sys = HarmonicOscillator::new(1.0);
        let mut o = opts(1e-10);
        o.h_init = Some(3.0);
        o.h_max = 3.0;
        o.tol = Tolerances {
            rtol: 1e-3,
            atol: 1e-3,
        };
        let mut st = Dop853::new(2, o);
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let mut loc = EventLocator::new(2, 2);
        let dirs = [Direction::Falling, Direction::Falling];
        let ev = |_: &mut HarmonicOscillator, _t: f64, y: &[f64], g: &mut [f64]| {
            g[0] = y[0] - 0.5;
            g[1] = y[0];
        };
        let r1 = solve_until(&mut st, &mut sys, 10.0, &dirs, 1e-12, ev, &mut loc).unwrap();
        let steps_after_first = Stepper::<HarmonicOscillator>::stats(&st).steps;
        let r2 = solve_until(&mut st, &mut sys, 10.0, &dirs, 1e-12, ev, &mut loc).unwrap();
        assert_eq!(
            Stepper::<HarmonicOscillator>::stats(&st).steps,
            steps_after_first,
            "both roots in one step"
        );
        let (StopReason::RootFound { index: 0, t: t1 }, StopReason::RootFound { index: 1, t: t2 }) =
            (r1, r2)
        else {
            panic!("{r1:?} {r2:?}")
        };
        // Dense-output error at tol 1e-3 on 3 s steps limits accuracy (measured ~2e-3 s);
        // 1e-2 s is still far below the 0.52 s gap between the two roots.
        assert!((t1 - PI / 3.0).abs() < 1e-2, "{t1}");
        assert!((t2 - PI / 2.0).abs() < 1e-2, "{t2}");
        assert!(t1 < t2);
        let r3 = solve_until(&mut st, &mut sys, 1.0 * PI, &dirs, 1e-12, ev, &mut loc).unwrap();
        assert_eq!(r3, StopReason::TstopReached);
        assert_eq!(Stepper::<HarmonicOscillator>::t(&st), PI);
    }

    #[test]
    fn tstop_reached_exactly_and_reset_mid_run_continues() {
        // Stop at t = 2, reset there from the stepper's own state, continue to 10 periods;
        // the result must still match cos/sin to the tolerance-level error of an uninterrupted run.
        for_each_method(1e-9, |m, st| {
            let mut sys = SplitOscillator::new(1.0, 0.5);
            let mut loc = EventLocator::new(2, 0);
            let noev = |_: &mut SplitOscillator, _: f64, _: &[f64], _: &mut [f64]| {};
            let init = sys.y0();
            st.reset(&mut sys, 0.0, &init);
            let r = solve_until(st, &mut sys, 2.0, &[], 0.0, noev, &mut loc).unwrap();
            assert_eq!(r, StopReason::TstopReached);
            assert_eq!(<AnyStepper as Stepper<SplitOscillator>>::t(st), 2.0);
            let y2 = <AnyStepper as Stepper<SplitOscillator>>::y(st).to_vec();
            st.reset(&mut sys, 2.0, &y2);
            let t_end = 20.0 * PI;
            solve_until(st, &mut sys, t_end, &[], 0.0, noev, &mut loc).unwrap();
            let mut ex = [0.0; 2];
            sys.exact(t_end, &mut ex);
            let y = <AnyStepper as Stepper<SplitOscillator>>::y(st);
            let err = (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs());
            // Global error over 10 periods at tol 1e-9 stays below 1e-6 for all three (measured
            // ~1e-8..1e-7); a wrong restart (stale derivative or history) would give O(1) error.
            assert!(err < 1e-6, "{m:?}: {err}");
        });
    }

    #[test]
    fn too_many_steps_reported() {
        let mut sys = HarmonicOscillator::new(1.0);
        let mut o = opts(1e-10);
        o.max_steps = 5;
        let mut st = Dopri5::new(2, o);
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let mut loc = EventLocator::new(2, 0);
        let r = solve_until(
            &mut st,
            &mut sys,
            100.0,
            &[],
            0.0,
            |_: &mut HarmonicOscillator, _: f64, _: &[f64], _: &mut [f64]| {},
            &mut loc,
        );
        assert!(
            matches!(r, Err(OdeError::TooManySteps { max_steps: 5, .. })),
            "{r:?}"
        );
    }

    #[test]
    fn error_messages_format() {
        let e = OdeError::StepSizeTooSmall { t: 1.0, h: 1e-17 };
        assert_eq!(e.to_string(), "step size 1e-17 s too small at t = 1 s");
    }

    /// Prints the work/accuracy figures reported to the lead (run with --nocapture).
    #[test]
    fn report_harmonic_10_periods() {
        for_each_method(1e-8, |m, st| {
            let mut sys = SplitOscillator::new(1.0, 0.5);
            let mut max_err: f64 = 0.0;
            let mut ex = [0.0; 2];
            let t_end = 20.0 * PI;
            // Max error over the accepted-step grid, re-run step by step.
            let init = sys.y0();
            st.reset(&mut sys, 0.0, &init);
            let s0 = <AnyStepper as Stepper<SplitOscillator>>::stats(st);
            while <AnyStepper as Stepper<SplitOscillator>>::t(st) < t_end {
                st.step(&mut sys, t_end).unwrap();
                let t = <AnyStepper as Stepper<SplitOscillator>>::t(st);
                sys.exact(t, &mut ex);
                let y = <AnyStepper as Stepper<SplitOscillator>>::y(st);
                max_err = max_err.max((y[0] - ex[0]).abs()).max((y[1] - ex[1]).abs());
            }
            let s1 = <AnyStepper as Stepper<SplitOscillator>>::stats(st);
            println!(
                "{m:?}: steps {} rejected {} evals {} max_err {:.2e}",
                s1.steps - s0.steps,
                s1.rejected - s0.rejected,
                s1.rhs_evals - s0.rhs_evals,
                max_err
            );
            assert!(max_err < 1e-5);
        });
    }
}
