//! Variable-step, variable-order Adams–Bashforth–Moulton method [`Adams`] (orders 1–12,
//! PECE with local extrapolation) in the modified divided-difference form of Shampine &
//! Gordon's STEP (L. F. Shampine and M. K. Gordon, *Computer Solution of Ordinary Differential
//! Equations: the Initial Value Problem*, Freeman 1975, ch. 5–7 and the code STEP/INTRP
//! listed there).
//!
//! One step of order k from tₙ to tₙ₊₁ = tₙ + h keeps the modified divided differences
//! φᵢ(n), i = 1…k+1, of the derivative and the step-size ratios ψᵢ = tₙ₊₁ − tₙ₊₁₋ᵢ,
//! αᵢ = h/ψᵢ, βᵢ, σᵢ (STEP's "block 1"); the integration coefficients gᵢ follow from the
//! recurrence c₁,q = 1/q, cᵢ,q = cᵢ₋₁,q − αᵢ₋₁cᵢ₋₁,q₊₁, gᵢ = cᵢ,₁ (computed afresh whenever the
//! step size or order changes). Then
//!
//! ```text
//! P:  p = yₙ + h Σᵢ₌₁ᵏ gᵢ φᵢ*(n)                     (Adams–Bashforth, order k)
//! E:  f(tₙ₊₁, p)
//! C:  yₙ₊₁ = p + h gₖ₊₁ (f(tₙ₊₁, p) − φ₁ᵖ(n+1))       (Adams–Moulton, order k+1)
//! E:  f(tₙ₊₁, yₙ₊₁)                                  (starts the next step's differences)
//! ```
//!
//! The local error is estimated for orders k−2, k−1, k (before the correction) and k+1 (after
//! it, when the last k+1 steps had one size); the step is accepted when the order-k estimate
//! h (gₖ − gₖ₊₁) ‖f(p) − φ₁ᵖ‖ is ≤ 1 in the RMS norm of [`super::adaptive`]'s convention, and
//! the next order and step size follow STEP's rules: lower the order when the lower-order
//! estimates are smaller, raise it when the (k+1) estimate is, double h when the error is 2^(k+1)
//! times below the tolerance, else keep h, or shrink it to between 0.5 and 0.9 of itself.
//! A start (after every [`Stepper::reset`]: the thruster latches and the drum brake change the
//! right-hand side discontinuously) is at order 1 and doubles h and raises the order by one
//! at each step until an estimate says otherwise (STEP's "phase 1").
//!
//! Dense output is STEP's companion INTRP: the interpolating polynomial of the last step,
//! y(t) = yₙ₊₁ + (t − tₙ₊₁) Σᵢ₌₁ᵏ⁺¹ gᵢ(t) φᵢ(n+1), of order k+1 (exact for solutions that are
//! polynomials of degree ≤ k+1 once the order reached k). It meets yₙ₊₁ exactly; a linear
//! term (1 − s)(yₙ − y(tₙ)), s = (t − tₙ)/h, of the size of the local error makes it meet yₙ
//! too, so the dense output is continuous across steps (event functions see one curve).
//!
//! Differences from STEP: tolerances are the per-component `atol + rtol·max(|yₙ|, |p|)` of
//! the other methods with the RMS norm (STEP uses a weighted 2-norm with ε); no
//! rounding-error compensation (STEP's φ₁₅, φ₁₆, for tolerances near machine precision); the
//! first step is estimated from one extra evaluation (`start_step`); the rejected-step,
//! non-finite, `h_min`/`h_max` and `max_steps` policy is that of [`super::Adaptive`] (a step
//! that reaches `t_stop` ends exactly there; after a rejection the next accepted step does
//! not grow h; a non-finite prediction, correction or estimate retries with h/10, at most 10
//! times in a row). Work: 2 evaluations of f per attempt (P-E and C-E), 2 per reset.

// Index loops mirror the published formulas; coefficient arrays are 1-based as in STEP
// (slot 0 unused) so that the code reads like the recurrences.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{all_finite, plan_attempt, MAX_NONFINITE_RETRIES};
use super::{OdeError, OdeSystem, Stats, Stepper, StepperOptions};

/// Highest order of the Adams family used (as in STEP and CVODE's Adams option).
pub const MAX_ORDER: usize = 12;

/// Columns of the difference table: φ₁ … φₖ₊₂ at k = 12.
const COLS: usize = MAX_ORDER + 2;

/// Shampine & Gordon's error constants γ*ₖ, k = 1…13 (STEP's GSTR; the values of the book,
/// rounded to three digits as there), for the constant-step error estimates.
const GSTR: [f64; 13] = [
    0.500, 0.0833, 0.0417, 0.0264, 0.0188, 0.0143, 0.0114, 0.00936, 0.00789, 0.00679, 0.00592,
    0.00524, 0.00468,
];

