//! Test problems with exact (or tightly computed reference) solutions, in the style of
//! diffsol's `test_models`, plus small checking helpers. Public so unit tests, integration
//! tests and benches can share them. Every system counts its evaluations in `evals` (calls of
//! `rhs` plus calls of `nonlinear`), so tests can check the steppers' [`Stats`](super::Stats).
//!
//! The helpers (`fixed_step_error`, `check_failures`, ...) panic on failure: they are test
//! support, not part of the integration path.

use super::{Dop853, OdeError, OdeSystem, SplitSystem, Stats, Stepper, StepperOptions};

/// Exponential decay y' = -k y; exact y(t) = y0 exp(-k t). As a [`SplitSystem`] all of it is
/// linear (A = -k, N = 0).
#[derive(Clone, Debug)]
pub struct ExpDecay {
    /// Decay rate (1/s).
    pub k: f64,
    /// Evaluation counter.
    pub evals: u64,
}

impl ExpDecay {
    /// Decay with rate `k`.
    pub fn new(k: f64) -> Self {
        ExpDecay { k, evals: 0 }
    }
    /// Exact solution from y(0) = `y0`.
    pub fn exact(&self, t: f64, y0: f64) -> f64 {
        y0 * (-self.k * t).exp()
    }
}

impl OdeSystem for ExpDecay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.evals += 1;
        dydt[0] = -self.k * y[0];
    }
}

impl SplitSystem for ExpDecay {
    fn linear_part(&self, a: &mut [f64]) {
        a[0] = -self.k;
    }
    fn nonlinear(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        out[0] = 0.0;
    }
}

/// Harmonic oscillator x'' = -omega^2 x, state (x, v), from (1, 0): exact x = cos(omega t),
/// v = -omega sin(omega t); energy (v^2 + omega^2 x^2)/2 = omega^2/2. As a [`SplitSystem`] it is
/// entirely linear (N = 0).
#[derive(Clone, Debug)]
pub struct HarmonicOscillator {
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Evaluation counter.
    pub evals: u64,
}

impl HarmonicOscillator {
    /// Oscillator with angular frequency `omega`.
    pub fn new(omega: f64) -> Self {
        HarmonicOscillator { omega, evals: 0 }
    }
    /// Initial state (1, 0).
    pub fn y0(&self) -> [f64; 2] {
        [1.0, 0.0]
    }
    /// Exact state at `t`.
    pub fn exact(&self, t: f64, out: &mut [f64]) {
        out[0] = (self.omega * t).cos();
        out[1] = -self.omega * (self.omega * t).sin();
    }
    /// Energy (v^2 + omega^2 x^2) / 2.
    pub fn energy(&self, y: &[f64]) -> f64 {
        0.5 * (y[1] * y[1] + self.omega * self.omega * y[0] * y[0])
    }
}

impl OdeSystem for HarmonicOscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.evals += 1;
        dydt[0] = y[1];
        dydt[1] = -self.omega * self.omega * y[0];
    }
}

impl SplitSystem for HarmonicOscillator {
    fn linear_part(&self, a: &mut [f64]) {
        a.copy_from_slice(&[0.0, 1.0, -self.omega * self.omega, 0.0]);
    }
    fn nonlinear(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        out.fill(0.0);
    }
}

/// Harmonic oscillator with the restoring force split between the implicit and explicit
/// parts: A = [[0, 1], [-alpha omega^2, 0]], N = (0, -(1 - alpha) omega^2 x). Same exact
/// solution as [`HarmonicOscillator`]; exercises the IMEX coupling order conditions.
#[derive(Clone, Debug)]
pub struct SplitOscillator {
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Fraction of omega^2 placed in A.
    pub alpha: f64,
    /// Evaluation counter.
    pub evals: u64,
}

impl SplitOscillator {
    /// Oscillator with angular frequency `omega` and split fraction `alpha`.
    pub fn new(omega: f64, alpha: f64) -> Self {
        SplitOscillator {
            omega,
            alpha,
            evals: 0,
        }
    }
    /// Initial state (1, 0).
    pub fn y0(&self) -> [f64; 2] {
        [1.0, 0.0]
    }
    /// Exact state at `t` from (1, 0) at t = 0.
    pub fn exact(&self, t: f64, out: &mut [f64]) {
        self.flow(&[1.0, 0.0], t, out);
    }
    /// Exact flow: state `tau` seconds after state `y0`.
    pub fn flow(&self, y0: &[f64], tau: f64, out: &mut [f64]) {
        let w = self.omega;
        let (s, c) = (w * tau).sin_cos();
        out[0] = y0[0] * c + y0[1] / w * s;
        out[1] = -y0[0] * w * s + y0[1] * c;
    }
}