/// γ*ₖ, 1-based.
fn gstr(k: usize) -> f64 {
    GSTR[k - 1]
}

/// The step-size-dependent coefficients of STEP (1-based, slot 0 unused).
#[derive(Clone, Debug)]
struct Coefficients {
    /// ψᵢ = tₙ₊₁ − tₙ₊₁₋ᵢ.
    psi: [f64; COLS],
    /// αᵢ = h / ψᵢ.
    alpha: [f64; COLS],
    /// βᵢ = Πⱼ ψⱼ(n+1)/ψⱼ(n), j < i: converts φᵢ(n) to φᵢ*(n).
    beta: [f64; COLS],
    /// σᵢ₊₁ = i αᵢ σᵢ, σ₁ = 1: scales the constant-step error estimates.
    sig: [f64; COLS + 1],
    /// Integration coefficients gᵢ, i = 1…k+1.
    g: [f64; COLS + 1],
}

impl Coefficients {
    fn new() -> Self {
        let mut c = Coefficients {
            psi: [0.0; COLS],
            alpha: [0.0; COLS],
            beta: [0.0; COLS],
            sig: [0.0; COLS + 1],
            g: [0.0; COLS + 1],
        };
        c.g[1] = 1.0;
        c.g[2] = 0.5;
        c.sig[1] = 1.0;
        c
    }

    /// STEP's block 1 for a step of size `h` at order `k`, `ns` steps of this size so far
    /// (including this one): updates ψ, α, β, σ for i ≥ ns and recomputes g₁…gₖ₊₁.
    fn update(&mut self, h: f64, k: usize, ns: usize) {
        self.beta[ns] = 1.0;
        self.alpha[ns] = 1.0 / ns as f64;
        let mut temp1 = h * ns as f64;
        self.sig[ns + 1] = 1.0;
        for i in ns + 1..=k {
            let temp2 = self.psi[i - 1];
            self.psi[i - 1] = temp1;
            self.beta[i] = self.beta[i - 1] * self.psi[i - 1] / temp2;
            temp1 = temp2 + h;
            self.alpha[i] = h / temp1;
            self.sig[i + 1] = i as f64 * self.alpha[i] * self.sig[i];
        }
        self.psi[k] = temp1;
        // g from the recurrence c(i, q) = c(i-1, q) - alpha(i-1) c(i-1, q+1), started at
        // c(2, q) = 1/(q(q+1)).
        let mut w = [0.0; COLS + 1];
        for q in 1..=k {
            w[q] = 1.0 / (q * (q + 1)) as f64;
        }
        for i in 3..=k + 1 {
            let a = self.alpha[i - 1];
            for q in 1..=k + 2 - i {
                w[q] -= a * w[q + 1];
            }
            self.g[i] = w[1];
        }
    }
}

/// Error estimates of one attempt (STEP's block 2), in units of the tolerance.
#[derive(Clone, Copy, Debug)]
struct Estimates {
    /// Estimated local error of the order-k step (accept when ≤ 1; NaN if non-finite).
    err: f64,
    /// Constant-step estimates at orders k−1, k.
    erkm1: f64,
    erk: f64,
    /// Order after the lowering test.
    knew: usize,
}

/// Variable-order Adams–Bashforth–Moulton PECE stepper (see the module documentation).
/// Every buffer is allocated in [`Adams::new`]; `reset`, `step` and `interpolate` never
/// allocate.
#[derive(Clone, Debug)]
pub struct Adams {
    n: usize,
    opts: StepperOptions,
    max_order: usize,
    t: f64,
    t_prev: f64,
    /// State at `t` and at `t_prev`.
    y: Vec<f64>,
    y_old: Vec<f64>,
    /// Predicted state, then scratch.
    p: Vec<f64>,
    /// Corrected state of the current attempt.
    y_new: Vec<f64>,
    /// Derivative scratch: f(p), then f(y_new).
    yp: Vec<f64>,
    /// Error scale per component, atol + rtol·max(|yₙ|, |p|).
    scale: Vec<f64>,
    /// Modified divided differences φ₁…φ₁₄, column i at `(i - 1) * n`.
    phi: Vec<f64>,
    coef: Coefficients,
    /// Order for the next attempt, order of the last accepted step (0 right after a reset).
    k: usize,
    kold: usize,
    /// Steps taken with the current step size (STEP's NS).
    ns: usize,
    /// Proposed next step size; size of the last accepted step.
    h: f64,
    hold: f64,
    /// Start phase: raise the order and double h at each step.
    phase1: bool,
    /// Dense output of the last accepted step in power form: y(t) = Σₘ Cₘ σᵐ,
    /// σ = (t − t)/`dense_h`, m = 0…kₒₗ𝒹+1, Cₘ at `m * n` (the continuity term included).
    dense: Vec<f64>,
    dense_h: f64,
    /// Scratch of `build_dense`.
    poly_w: PolyTable,
    poly_g: PolyTable,
    /// Attempts since the last reset.
    attempts: u64,
    last_rejected: bool,
    bad_start: bool,
    initialized: bool,
    stats: Stats,
}