impl OdeSystem for SplitOscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.evals += 1;
        dydt[0] = y[1];
        dydt[1] = -self.omega * self.omega * y[0];
    }
}

impl SplitSystem for SplitOscillator {
    fn linear_part(&self, a: &mut [f64]) {
        let w2 = self.omega * self.omega;
        a.copy_from_slice(&[0.0, 1.0, -self.alpha * w2, 0.0]);
    }
    fn nonlinear(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        out[0] = 0.0;
        out[1] = -(1.0 - self.alpha) * self.omega * self.omega * y[0];
    }
}

/// Free fall y'' = -g from height h0 at rest, state (height, velocity): exact height
/// h0 - g t^2 / 2, ground (height 0) reached at t = sqrt(2 h0 / g). As a [`SplitSystem`],
/// A = [[0, 1], [0, 0]] and N = (0, -g).
#[derive(Clone, Debug)]
pub struct FreeFall {
    /// Gravity (m/s^2).
    pub g: f64,
    /// Initial height (m).
    pub h0: f64,
    /// Evaluation counter.
    pub evals: u64,
}

impl FreeFall {
    /// Free fall with gravity `g` from height `h0`.
    pub fn new(g: f64, h0: f64) -> Self {
        FreeFall { g, h0, evals: 0 }
    }
    /// Initial state (h0, 0).
    pub fn y0(&self) -> [f64; 2] {
        [self.h0, 0.0]
    }
    /// Exact time of ground impact, sqrt(2 h0 / g).
    pub fn impact_time(&self) -> f64 {
        (2.0 * self.h0 / self.g).sqrt()
    }
}

impl OdeSystem for FreeFall {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.evals += 1;
        dydt[0] = y[1];
        dydt[1] = -self.g;
    }
}

impl SplitSystem for FreeFall {
    fn linear_part(&self, a: &mut [f64]) {
        a.copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
    }
    fn nonlinear(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        out[0] = 0.0;
        out[1] = -self.g;
    }
}

/// A linear + nonlinear split with a closed-form solution: state (x, v) from (1, 1),
///
/// ```text
/// x' = -x + v + N_x,  N_x = x - v - x^2   (so x' = -x^2)
/// v' = -v
/// ```
///
/// exact x = 1/(1 + t), v = exp(-t). A = [[-1, 1], [0, -1]] (a Jordan block), N = (N_x, 0).
#[derive(Clone, Debug, Default)]
pub struct NonlinearSplit {
    /// Evaluation counter.
    pub evals: u64,
}

impl NonlinearSplit {
    /// Initial state (1, 1).
    pub fn y0(&self) -> [f64; 2] {
        [1.0, 1.0]
    }
    /// Exact state at `t`.
    pub fn exact(&self, t: f64) -> [f64; 2] {
        [1.0 / (1.0 + t), (-t).exp()]
    }
}

impl OdeSystem for NonlinearSplit {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.evals += 1;
        dydt[0] = -y[0] * y[0];
        dydt[1] = -y[1];
    }
}

impl SplitSystem for NonlinearSplit {
    fn linear_part(&self, a: &mut [f64]) {
        a.copy_from_slice(&[-1.0, 1.0, 0.0, -1.0]);
    }
    fn nonlinear(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        out[0] = y[0] - y[1] - y[0] * y[0];
        out[1] = 0.0;
    }
}

/// Implements a one-variable test system y' = f(t, y), counting its evaluations in `evals`,
/// and as a [`SplitSystem`] all nonlinear (A = 0).
macro_rules! scalar_nonlinear_system {
    ($ty:ty, |$sys:ident, $t:ident, $y:ident| $f:expr) => {
        impl OdeSystem for $ty {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, $t: f64, $y: &[f64], dydt: &mut [f64]) {
                self.evals += 1;
                let $sys = &*self;
                dydt[0] = $f;
            }
        }

        impl SplitSystem for $ty {
            fn linear_part(&self, a: &mut [f64]) {
                a[0] = 0.0;
            }
            fn nonlinear(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
                self.rhs(t, y, out);
            }
        }
    };
}