impl Adams {
    /// Allocates a stepper of orders 1…[`MAX_ORDER`] for systems of dimension `dim`.
    pub fn new(dim: usize, opts: StepperOptions) -> Self {
        Self::with_max_order(dim, opts, MAX_ORDER)
    }

    /// Allocates a stepper whose order never exceeds `max_order` (clamped to 1…12).
    pub fn with_max_order(dim: usize, opts: StepperOptions, max_order: usize) -> Self {
        Adams {
            n: dim,
            opts,
            max_order: max_order.clamp(1, MAX_ORDER),
            t: 0.0,
            t_prev: 0.0,
            y: vec![0.0; dim],
            y_old: vec![0.0; dim],
            p: vec![0.0; dim],
            y_new: vec![0.0; dim],
            yp: vec![0.0; dim],
            scale: vec![0.0; dim],
            phi: vec![0.0; COLS * dim],
            coef: Coefficients::new(),
            k: 1,
            kold: 0,
            ns: 0,
            h: 0.0,
            hold: 0.0,
            phase1: true,
            dense: vec![0.0; (COLS + 1) * dim],
            dense_h: 0.0,
            poly_w: [[0.0; COLS + 1]; COLS + 1],
            poly_g: [[0.0; COLS + 1]; COLS + 1],
            attempts: 0,
            last_rejected: false,
            bad_start: false,
            initialized: false,
            stats: Stats::default(),
        }
    }

    /// The options in use.
    pub fn options(&self) -> &StepperOptions {
        &self.opts
    }

    /// Order of the last accepted step (0 right after a reset).
    pub fn order(&self) -> usize {
        self.kold
    }

    /// Proposed size of the next step.
    pub fn h_next(&self) -> f64 {
        self.h
    }

    /// Column `i` (1-based) of the difference table.
    fn col(&self, i: usize) -> std::ops::Range<usize> {
        (i - 1) * self.n..i * self.n
    }

    /// Starts at the current (t, y): f(t, y) as the only difference, order 1, the first step
    /// size, a fresh history.
    fn start<S: OdeSystem + ?Sized>(&mut self, sys: &mut S) {
        assert_eq!(
            sys.dim(),
            self.n,
            "system dimension differs from the stepper's"
        );
        let c1 = self.col(1);
        sys.rhs(self.t, &self.y, &mut self.phi[c1.clone()]);
        self.stats.rhs_evals += 1;
        self.bad_start = !all_finite(&self.y) || !all_finite(&self.phi[c1]);
        let c2 = self.col(2);
        self.phi[c2].fill(0.0);
        self.h = match self.opts.h_init {
            Some(h) => h.min(self.opts.h_max),
            None if self.bad_start => 0.0,
            None => self.start_step(sys),
        };
        self.k = 1;
        self.kold = 0;
        self.ns = 0;
        self.hold = 0.0;
        self.phase1 = true;
        self.attempts = 0;
        self.last_rejected = false;
        self.initialized = true;
        self.t_prev = self.t;
        self.y_old.copy_from_slice(&self.y);
    }

    /// First step of order 1: y'' from one Euler step of size h₀ (h₀ = 1 % of |y|/|y'| in the
    /// tolerance norm), then the h whose order-1 error h²/2·|y''| is a quarter of the
    /// tolerance, at most 100 h₀ and `h_max`. One evaluation of f.
    fn start_step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S) -> f64 {
        let tol = self.opts.tol;
        let f0 = &self.phi[..self.n];
        let rms = |v: &dyn Fn(usize) -> f64| {
            let s: f64 = (0..self.n).map(|i| v(i).powi(2)).sum();
            (s / self.n.max(1) as f64).sqrt()
        };
        let sc = |sys: &S, i: usize| tol.scale(sys, i, self.y[i], self.y[i]);
        let (dy, df) = (
            rms(&|i| self.y[i] / sc(sys, i)),
            rms(&|i| f0[i] / sc(sys, i)),
        );
        let h0 = if dy > 1e-5 && df > 1e-5 {
            (0.01 * dy / df).min(self.opts.h_max)
        } else {
            1e-6_f64.min(self.opts.h_max)
        };
        for i in 0..self.n {
            self.p[i] = self.y[i] + h0 * f0[i];
        }
        sys.rhs(self.t + h0, &self.p, &mut self.yp);
        self.stats.rhs_evals += 1;
        let f0 = &self.phi[..self.n];
        let d2 = rms(&|i| (self.yp[i] - f0[i]) / sc(sys, i)) / h0;
        let h = if d2 > 1e-15 {
            (0.5 / d2).sqrt()
        } else {
            1e3 * h0
        };
        let h = h.min(100.0 * h0).min(self.opts.h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(self.opts.h_max)
        }
    }

    /// STEP's block 1: the step-size history and the coefficients for a step of size `h`.
    fn prepare(&mut self, h: f64) {
        if h != self.hold {
            self.ns = 0;
        }
        if self.ns <= self.kold {
            self.ns += 1;
        }
        if self.k >= self.ns {
            self.coef.update(h, self.k, self.ns);
        }
    }

    /// Predicts p (Adams–Bashforth) and turns φ into the predicted differences φᵖ(n+1).
    fn predict(&mut self, h: f64) {
        let (n, k) = (self.n, self.k);
        for i in self.ns + 1..=k {
            let b = self.coef.beta[i];
            self.phi[(i - 1) * n..i * n]
                .iter_mut()
                .for_each(|v| *v *= b);
        }
        let ck1 = self.col(k + 1);
        self.phi.copy_within(ck1.clone(), ck1.end);
        self.phi[ck1].fill(0.0);
        self.p.fill(0.0);
        for i in (1..=k).rev() {
            let gi = self.coef.g[i];
            let (lo, hi) = self.phi.split_at_mut(i * n);
            let (cur, next) = (&mut lo[(i - 1) * n..], &hi[..n]);
            for l in 0..n {
                self.p[l] += gi * cur[l];
                cur[l] += next[l];
            }
        }
        for l in 0..n {
            self.p[l] = self.y[l] + h * self.p[l];
        }
    }

    /// STEP's block 2 after f(p) is in `yp`: the error estimates at orders k−2, k−1, k and
    /// the lowering test.
    fn estimate<S: OdeSystem + ?Sized>(&mut self, sys: &S, h: f64) -> Estimates {
        let (n, k, tol) = (self.n, self.k, self.opts.tol);
        let (mut s2, mut s1, mut s0) = (0.0, 0.0, 0.0);
        for l in 0..n {
            self.scale[l] = tol.scale(sys, l, self.y[l], self.p[l]);
            let inv = 1.0 / self.scale[l];
            let d = self.yp[l] - self.phi[l];
            if k >= 3 {
                s2 += ((self.phi[(k - 2) * n + l] + d) * inv).powi(2);
            }
            if k >= 2 {
                s1 += ((self.phi[(k - 1) * n + l] + d) * inv).powi(2);
            }
            s0 += (d * inv).powi(2);
        }
        let (absh, c) = (h.abs(), &self.coef);
        let rms = |s: f64| (s / n.max(1) as f64).sqrt();
        let erkm2 = if k >= 3 {
            absh * c.sig[k - 1] * gstr(k - 2) * rms(s2)
        } else {
            0.0
        };
        let erkm1 = if k >= 2 {
            absh * c.sig[k] * gstr(k - 1) * rms(s1)
        } else {
            0.0
        };
        let temp5 = absh * rms(s0);
        let erk = temp5 * c.sig[k + 1] * gstr(k);
        let knew = match k {
            1 => 1,
            2 if erkm1 <= 0.5 * erk => 1,
            2 => 2,
            _ if erkm1.max(erkm2) <= erk => k - 1,
            _ => k,
        };
        let err = temp5 * (c.g[k] - c.g[k + 1]);
        let finite = all_finite(&self.p) && all_finite(&self.yp);
        Estimates {
            err: if finite { err } else { f64::NAN },
            erkm1,
            erk,
            knew,
        }
    }

    /// STEP's block 3: restores φ and ψ after a rejected attempt of size `h`.
    fn restore(&mut self, h: f64) {
        let (n, k) = (self.n, self.k);
        for i in 1..=k {
            let inv = 1.0 / self.coef.beta[i];
            let (lo, hi) = self.phi.split_at_mut(i * n);
            let (cur, next) = (&mut lo[(i - 1) * n..], &hi[..n]);
            for l in 0..n {
                cur[l] = inv * (cur[l] - next[l]);
            }
        }
        for i in 2..=k {
            self.coef.psi[i - 1] = self.coef.psi[i] - h;
        }
    }

    /// Corrects (Adams–Moulton) into `y_new` and evaluates f there into `yp`. Returns false
    /// if either is non-finite.
    fn correct<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, h: f64, t_new: f64) -> bool {
        let a = h * self.coef.g[self.k + 1];
        for l in 0..self.n {
            self.y_new[l] = self.p[l] + a * (self.yp[l] - self.phi[l]);
        }
        sys.rhs(t_new, &self.y_new, &mut self.yp);
        self.stats.rhs_evals += 1;
        all_finite(&self.y_new) && all_finite(&self.yp)
    }

    /// Updates the differences with f(yₙ₊₁) (in `yp`) and returns the order-(k+1)
    /// constant-step error estimate (0 when it is not needed).
    fn update_differences(&mut self, h: f64, knew: usize) -> f64 {
        let (n, k) = (self.n, self.k);
        let (ck1, ck2) = (self.col(k + 1), self.col(k + 2));
        for l in 0..n {
            let e = self.yp[l] - self.phi[l];
            self.phi[ck1.start + l] = e;
            self.phi[ck2.start + l] = e - self.phi[ck2.start + l];
        }
        for i in 1..=k {
            for l in 0..n {
                self.phi[(i - 1) * n + l] += self.phi[ck1.start + l];
            }
        }
        if knew + 1 == k || k == self.max_order {
            self.phase1 = false;
        }
        if self.phase1 || knew + 1 == k || k + 1 > self.ns {
            return 0.0;
        }
        let s: f64 = (0..n)
            .map(|l| (self.phi[ck2.start + l] / self.scale[l]).powi(2))
            .sum();
        h.abs() * gstr(k + 1) * (s / n.max(1) as f64).sqrt()
    }

    /// STEP's block 4 order and step-size choice after an accepted step of size `h`.
    fn select(&mut self, h: f64, est: &Estimates, erkp1: f64) -> f64 {
        let k = self.k;
        let raise = k < self.max_order;
        let (knext, erk) = if self.phase1 {
            (k + 1, erkp1)
        } else if est.knew + 1 == k {
            (k - 1, est.erkm1)
        } else if k + 1 > self.ns {
            (k, est.erk)
        } else if k == 1 {
            if erkp1 >= 0.5 * est.erk || !raise {
                (k, est.erk)
            } else {
                (k + 1, erkp1)
            }
        } else if est.erkm1 <= est.erk.min(erkp1) {
            (k - 1, est.erkm1)
        } else if erkp1 >= est.erk || !raise {
            (k, est.erk)
        } else {
            (k + 1, erkp1)
        };
        self.k = knext;
        if self.phase1 || 0.5 >= erk * 2f64.powi(knext as i32 + 1) {
            return 2.0 * h;
        }
        if 0.5 >= erk {
            return h;
        }
        let r = (0.5 / erk).powf(1.0 / (knext + 1) as f64);
        h.abs() * r.clamp(0.5, 0.9)
    }

    /// Takes the accepted attempt: state, differences, next order and size, dense output.
    fn accept(&mut self, h: f64, t_new: f64, est: &Estimates, last: bool) {
        let proposal = self.h;
        self.kold = self.k;
        self.hold = h;
        let erkp1 = self.update_differences(h, est.knew);
        let mut h_next = self.select(h, est, erkp1);
        if self.last_rejected {
            h_next = h_next.min(h);
        }
        if last && h_next >= h {
            h_next = h_next.max(proposal);
        }
        self.h = h_next;
        self.last_rejected = false;
        std::mem::swap(&mut self.y_old, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.t_prev = self.t;
        self.t = t_new;
        self.stats.steps += 1;
        self.build_dense(h);
    }

    /// Writes the power-form coefficients of the last step's interpolating polynomial
    /// (STEP's INTRP: y(t) = yₙ₊₁ + hᵢ Σᵢ gᵢ(hᵢ) φᵢ, hᵢ = σh, with gᵢ polynomials in σ), then
    /// folds in the continuity term (1 − s)(yₙ − y(tₙ)) = −σ(yₙ − y(tₙ)).
    fn build_dense(&mut self, h: f64) {
        let (n, ki) = (self.n, self.kold + 1);
        let (w, g) = (&mut self.poly_w, &mut self.poly_g);
        intrp_coefficients(&self.coef.psi, h, ki, w, g);
        let g = &self.poly_g;
        self.dense_h = h;
        self.dense[..n].copy_from_slice(&self.y);
        for m in 1..=ki {
            let c = &mut self.dense[m * n..(m + 1) * n];
            c.fill(0.0);
            for i in m..=ki {
                let a = h * g[i][m - 1];
                let col = &self.phi[(i - 1) * n..i * n];
                c.iter_mut().zip(col).for_each(|(c, p)| *c += a * p);
            }
        }
        // yₙ − y(σ = −1), subtracted from C₁.
        for l in 0..n {
            let mut at_prev = 0.0;
            for m in (0..=ki).rev() {
                at_prev = -at_prev + self.dense[m * n + l];
            }
            self.dense[n + l] -= self.y_old[l] - at_prev;
        }
    }

    /// Rejects the attempt of size `h`: restores the history and chooses the retry's size
    /// and order (halve; order 1 from the third failure on; from the fourth the size the
    /// estimate asks for). A non-finite attempt retries with h/10.
    fn reject(&mut self, h: f64, est: &Estimates, fails: u32) {
        self.restore(h);
        self.stats.rejected += 1;
        self.last_rejected = true;
        self.phase1 = false;
        self.ns = 0;
        self.k = est.knew;
        if !est.err.is_finite() {
            self.h = 0.1 * h;
            return;
        }
        let mut factor = 0.5;
        if fails >= 3 {
            self.k = 1;
        }
        if fails > 3 && 0.5 < 0.25 * est.erk {
            factor = (0.5 / est.erk).sqrt();
        }
        self.h = factor * h;
    }
}