/// Finite-time blow-up y' = y^2, y(0) = 1: exact y = 1/(1 - t), singular at t = 1. (A = 0.)
#[derive(Clone, Debug, Default)]
pub struct BlowUp {
    /// Evaluation counter.
    pub evals: u64,
}

scalar_nonlinear_system!(BlowUp, |_sys, _t, y| y[0] * y[0]);

/// y' = -y whose right-hand side returns NaN for t > `t_nan` (a model evaluated outside its
/// domain). (A = 0.)
#[derive(Clone, Debug)]
pub struct NanAfter {
    /// Time after which the derivative is NaN.
    pub t_nan: f64,
    /// Evaluation counter.
    pub evals: u64,
}

scalar_nonlinear_system!(NanAfter, |sys, t, y| if t > sys.t_nan {
    f64::NAN
} else {
    -y[0]
});

/// Stiff-ish split problem mimicking the tether model: a damped fast oscillator x
/// (omega = 1 rad/s, damping ratio `zeta`) driven by a slow sinusoid F cos(Omega t) and weakly
/// by a slow nonlinear pendulum theta (frequency `omega_p`), which in turn feels x weakly. The
/// sinusoid is generated by two extra linear states (c, s) = (cos Omega t, sin Omega t), so the
/// whole system is autonomous. State (x, v, theta, p, c, s):
///
/// ```text
/// x' = v          v' = -omega^2 x - 2 zeta omega v + F c + eps sin(theta)
/// theta' = p      p' = -omega_p^2 sin(theta) + kappa x
/// c' = -Omega s   s' = Omega c
/// ```
///
/// A holds every linear term (the oscillator, theta' = p, kappa x, the (c, s) rotation and, if
/// `forcing_in_a`, the forcing F c); N holds the sines (and F c when `!forcing_in_a`). No
/// closed form: [`StiffSplit::reference`] integrates with DOP853 at rtol = atol = 1e-13.
///
/// `forcing_in_a = false` shows a limitation of IMEX splitting: an explicit term of the same
/// size as `A y` (here F c balancing omega^2 x) makes the coupling error terms ~ h^4 |A|^3 |N|,
/// so ARK4(3) is accuracy-limited at h ~ 1/omega, no better than an explicit method.
#[derive(Clone, Debug)]
pub struct StiffSplit {
    /// Fast angular frequency (rad/s).
    pub omega: f64,
    /// Damping ratio of the fast oscillator.
    pub zeta: f64,
    /// Forcing amplitude.
    pub f: f64,
    /// Forcing angular frequency (rad/s).
    pub big_omega: f64,
    /// Pendulum-to-oscillator coupling.
    pub eps: f64,
    /// Pendulum angular frequency (rad/s).
    pub omega_p: f64,
    /// Oscillator-to-pendulum coupling.
    pub kappa: f64,
    /// Initial pendulum angle (rad).
    pub theta0: f64,
    /// Put the forcing F c into A (true) or into N (false).
    pub forcing_in_a: bool,
    /// Suggested final time (s).
    pub t_end: f64,
    /// Evaluation counter.
    pub evals: u64,
}

impl Default for StiffSplit {
    /// omega = 1, zeta = 0.1, F = 1, Omega = 1e-3, eps = 1e-2, omega_p = 2e-3, kappa = 1e-6,
    /// theta0 = 0.5, forcing in A, t_end = 2000 s (about 320 fast periods, 0.64 pendulum
    /// periods).
    fn default() -> Self {
        StiffSplit {
            omega: 1.0,
            zeta: 0.1,
            f: 1.0,
            big_omega: 1e-3,
            eps: 1e-2,
            omega_p: 2e-3,
            kappa: 1e-6,
            theta0: 0.5,
            forcing_in_a: true,
            t_end: 2000.0,
            evals: 0,
        }
    }
}

impl StiffSplit {
    /// Initial state: x at its quasi-static value F/omega^2, at rest, pendulum at theta0 at
    /// rest, (c, s) = (1, 0).
    pub fn y0(&self) -> [f64; 6] {
        [
            self.f / (self.omega * self.omega),
            0.0,
            self.theta0,
            0.0,
            1.0,
            0.0,
        ]
    }
    /// Reference state at `t` (DOP853, rtol = atol = 1e-13). Allocates; for tests only.
    pub fn reference(&self, t: f64) -> [f64; 6] {
        let mut sys = self.clone();
        let mut st = Dop853::new(6, StepperOptions::with_tol(1e-13, 1e-13));
        st.reset(&mut sys, 0.0, &self.y0());
        while Stepper::<StiffSplit>::t(&st) < t {
            st.step(&mut sys, t).expect("reference integration failed");
        }
        let mut out = [0.0; 6];
        out.copy_from_slice(Stepper::<StiffSplit>::y(&st));
        out
    }
}

impl OdeSystem for StiffSplit {
    fn dim(&self) -> usize {
        6
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        let w2 = self.omega * self.omega;
        self.evals += 1;
        dydt[0] = y[1];
        dydt[1] = -w2 * y[0] - 2.0 * self.zeta * self.omega * y[1]
            + self.f * y[4]
            + self.eps * y[2].sin();
        dydt[2] = y[3];
        dydt[3] = -self.omega_p * self.omega_p * y[2].sin() + self.kappa * y[0];
        dydt[4] = -self.big_omega * y[5];
        dydt[5] = self.big_omega * y[4];
    }
}

impl SplitSystem for StiffSplit {
    fn linear_part(&self, a: &mut [f64]) {
        let w2 = self.omega * self.omega;
        let fa = if self.forcing_in_a { self.f } else { 0.0 };
        let (z, wb) = (2.0 * self.zeta * self.omega, self.big_omega);
        #[rustfmt::skip]
        let m = [
            0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            -w2, -z, 0.0, 0.0, fa, 0.0,
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            self.kappa, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, -wb,
            0.0, 0.0, 0.0, 0.0, wb, 0.0,
        ];
        a.copy_from_slice(&m);
    }
    fn nonlinear(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        self.evals += 1;
        let fn_ = if self.forcing_in_a { 0.0 } else { self.f };
        out.fill(0.0);
        out[1] = fn_ * y[4] + self.eps * y[2].sin();
        out[3] = -self.omega_p * self.omega_p * y[2].sin();
    }
}

// ---------------------------------------------------------------------------------------------
// Checking helpers (panic on failure).
// ---------------------------------------------------------------------------------------------

/// Options giving fixed steps of size `h`: first step and maximum step `h`, tolerances so loose
/// (1e6) that no step is ever rejected. (The last step is clipped to the end time.)
pub fn fixed_opts(h: f64) -> StepperOptions {
    StepperOptions {
        h_init: Some(h),
        h_max: h,
        ..StepperOptions::with_tol(1e6, 1e6)
    }
}

/// Integrates `sys` from (0, `y0`) to `t_end` with `st`; returns the final state and the
/// stepper's counts.
pub fn run_to<S: OdeSystem, St: Stepper<S>>(
    st: &mut St,
    sys: &mut S,
    y0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Stats) {
    st.reset(sys, 0.0, y0);
    while st.t() < t_end {
        st.step(sys, t_end).expect("integration failed");
    }
    assert_eq!(st.t(), t_end, "the last step must end exactly at t_end");
    (st.y().to_vec(), st.stats())
}

/// The ratio of the [`fixed_step_error`]s with fixed steps `h` and `h/2` over [0, `t_end`]
/// (about 2^p for a method of order p), and the two errors.
pub fn halving_ratio<St, F>(make: F, h: f64, t_end: f64) -> (f64, [f64; 2])
where
    St: Stepper<SplitOscillator>,
    F: Fn(StepperOptions) -> St,
{
    let errs = [h, 0.5 * h].map(|h| fixed_step_error(&mut make(fixed_opts(h)), t_end));
    (errs[0] / errs[1], errs)
}

/// The [`adaptive_error`]s over [0, `t_end`] at rtol = atol = each of `tols`.
pub fn errors_at_tolerances<St, F>(make: F, tols: [f64; 2], t_end: f64) -> [f64; 2]
where
    St: Stepper<SplitOscillator>,
    F: Fn(StepperOptions) -> St,
{
    tols.map(|tol| adaptive_error(&mut make(StepperOptions::with_tol(tol, tol)), t_end))
}