/// Square table of polynomial coefficients, `[i][m]` = [σᵐ] of the i-th polynomial.
type PolyTable = [[f64; COLS + 1]; COLS + 1];

/// INTRP's integration coefficients gᵢ(hᵢ), i = 1…`ki`, as polynomials in σ = hᵢ/h into
/// `g` (`g[i][m]` = [σᵐ] gᵢ; `w` is scratch). Same recurrence as INTRP (w ← γw − ηw₊₁ with
/// γ = (hᵢ + ψⱼ₋₂)/ψⱼ₋₁, η = hᵢ/ψⱼ₋₁, both linear in σ), carried out on coefficient arrays;
/// only rows 1…ki and columns 0…ki−1 are written.
fn intrp_coefficients(psi: &[f64; COLS], h: f64, ki: usize, w: &mut PolyTable, g: &mut PolyTable) {
    for i in 1..=ki + 1 {
        w[i][..=ki].fill(0.0);
    }
    for i in 1..=ki {
        w[i][0] = 1.0 / i as f64;
    }
    g[1][..ki].fill(0.0);
    g[1][0] = 1.0;
    let mut term = 0.0;
    for j in 2..=ki {
        let (a, b) = (h / psi[j - 1], term / psi[j - 1]);
        for i in 1..=ki + 1 - j {
            // Degree j-2 -> j-1; descending m reads the old lower coefficients.
            for m in (0..j).rev() {
                let lower = if m > 0 {
                    w[i][m - 1] - w[i + 1][m - 1]
                } else {
                    0.0
                };
                w[i][m] = b * w[i][m] + a * lower;
            }
        }
        g[j][..ki].copy_from_slice(&w[1][..ki]);
        term = psi[j - 1];
    }
}