/// Integrates [`SplitOscillator`] (omega = 1, alpha = 0.5) from t = 0 to `t_end`; returns the
/// max-norm error at `t_end`.
pub fn fixed_step_error<St: Stepper<SplitOscillator>>(st: &mut St, t_end: f64) -> f64 {
    let mut sys = SplitOscillator::new(1.0, 0.5);
    let init = sys.y0();
    st.reset(&mut sys, 0.0, &init);
    while st.t() < t_end {
        st.step(&mut sys, t_end).expect("integration failed");
    }
    let mut ex = [0.0; 2];
    sys.exact(t_end, &mut ex);
    (st.y()[0] - ex[0]).abs().max((st.y()[1] - ex[1]).abs())
}

/// Same as [`fixed_step_error`] but returns the max error over all step end points.
pub fn adaptive_error<St: Stepper<SplitOscillator>>(st: &mut St, t_end: f64) -> f64 {
    let mut sys = SplitOscillator::new(1.0, 0.5);
    let init = sys.y0();
    st.reset(&mut sys, 0.0, &init);
    let mut ex = [0.0; 2];
    let mut worst: f64 = 0.0;
    while st.t() < t_end {
        st.step(&mut sys, t_end).expect("integration failed");
        sys.exact(st.t(), &mut ex);
        worst = worst
            .max((st.y()[0] - ex[0]).abs())
            .max((st.y()[1] - ex[1]).abs());
    }
    worst
}

/// Integrates [`SplitOscillator`] over [0, 20] and returns the worst LOCAL dense-output error
/// at the midpoint of every step: the interpolant versus the exact flow from the step's
/// starting state, so global error does not enter.
pub fn dense_output_worst<St: Stepper<SplitOscillator>>(st: &mut St) -> f64 {
    let t_end = 20.0;
    let mut sys = SplitOscillator::new(1.0, 0.5);
    let init = sys.y0();
    st.reset(&mut sys, 0.0, &init);
    let (mut y0, mut ym, mut ex) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let mut worst: f64 = 0.0;
    while st.t() < t_end {
        y0.copy_from_slice(st.y());
        st.step(&mut sys, t_end).expect("integration failed");
        let tm = 0.5 * (st.t_prev() + st.t());
        st.interpolate(tm, &mut ym);
        sys.flow(&y0, tm - st.t_prev(), &mut ex);
        worst = worst.max((ym[0] - ex[0]).abs()).max((ym[1] - ex[1]).abs());
        // The interpolant must also reproduce both ends of the step.
        st.interpolate(st.t_prev(), &mut ym);
        assert!((ym[0] - y0[0]).abs() < 1e-12 && (ym[1] - y0[1]).abs() < 1e-12);
        st.interpolate(st.t(), &mut ym);
        assert!((ym[0] - st.y()[0]).abs() < 1e-12 && (ym[1] - st.y()[1]).abs() < 1e-12);
    }
    worst
}

/// Checks the failure modes of a freshly made 1-D stepper: [`OdeError::NonFinite`] when the
/// RHS turns NaN after t = 0.5 and when y0 is NaN; [`OdeError::StepSizeTooSmall`] for
/// y' = y^2 integrated past its singularity at t = 1.
pub fn check_failures<St, F>(make: F)
where
    St: Stepper<NanAfter> + Stepper<BlowUp>,
    F: Fn() -> St,
{
    // NaN after t = 0.5.
    let mut st = make();
    let mut sys = NanAfter {
        t_nan: 0.5,
        evals: 0,
    };
    Stepper::<NanAfter>::reset(&mut st, &mut sys, 0.0, &[1.0]);
    let err = loop {
        if let Err(e) = Stepper::<NanAfter>::step(&mut st, &mut sys, 2.0) {
            break e;
        }
        assert!(
            Stepper::<NanAfter>::t(&st) <= 0.5,
            "stepped into the NaN region"
        );
    };
    match err {
        // It must have crept up to the NaN boundary before giving up.
        OdeError::NonFinite { t } => assert!(t > 0.49 && t <= 0.5, "{t}"),
        e => panic!("expected NonFinite, got {e:?}"),
    }
    // NaN initial state.
    Stepper::<NanAfter>::reset(&mut st, &mut sys, 0.0, &[f64::NAN]);
    assert!(matches!(
        Stepper::<NanAfter>::step(&mut st, &mut sys, 1.0),
        Err(OdeError::NonFinite { .. })
    ));
    // Blow-up at t = 1.
    let mut st = make();
    let mut sys = BlowUp::default();
    Stepper::<BlowUp>::reset(&mut st, &mut sys, 0.0, &[1.0]);
    let err = loop {
        if let Err(e) = Stepper::<BlowUp>::step(&mut st, &mut sys, 2.0) {
            break e;
        }
    };
    match err {
        OdeError::StepSizeTooSmall { t, h } => {
            // The numerical solution lags the exact one by the global error, so its
            // singularity may sit a hair past t = 1 (measured: ~1e-9 at tol 1e-8).
            assert!((t - 1.0).abs() < 1e-6, "{t}");
            assert!(h < 1e-12, "{h}");
        }
        e => panic!("expected StepSizeTooSmall, got {e:?}"),
    }
    let s = Stepper::<BlowUp>::stats(&st);
    assert!(s.steps > 10 && s.rhs_evals >= s.steps, "{s:?}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_solutions_satisfy_their_odes() {
        // Central differences of the exact solutions match the right-hand sides (h = 1e-5,
        // truncation ~1e-10), so the "exact" formulas used as references are right.
        let mut osc = SplitOscillator::new(1.3, 0.5);
        let (mut a, mut b, mut y, mut f) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        let (t, d) = (0.7, 1e-5);
        osc.exact(t - d, &mut a);
        osc.exact(t + d, &mut b);
        osc.exact(t, &mut y);
        osc.rhs(t, &y, &mut f);
        for i in 0..2 {
            assert!(((b[i] - a[i]) / (2.0 * d) - f[i]).abs() < 1e-8);
        }
        // Split parts add up to the full right-hand side.
        let mut am = [0.0; 4];
        let mut nn = [0.0; 2];
        osc.linear_part(&mut am);
        osc.nonlinear(t, &y, &mut nn);
        for i in 0..2 {
            let ay = am[2 * i] * y[0] + am[2 * i + 1] * y[1];
            assert!((ay + nn[i] - f[i]).abs() < 1e-14);
        }
        for forcing_in_a in [true, false] {
            let mut s = StiffSplit {
                forcing_in_a,
                ..Default::default()
            };
            let y6 = [0.3, -0.2, 0.4, 0.01, 0.8, 0.6];
            let (mut f6, mut n6, mut a36) = ([0.0; 6], [0.0; 6], [0.0; 36]);
            s.rhs(5.0, &y6, &mut f6);
            s.nonlinear(5.0, &y6, &mut n6);
            s.linear_part(&mut a36);
            for i in 0..6 {
                let ay: f64 = (0..6).map(|j| a36[6 * i + j] * y6[j]).sum();
                assert!((ay + n6[i] - f6[i]).abs() < 1e-15);
            }
        }
        let h = HarmonicOscillator::new(2.0);
        h.exact(0.3, &mut y);
        assert!((h.energy(&y) - 2.0).abs() < 1e-14); // omega^2 / 2 = 2
        let e = ExpDecay::new(2.0);
        assert!((e.exact(1.0, 3.0) - 3.0 * (-2f64).exp()).abs() < 1e-15);
        assert!(
            (FreeFall::new(9.81, 100.0).impact_time() - (200.0f64 / 9.81).sqrt()).abs() < 1e-15
        );
    }

    #[test]
    fn exp_decay_all_methods() {
        // y' = -2y over [0, 3] at tol 1e-9: error vs exp(-6) well below 1e-7 for all methods.
        let mut dp = super::super::Dopri5::new(1, StepperOptions::with_tol(1e-9, 1e-9));
        let mut d8 = Dop853::new(1, StepperOptions::with_tol(1e-9, 1e-9));
        let mut ar = super::super::Ark436::new(1, StepperOptions::with_tol(1e-9, 1e-9));
        let steppers: [&mut dyn Stepper<ExpDecay>; 3] = [&mut dp, &mut d8, &mut ar];
        for st in steppers {
            let mut sys = ExpDecay::new(2.0);
            st.reset(&mut sys, 0.0, &[1.0]);
            while st.t() < 3.0 {
                st.step(&mut sys, 3.0).unwrap();
            }
            assert!((st.y()[0] - sys.exact(3.0, 1.0)).abs() < 1e-7);
        }
    }
}