impl<S: OdeSystem + ?Sized> Stepper<S> for Adams {
    fn reset(&mut self, sys: &mut S, t0: f64, y0: &[f64]) {
        assert_eq!(y0.len(), self.n, "state length differs from the stepper's");
        self.t = t0;
        self.y.copy_from_slice(y0);
        self.start(sys);
    }

    fn step(&mut self, sys: &mut S, t_stop: f64) -> Result<(), OdeError> {
        if !self.initialized {
            self.start(sys);
        }
        if self.bad_start {
            return Err(OdeError::NonFinite { t: self.t });
        }
        if self.t >= t_stop {
            return Ok(());
        }
        let (mut streak, mut fails) = (0u32, 0u32);
        loop {
            let at = plan_attempt(
                self.h,
                &mut self.attempts,
                &self.opts,
                0,
                self.t,
                t_stop,
                streak,
            )?;
            let (h, last) = (at.h, at.last);
            let t_new = if last { t_stop } else { self.t + h };
            self.prepare(h);
            self.predict(h);
            sys.rhs(t_new, &self.p, &mut self.yp);
            self.stats.rhs_evals += 1;
            let mut est = self.estimate(sys, h);
            if est.err <= 1.0 {
                if self.correct(sys, h, t_new) {
                    self.accept(h, t_new, &est, last);
                    return Ok(());
                }
                est.err = f64::NAN;
            }
            if est.err.is_finite() {
                streak = 0;
                fails += 1;
            } else {
                streak += 1;
                if streak > MAX_NONFINITE_RETRIES {
                    self.restore(h);
                    return Err(OdeError::NonFinite { t: self.t });
                }
            }
            self.reject(h, &est, fails);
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
        if self.kold == 0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let (n, ki) = (self.n, self.kold + 1);
        out.copy_from_slice(&self.dense[ki * n..(ki + 1) * n]);
        let sigma = (t - self.t) / self.dense_h;
        for m in (0..=self.kold).rev() {
            let c = &self.dense[m * n..(m + 1) * n];
            out.iter_mut().zip(c).for_each(|(o, c)| *o = *o * sigma + c);
        }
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

#[cfg(test)]
mod tests {
    use super::super::test_problems::*;
    use super::super::{solve_until, Direction, EventLocator, StopReason};
    use super::*;
    use std::f64::consts::PI;

    /// y' = p(t) with p a polynomial (coefficients of 1, t, t², …): y = P(t), P' = p.
    struct PolyRate {
        c: Vec<f64>,
    }

    impl PolyRate {
        fn antiderivative(&self, t: f64) -> f64 {
            let mut s = 0.0;
            for (j, c) in self.c.iter().enumerate() {
                s += c * t.powi(j as i32 + 1) / (j + 1) as f64;
            }
            s
        }
    }

    impl OdeSystem for PolyRate {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, _y: &[f64], dydt: &mut [f64]) {
            dydt[0] = self.c.iter().rev().fold(0.0, |acc, c| acc * t + c);
        }
    }

    /// Runs the oscillator with steps of size `h` at order ≤ `k`: the start takes steps of
    /// h/2^20 and doubles them (phase 1) until h_max = h, so its error is negligible.
    fn fixed_order_error(k: usize, h: f64) -> f64 {
        let opts = StepperOptions {
            h_init: Some(h / 1048576.0),
            h_max: h,
            ..StepperOptions::with_tol(1e6, 1e6)
        };
        fixed_step_error(&mut Adams::with_max_order(2, opts, k), 20.0)
    }

    #[test]
    fn fixed_order_convergence() {
        // PECE with local extrapolation: predictor order k, corrector order k+1, so the global
        // error falls like h^(k+1): halving h divides it by 2^(k+1) (8, 16, 32 for k = 2, 3,
        // 4). Bounds ±30 % on the ratio.
        for k in 2..=4 {
            let (e1, e2) = (fixed_order_error(k, 0.1), fixed_order_error(k, 0.05));
            let expect = 2f64.powi(k as i32 + 1);
            let ratio = e1 / e2;
            assert!(
                ratio > 0.7 * expect && ratio < 1.3 * expect,
                "k = {k}: ratio {ratio}, errors {e1:e} {e2:e}"
            );
        }
    }

    #[test]
    fn exact_on_polynomials_up_to_its_order() {
        // y' = p(t), deg p = 5: once the order k of a step is >= 5 the Adams-Moulton corrector
        // (which interpolates f at k+1 points) integrates p exactly, so every such step's
        // increment and its dense output at the midpoint equal the exact P(b) - P(a) and
        // P(mid) to rounding.
        let mut sys = PolyRate {
            c: vec![1.0, 1.0, -1.0, 0.5, -0.1, 0.01],
        };
        let opts = StepperOptions {
            h_max: 0.5,
            ..StepperOptions::with_tol(1e-10, 1e-10)
        };
        let mut st = Adams::new(1, opts);
        st.reset(&mut sys, 0.0, &[0.0]);
        let mut exact_steps = 0;
        let mut mid = [0.0];
        while Stepper::<PolyRate>::t(&st) < 30.0 {
            let y0 = st.y[0];
            st.step(&mut sys, 30.0).unwrap();
            let (a, b) = (st.t_prev, st.t);
            if st.order() < 5 {
                continue;
            }
            exact_steps += 1;
            let scale = 1.0 + sys.antiderivative(b).abs();
            let inc = sys.antiderivative(b) - sys.antiderivative(a);
            assert!(
                ((st.y[0] - y0) - inc).abs() < 1e-13 * scale,
                "step [{a}, {b}]"
            );
            let tm = 0.5 * (a + b);
            Stepper::<PolyRate>::interpolate(&st, tm, &mut mid);
            let want = y0 + sys.antiderivative(tm) - sys.antiderivative(a);
            assert!((mid[0] - want).abs() < 1e-13 * scale, "mid of [{a}, {b}]");
        }
        assert!(exact_steps > 20, "{exact_steps}");
    }

    #[test]
    fn tolerance_proportionality() {
        // Global error falls with the tolerance: 3 decades of tolerance give > 2 decades.
        let e = |tol| adaptive_error(&mut Adams::new(2, StepperOptions::with_tol(tol, tol)), 20.0);
        let (e1, e2) = (e(1e-5), e(1e-8));
        assert!(e1 / e2 > 100.0, "{e1} {e2}");
        assert!(e2 < 1e-6, "{e2}");
    }

    #[test]
    fn dense_output_mid_step() {
        // The interpolant is of order k+1 and meets both ends of each step (checked by the
        // helper to 1e-12); its local error at mid-step is of the size of the tolerance (a
        // linear interpolant would give ~1e-3 with these steps).
        let worst = dense_output_worst(&mut Adams::new(2, StepperOptions::with_tol(1e-8, 1e-8)));
        assert!(worst < 50.0 * 1e-8, "{worst}");
    }

    #[test]
    fn events_located_on_dense_output() {
        // x = cos t crosses zero falling at pi/2 and rising at 3 pi/2 (exact).
        let mut sys = SplitOscillator::new(1.0, 0.5);
        let mut st = Adams::new(2, StepperOptions::with_tol(1e-10, 1e-10));
        let mut loc = EventLocator::new(2, 1);
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let ev = |_: &mut SplitOscillator, _t: f64, y: &[f64], g: &mut [f64]| g[0] = y[0];
        for (dir, want) in [
            (Direction::Falling, PI / 2.0),
            (Direction::Rising, 1.5 * PI),
        ] {
            let r = solve_until(&mut st, &mut sys, 10.0, &[dir], 1e-12, ev, &mut loc).unwrap();
            let StopReason::RootFound { t, .. } = r else {
                panic!("no root")
            };
            assert!((t - want).abs() < 1e-9, "{t} vs {want}");
            let mut y = [0.0; 2];
            Stepper::<SplitOscillator>::interpolate(&st, t, &mut y);
            st.reset(&mut sys, t, &y);
        }
    }

    /// The unit harmonic oscillator and a stepper reset to its initial state.
    fn started_oscillator(opts: StepperOptions) -> (HarmonicOscillator, Adams) {
        let mut sys = HarmonicOscillator::new(1.0);
        let mut st = Adams::new(2, opts);
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        (sys, st)
    }

    #[test]
    fn stats_and_counts() {
        let (mut sys, mut st) = started_oscillator(StepperOptions::with_tol(1e-8, 1e-8));
        while Stepper::<HarmonicOscillator>::t(&st) < 10.0 {
            st.step(&mut sys, 10.0).unwrap();
        }
        let s = Stepper::<HarmonicOscillator>::stats(&st);
        // 2 evaluations in reset (f0, first-step estimate), 2 per accepted step (P-E, C-E),
        // 1 per rejected attempt (rejected after P-E; nothing here is non-finite).
        assert_eq!(s.rhs_evals, 2 + 2 * s.steps + s.rejected);
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.steps > 10 && s.steps < 1000, "{s:?}");
        assert_eq!(Stepper::<HarmonicOscillator>::t(&st), 10.0);
        // Energy omega^2/2 = 0.5 kept to the tolerance's order.
        assert!((sys.energy(&st.y) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn reset_restarts_at_order_one() {
        let (mut sys, mut st) = started_oscillator(StepperOptions::with_tol(1e-8, 1e-8));
        for _ in 0..30 {
            st.step(&mut sys, 100.0).unwrap();
        }
        assert!(st.order() >= 4, "{}", st.order());
        let h_run = st.h_next();
        let (t, y) = (st.t, [st.y[0], st.y[1]]);
        st.reset(&mut sys, t, &y);
        assert_eq!(st.order(), 0);
        assert!(st.h_next() < h_run, "{} vs {h_run}", st.h_next());
        st.step(&mut sys, 100.0).unwrap();
        assert_eq!(st.order(), 1);
        st.step(&mut sys, 100.0).unwrap();
        assert_eq!(st.order(), 2);
    }

    #[test]
    fn step_budget_counts_attempts_since_reset() {
        let opts = StepperOptions {
            max_steps: 5,
            ..StepperOptions::with_tol(1e-8, 1e-8)
        };
        let (mut sys, mut st) = started_oscillator(opts);
        let err = loop {
            if let Err(e) = st.step(&mut sys, 100.0) {
                break e;
            }
        };
        assert!(matches!(err, OdeError::TooManySteps { max_steps: 5, .. }));
        let s = Stepper::<HarmonicOscillator>::stats(&st);
        assert_eq!(s.steps + s.rejected, 5);
        // A reset gives a new budget.
        let (t, y) = (st.t, [st.y[0], st.y[1]]);
        st.reset(&mut sys, t, &y);
        assert!(st.step(&mut sys, 100.0).is_ok());
    }

    #[test]
    fn stiff_split_against_reference() {
        // The tether-like split problem: at rtol 1e-8 the state at t_end agrees with DOP853
        // at 1e-13 to well within 1e-5 (the global error of a tolerance-controlled method is
        // a modest multiple of the tolerance times the number of steps).
        let mut sys = StiffSplit::default();
        let t_end = sys.t_end;
        let reference = sys.reference(t_end);
        let mut st = Adams::new(6, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        while Stepper::<StiffSplit>::t(&st) < t_end {
            st.step(&mut sys, t_end).unwrap();
        }
        let worst = (0..6)
            .map(|i| (st.y[i] - reference[i]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn failures_reported() {
        check_failures(|| Adams::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }
}
