//! Exponential Runge–Kutta method [`ExpRk43`] for [`SplitSystem`]s y' = A y + N(t, y) with
//! constant A: Hochbruck & Ostermann's five-stage method of stiff order 4 (SIAM J. Numer.
//! Anal. 43 (2005) 1069–1090, eq. (5.19)), which treats A exactly through the φ-functions of
//! [`phi`](super::phi), with an embedded third-order solution from its first four stages, and
//! the method's natural continuous extension as dense output.
//!
//! With Dᵢ = N(t + cᵢh, Uᵢ) − N(t, y), F = A y + N(t, y) = f(t, y), ψₖ(τ) = τᵏφₖ(τA) and
//! c = (0, ½, ½, 1, ½):
//!
//! ```text
//! U₂ = y + ψ₁(h/2) F
//! U₃ = y + ψ₁(h/2) F + ψ₂(h/2) 4D₂/h
//! U₄ = y + ψ₁(h) F + ψ₂(h) (D₂ + D₃)/h
//! U₅ = y + ψ₁(h/2) F + ψ₂(h/2) (2E + D₄)/h − ψ₃(h/2) 4E/h² + ψ₂(h) E/(4h) − ψ₃(h) E/h²,
//!      E = D₂ + D₃ − D₄
//! y₁ = y + ψ₁(h) F + ψ₂(h) (4D₅ − D₄)/h + ψ₃(h) (4D₄ − 8D₅)/h²
//! ŷ₁ = y + ψ₁(h) F + ψ₂(h) (2D₂ + 2D₃ − D₄)/h + ψ₃(h) (4D₄ − 4D₂ − 4D₃)/h²
//! ```
//!
//! (the published coefficients a₅₂ = ½φ₂(h/2) − φ₃(h) + ¼φ₂(h) − ½φ₃(h/2), a₅₄ = ¼φ₂(h/2) − a₅₂,
//! b₄ = −φ₂ + 4φ₃, b₅ = 4φ₂ − 8φ₃, rewritten with ψ). The embedded weights
//! b̂ = (φ₁ − 3φ₂ + 4φ₃, 2φ₂ − 4φ₃, 2φ₂ − 4φ₃, −φ₂ + 4φ₃, 0) satisfy the stiff order conditions
//! of order 3 (Σb̂ᵢ = φ₁, Σb̂ᵢcᵢ = φ₂, Σb̂ᵢcᵢ²/2 = φ₃, and b̂₂ = b̂₃ makes Σb̂ᵢJψ₂,ᵢ vanish
//! because ψ₂,₂ = −ψ₂,₃), so y₁ − ŷ₁ = ψ₂(h) 2W/h − ψ₃(h) 4W/h², W = 2N₅ − N₂ − N₃, is an
//! O(h⁴) error estimate. The dense output
//! y(t + θh) = y + ψ₁(θh) F + ψ₂(θh)(4D₅ − D₄)/h + ψ₃(θh)(4D₄ − 8D₅)/h²
//! (the weights with φₖ(hA) → θᵏφₖ(θhA)) is of order 3, exact for N constant in t, and meets
//! y₁ at θ = 1.
//!
//! Exact for any step size when N is constant (the quasi-static response of A to a constant
//! load), so the step size follows the variation of N rather than the eigenvalues of A.
//!
//! The linear part used is the system's A plus the Jacobian of N with respect to the
//! variables of A's active block, by forward differences at each reset (one evaluation of N
//! per active variable; see `refine`). For the tether model that moves the reel-rate feedback
//! of the torque law and the fast part of the thrust into the exact part; without it N
//! oscillates with the modes and the steps shrink to a few seconds.

// Index loops mirror the published formulas.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{
    add_matvec, all_finite, checked_error_norm, Adaptive, ControlParams, RkScheme, SchemeInfo, Step,
};
use super::kernels::{pack_submatrix, packed_matvec};
use super::phi::{PhiBlock, PhiSet};
use super::{SplitSystem, Stats};
use std::cell::RefCell;

/// The driver rounds step sizes down to 2^(k/4) s, so that the φ-functions of a few sizes
/// serve most steps (at most 16 % below the controller's proposal).
const STEPS_PER_DOUBLING: u32 = 4;

/// Number of step sizes whose φ-functions are kept.
const CACHED_SIZES: usize = 8;

/// Stage nodes.
const C: [f64; 5] = [0.0, 0.5, 0.5, 1.0, 0.5];

/// The fractions of a step at which the event locator (½) and the run's tracker (¼, ½, ¾)
/// interpolate every step: their φ-functions are computed with the step's own
/// ([`StepSets`]), so these interpolations cost products, not a new matrix function each.
const DENSE_FRACTIONS: [f64; 3] = [0.25, 0.5, 0.75];

/// A requested θ within this of a fraction in [`DENSE_FRACTIONS`] is served at that fraction:
/// the dense output then moves by at most 10⁻¹⁰·h·|y'|, far below its own O(h⁴) error; the
/// difference only comes from rounding in θ = (t − t₀)/h.
const FRACTION_SNAP: f64 = 1e-10;

/// Hochbruck–Ostermann exponential Runge–Kutta 4(3) under the shared [`Adaptive`] driver.
///
/// Work per accepted step: 5 evaluations of `nonlinear` (4 per rejected retry; the first
/// stage of the next step is evaluated when a step is accepted, so a driver's event check at
/// the step end finds it in its cache), 12 products of a ψₖ of the active block of A with a
/// vector per attempt, and, whenever h takes a value not among the last eight (the driver
/// keeps h on the grid 2^(k/4) s), one computation of the φ-functions at h/4 with three
/// combinations for h/2, 3h/4 and h ([`StepSets`]). `Stats::rhs_evals` counts
/// `nonlinear` calls. Controller: safety 0.9, ratio in [0.2, 5], exponent 1/4.
/// An `interpolate` at ¼, ½ or ¾ of a step (the event locator's and the tracker's points)
/// uses the step's sets (3 products, 2 at ½, once per step: the value is kept); elsewhere
/// (root finding, the tracker's dip search, the locator's refinement) it advances the
/// solution at the nearest quarter of the step by the Taylor series on vectors
/// ([`PhiBlock::advance`], a few dozen matrix–vector products), and only when that series
/// declines (‖δA‖₁ > 4 with δ up to h/8) computes the φ-functions at θh (about 40 small
/// matrix products).
pub type ExpRk43 = Adaptive<ExpRk43Scheme>;

/// The stages, error estimate and dense output of [`ExpRk43`].
#[derive(Clone, Debug)]
pub struct ExpRk43Scheme {
    n: usize,
    /// The linear part in use: the system's A plus `da`.
    a: Vec<f64>,
    /// ∂N/∂y in the columns of the active block of the system's A (all rows), by forward
    /// differences at the last reset (row-major n×n, zero in the other columns); subtracted
    /// from N as `da · y`.
    da: Vec<f64>,
    block: PhiBlock,
    /// ψ at h/4, h/2, 3h/4 and h for the current step size.
    sets: StepSets,
    /// Earlier step sizes' sets, reused when the step size returns to one of them (the driver
    /// keeps h on a geometric grid for this method).
    cache: [StepSets; CACHED_SIZES],
    cache_next: usize,
    /// `da` packed for the products of `eval_n`.
    shift: Shift,
    /// N(t, y) at the start of the step, then N at stages 2..5.
    n1: Vec<f64>,
    nk: [Vec<f64>; 4],
    /// f(t, y) = A y + N(t, y).
    f1: Vec<f64>,
    /// y + ψ₁(h/2) F and y + ψ₁(h) F of the current attempt.
    y_half: Vec<f64>,
    y_full: Vec<f64>,
    /// Stage vectors, the weights of ψ₂ and ψ₃ in a combination, and the error estimate.
    u: Vec<f64>,
    w: [Vec<f64>; 2],
    err: Vec<f64>,
    /// Dense output: y_prev, F, the ψ₂ and ψ₃ vectors, the step size; `dense_half` is
    /// y_prev + ψ₁(h/2) F, the start of the midpoint's sum.
    dense: [Vec<f64>; 4],
    dense_half: Vec<f64>,
    dense_h: f64,
    /// Scratch of `interpolate` (which takes `&self`).
    interp: RefCell<Interp>,
}

/// The columns of `da` that can be non-zero (those of A's touched indices), packed
/// column-major with `stride` rows (n rounded up to a multiple of 4) for [`packed_matvec`].
#[derive(Clone, Debug)]
struct Shift {
    n: usize,
    cols: Vec<usize>,
    packed: Vec<f64>,
    stride: usize,
    /// da · y (scratch of `subtract`).
    product: Vec<f64>,
}

impl Shift {
    fn new(n: usize) -> Self {
        let stride = n.next_multiple_of(4).max(4);
        Shift {
            n,
            cols: Vec::with_capacity(n),
            packed: vec![0.0; stride * n],
            stride,
            product: vec![0.0; stride],
        }
    }

    /// No shift: `subtract` does nothing.
    fn clear(&mut self) {
        self.cols.clear();
    }

    /// Packs the columns `cols` of the n×n row-major `da`.
    fn set(&mut self, da: &[f64], cols: &[usize]) {
        self.cols.clear();
        self.cols.extend_from_slice(cols);
        pack_submatrix(self.n, da, 0..self.n, cols, self.stride, &mut self.packed);
    }

    /// out −= da · y (each row's sum over the columns in order).
    fn subtract(&mut self, y: &[f64], out: &mut [f64]) {
        let k = self.cols.len();
        if k == 0 {
            return;
        }
        let packed = &self.packed[..self.stride * k];
        packed_matvec(self.stride, packed, &self.cols, y, &mut self.product);
        for (o, d) in out.iter_mut().zip(&self.product) {
            *o -= d;
        }
    }
}

/// What `interpolate` computes with: the dense output at the quarters of the last accepted
/// step once computed (the tracker and the event locator both ask for the midpoint), and,
/// away from the quarters, the φ-functions at θh or the solution at the nearest quarter and
/// the one advanced from there.
#[derive(Clone, Debug)]
struct Interp {
    /// The dense output at [`DENSE_FRACTIONS`], where `known`.
    quarters: [Vec<f64>; 3],
    known: [bool; 3],
    block: PhiBlock,
    ps: PhiSet,
    x0: Vec<f64>,
    x: Vec<f64>,
}

/// ψ at the quarters of one step size h: the stages use h/2 and h, the dense output at the
/// [`DENSE_FRACTIONS`] all four. One matrix function (at h/4) and three combinations.
#[derive(Clone, Debug)]
struct StepSets {
    quarter: PhiSet,
    half: PhiSet,
    three_quarters: PhiSet,
    full: PhiSet,
}

impl StepSets {
    fn new(dim: usize) -> Self {
        StepSets {
            quarter: PhiSet::new(dim),
            half: PhiSet::new(dim),
            three_quarters: PhiSet::new(dim),
            full: PhiSet::new(dim),
        }
    }

    /// The sets for step size `h`: ψ(h/4) by the series, ψ(h/2) and ψ(h) by doubling,
    /// ψ(3h/4) = ψ(h/2 + h/4) by the addition formula.
    fn compute(&mut self, block: &mut PhiBlock, h: f64) {
        block.compute(0.25 * h, &mut self.quarter);
        block.double_from(&self.quarter, &mut self.half);
        block.double_from(&self.half, &mut self.full);
        block.add_from(&self.half, &self.quarter, &mut self.three_quarters);
    }

    /// Forgets the step size (after A changed): `full.tau` is the key every lookup compares.
    fn clear(&mut self) {
        self.full.tau = f64::NAN;
    }

    /// The set at fraction θ of the step, if θ is one of the quarters.
    fn at_fraction(&self, theta: f64) -> Option<&PhiSet> {
        quarter_index(theta).map(|k| self.at_quarter(k))
    }

    /// The set at `DENSE_FRACTIONS[k]`.
    fn at_quarter(&self, k: usize) -> &PhiSet {
        [&self.quarter, &self.half, &self.three_quarters][k]
    }
}

/// The index in [`DENSE_FRACTIONS`] of the fraction θ snaps to, if any.
fn quarter_index(theta: f64) -> Option<usize> {
    DENSE_FRACTIONS
        .iter()
        .position(|f| (theta - f).abs() <= FRACTION_SNAP)
}

impl SchemeInfo for ExpRk43Scheme {
    /// Intended for small dense A (dim <= ~50).
    fn new(dim: usize) -> Self {
        let v = || vec![0.0; dim];
        ExpRk43Scheme {
            n: dim,
            a: vec![0.0; dim * dim],
            da: vec![0.0; dim * dim],
            block: PhiBlock::new(dim),
            sets: StepSets::new(dim),
            cache: std::array::from_fn(|_| StepSets::new(dim)),
            cache_next: 0,
            shift: Shift::new(dim),
            n1: v(),
            nk: [v(), v(), v(), v()],
            f1: v(),
            y_half: v(),
            y_full: v(),
            u: v(),
            w: [v(), v()],
            err: v(),
            dense: [v(), v(), v(), v()],
            dense_half: v(),
            dense_h: 0.0,
            interp: RefCell::new(Interp {
                quarters: [v(), v(), v()],
                known: [false; 3],
                block: PhiBlock::new(dim),
                ps: PhiSet::new(dim),
                x0: vec![0.0; dim],
                x: vec![0.0; dim],
            }),
        }
    }
    fn control() -> ControlParams {
        ControlParams {
            step_grid: STEPS_PER_DOUBLING,
            ..ControlParams::SPLIT_ORDER4
        }
    }
}

impl ExpRk43Scheme {
    /// N'(t, y) = N(t, y) − `da` · y, the nonlinear part that goes with `a`.
    fn eval_n<S: SplitSystem + ?Sized>(
        sys: &mut S,
        shift: &mut Shift,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) {
        sys.nonlinear(t, y, out);
        shift.subtract(y, out);
    }

    /// Moves the linearisation of N with respect to the variables of A's active block into A:
    /// one forward difference of N per active index at (t, y), with N(t, y) already in `n1`
    /// (counted in `rhs_evals`). Any linear part is legitimate (the method integrates
    /// f = A'y + (f − A'y) for any constant A'); this one takes out of N the terms in which the
    /// fast variables would make N oscillate at A's frequencies — for the tether, the reel-rate
    /// feedback of the torque law acting through the mass matrix, and the fast part of the
    /// thrust and impulse rates. A non-finite difference leaves A as the system gave it.
    fn refine<S: SplitSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        stats: &mut Stats,
    ) {
        let n = self.n;
        self.da.fill(0.0);
        self.shift.clear();
        for &j in self.block.touched() {
            let d = f64::EPSILON.sqrt() * y[j].abs().max(1.0);
            self.u.copy_from_slice(y);
            self.u[j] += d;
            let d = self.u[j] - y[j];
            sys.nonlinear(t, &self.u, &mut self.err);
            stats.rhs_evals += 1;
            for i in 0..n {
                self.da[i * n + j] = (self.err[i] - self.n1[i]) / d;
            }
        }
        if !all_finite(&self.da) {
            self.da.fill(0.0);
            return;
        }
        for (a, d) in self.a.iter_mut().zip(&self.da) {
            *a += d;
        }
        self.shift.set(&self.da, self.block.touched());
        // N' = N − da·y at the start point.
        self.shift.subtract(y, &mut self.n1);
        self.block.set(&self.a);
    }

    /// The sets for step size h, unless already there.
    fn prepare(&mut self, h: f64, stats: &mut Stats) {
        if self.sets.full.tau == h {
            return;
        }
        // Keep the current sets, then take cached ones for h or compute them.
        std::mem::swap(&mut self.cache[self.cache_next], &mut self.sets);
        self.cache_next = (self.cache_next + 1) % CACHED_SIZES;
        if let Some(k) = self.cache.iter().position(|c| c.full.tau == h) {
            std::mem::swap(&mut self.cache[k], &mut self.sets);
            return;
        }
        stats.matrix_functions += 1;
        self.sets.compute(&mut self.block, h);
    }

    /// Evaluates N at stage `k` (0-based, ≥ 1) from the state in `u`; D is kept in `nk`.
    fn stage<S: SplitSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, k: usize) {
        let d = &mut self.nk[k - 1];
        Self::eval_n(sys, &mut self.shift, t + C[k] * h, &self.u, d);
        for i in 0..self.n {
            d[i] -= self.n1[i];
        }
    }

    /// Stages 2–5 (their D = N − N₁ in `nk`). y + ψ₁(h/2) F (which is U₂) and y + ψ₁(h) F
    /// are formed once: U₃ and U₅ start from the first, U₄ and y₁ from the second.
    fn stages<S: SplitSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, y: &[f64]) {
        let n = self.n;
        let f = Some(&self.f1[..]);
        self.y_half.copy_from_slice(y);
        self.block
            .apply_add(&self.sets.half, [f, None, None], &mut self.y_half);
        self.y_full.copy_from_slice(y);
        self.block
            .apply_add(&self.sets.full, [f, None, None], &mut self.y_full);
        self.u.copy_from_slice(&self.y_half);
        self.stage(sys, t, h, 1);
        for i in 0..n {
            self.w[0][i] = 4.0 * self.nk[0][i] / h;
        }
        self.u.copy_from_slice(&self.y_half);
        self.block
            .apply_add(&self.sets.half, [None, Some(&self.w[0]), None], &mut self.u);
        self.stage(sys, t, h, 2);
        for i in 0..n {
            self.w[0][i] = (self.nk[0][i] + self.nk[1][i]) / h;
        }
        self.u.copy_from_slice(&self.y_full);
        self.block
            .apply_add(&self.sets.full, [None, Some(&self.w[0]), None], &mut self.u);
        self.stage(sys, t, h, 3);
        self.stage5_state(h);
        self.stage(sys, t, h, 4);
    }

    /// U₅ into `u`: a half-step and a full-step part.
    fn stage5_state(&mut self, h: f64) {
        let n = self.n;
        let h2 = h * h;
        let [w2, w3] = &mut self.w;
        for i in 0..n {
            let e = self.nk[0][i] + self.nk[1][i] - self.nk[2][i];
            w2[i] = (2.0 * e + self.nk[2][i]) / h;
            w3[i] = -4.0 * e / h2;
        }
        self.u.copy_from_slice(&self.y_half);
        self.block.apply_add(
            &self.sets.half,
            [None, Some(&self.w[0]), Some(&self.w[1])],
            &mut self.u,
        );
        for i in 0..n {
            let e = self.nk[0][i] + self.nk[1][i] - self.nk[2][i];
            self.w[0][i] = e / (4.0 * h);
            self.w[1][i] = -e / h2;
        }
        self.block.apply_add(
            &self.sets.full,
            [None, Some(&self.w[0]), Some(&self.w[1])],
            &mut self.u,
        );
    }

    /// y₁ into `y_new` and the error estimate into `err`.
    fn solution(&mut self, y_new: &mut [f64], h: f64) {
        let n = self.n;
        let h2 = h * h;
        let [w2, w3] = &mut self.w;
        for i in 0..n {
            let (d4, d5) = (self.nk[2][i], self.nk[3][i]);
            w2[i] = (4.0 * d5 - d4) / h;
            w3[i] = (4.0 * d4 - 8.0 * d5) / h2;
        }
        y_new.copy_from_slice(&self.y_full);
        self.block.apply_add(
            &self.sets.full,
            [None, Some(&self.w[0]), Some(&self.w[1])],
            y_new,
        );
        for i in 0..n {
            let wv = 2.0 * self.nk[3][i] - self.nk[0][i] - self.nk[1][i];
            self.w[0][i] = 2.0 * wv / h;
            self.w[1][i] = -4.0 * wv / h2;
        }
        self.err.fill(0.0);
        self.block.apply_add(
            &self.sets.full,
            [None, Some(&self.w[0]), Some(&self.w[1])],
            &mut self.err,
        );
    }
}

impl<S: SplitSystem + ?Sized> RkScheme<S> for ExpRk43Scheme {
    /// Reads A (and its active block), evaluates N(t, y) and f = A y + N.
    fn start(&mut self, sys: &mut S, t: f64, y: &[f64], stats: &mut Stats) -> bool {
        sys.linear_part(&mut self.a);
        let a_finite = self.block.set(&self.a);
        self.sets.clear();
        for c in &mut self.cache {
            c.clear();
        }
        self.da.fill(0.0);
        self.shift.clear();
        sys.nonlinear(t, y, &mut self.n1);
        stats.rhs_evals += 1;
        if a_finite && all_finite(&self.n1) && all_finite(y) {
            self.refine(sys, t, y, stats);
        }
        let interp = self.interp.get_mut();
        interp.block.set(&self.a);
        interp.known = [false; 3];
        self.f1.copy_from_slice(&self.n1);
        add_matvec(&self.a, y, &mut self.f1);
        self.dense[0].copy_from_slice(y);
        for d in &mut self.dense[1..] {
            d.fill(0.0);
        }
        self.dense_h = 0.0;
        a_finite && all_finite(&self.n1)
    }

    fn start_derivative(&self, f0: &mut [f64]) {
        f0.copy_from_slice(&self.f1);
    }

    fn eval_full(&mut self, sys: &mut S, t: f64, y: &[f64], f: &mut [f64]) {
        Self::eval_n(sys, &mut self.shift, t, y, f);
        add_matvec(&self.a, y, f);
    }

    fn attempt(&mut self, sys: &mut S, at: &Step<'_>, yn: &mut [f64], stats: &mut Stats) -> f64 {
        self.prepare(at.h, stats);
        self.stages(sys, at.t, at.h, at.y);
        stats.rhs_evals += 4;
        self.solution(yn, at.h);
        checked_error_norm(sys, &self.err, at.y, yn, &at.tol)
    }

    /// Stores the dense output and evaluates the next step's N and f at the new point.
    /// Returns false if N there is non-finite.
    fn accept(&mut self, sys: &mut S, at: &Step<'_>, y_new: &[f64], stats: &mut Stats) -> bool {
        // Next N₁ into u (scratch) before committing anything.
        Self::eval_n(sys, &mut self.shift, at.t_new, y_new, &mut self.u);
        stats.rhs_evals += 1;
        if !all_finite(&self.u) {
            return false;
        }
        let h = at.h;
        let [d0, d1, d2, d3] = &mut self.dense;
        d0.copy_from_slice(at.y);
        d1.copy_from_slice(&self.f1);
        let h2 = h * h;
        for i in 0..self.n {
            let (d4, d5) = (self.nk[2][i], self.nk[3][i]);
            d2[i] = (4.0 * d5 - d4) / h;
            d3[i] = (4.0 * d4 - 8.0 * d5) / h2;
        }
        self.dense_half.copy_from_slice(&self.y_half);
        self.dense_h = h;
        self.interp.get_mut().known = [false; 3];
        self.n1.copy_from_slice(&self.u);
        self.f1.copy_from_slice(&self.n1);
        add_matvec(&self.a, y_new, &mut self.f1);
        true
    }

    fn interpolate(&self, theta: f64, out: &mut [f64]) {
        let [d0, d1, d2, d3] = &self.dense;
        out.copy_from_slice(d0);
        if self.dense_h == 0.0 || theta == 0.0 {
            return;
        }
        let mut guard = self.interp.borrow_mut();
        let Interp {
            quarters,
            known,
            block,
            ps,
            x0,
            x,
        } = &mut *guard;
        let d = [Some(&d1[..]), Some(&d2[..]), Some(&d3[..])];
        // The stepper's sets are those of the last attempted h, which is the accepted step's.
        let sets = (self.sets.full.tau == self.dense_h).then_some(&self.sets);
        if let Some((sets, k)) = sets.zip(quarter_index(theta)) {
            if !known[k] {
                let q = &mut quarters[k];
                if k == 1 {
                    q.copy_from_slice(&self.dense_half);
                    block.apply_add(sets.at_quarter(k), [None, d[1], d[2]], q);
                } else {
                    q.copy_from_slice(d0);
                    block.apply_add(sets.at_quarter(k), d, q);
                }
                known[k] = true;
            }
            out.copy_from_slice(&quarters[k]);
            return;
        }
        // From the nearest quarter of the step, whose ψ are at hand, by the series on vectors.
        if let Some(sets) = sets {
            let f = (4.0 * theta).round().clamp(0.0, 4.0) / 4.0;
            x0.fill(0.0);
            if let Some(set) = sets.at_fraction(f).or((f == 1.0).then_some(&sets.full)) {
                block.apply_add(set, d, x0);
            }
            let h = self.dense_h;
            if block.advance(f * h, x0, [d1, d2, d3], (theta - f) * h, x) {
                for (o, xi) in out.iter_mut().zip(x.iter()) {
                    *o += xi;
                }
                return;
            }
        }
        block.compute(theta * self.dense_h, ps);
        block.apply_add(ps, d, out);
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::*;
    use super::super::{
        solve_until, Direction, EventLocator, OdeSystem, Stepper, StepperOptions, StopReason,
    };
    use super::*;

    #[test]
    fn fixed_step_order_four() {
        // NonlinearSplit has the exact solution x = 1/(1 + t), v = exp(-t) (see its doc); with
        // N nonlinear the refinement cannot make the problem linear, so the classical order
        // shows: halving h must cut the error by ~2^4 = 16.
        let errs: Vec<f64> = [0.2, 0.1, 0.05]
            .iter()
            .map(|&h| {
                let mut sys = NonlinearSplit::default();
                let init = sys.y0();
                let (y, _) = run_to(&mut ExpRk43::new(2, fixed_opts(h)), &mut sys, &init, 4.0);
                let ex = sys.exact(4.0);
                (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs())
            })
            .collect();
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(ratio > 12.0 && ratio < 20.0, "ratio {ratio}, errs {errs:?}");
        }
    }

    #[test]
    fn linear_problems_exact_for_any_step() {
        // A linear system with a constant load is integrated exactly (to round-off) whatever
        // the step: the harmonic oscillator over 50 periods in 3 steps, and the split oscillator
        // whose N = -(1 - alpha) w^2 x is linear (moved into A at reset).
        let t_end = 100.0 * std::f64::consts::PI;
        let mut ho = HarmonicOscillator::new(1.0);
        let init = ho.y0();
        let (y, _) = run_to(
            &mut ExpRk43::new(2, fixed_opts(t_end / 3.0)),
            &mut ho,
            &init,
            t_end,
        );
        let mut ex = [0.0; 2];
        ho.exact(t_end, &mut ex);
        assert!(
            (y[0] - ex[0]).abs() < 1e-11 && (y[1] - ex[1]).abs() < 1e-11,
            "{y:?}"
        );
        let mut so = SplitOscillator::new(1.0, 0.5);
        let init = so.y0();
        let (y, _) = run_to(
            &mut ExpRk43::new(2, fixed_opts(t_end / 7.0)),
            &mut so,
            &init,
            t_end,
        );
        so.exact(t_end, &mut ex);
        assert!(
            (y[0] - ex[0]).abs() < 1e-9 && (y[1] - ex[1]).abs() < 1e-9,
            "{y:?}"
        );
        // Free fall (nilpotent A, constant N): exact in one step.
        let mut ff = FreeFall::new(9.81, 100.0);
        let init = ff.y0();
        let (y, _) = run_to(&mut ExpRk43::new(2, fixed_opts(3.0)), &mut ff, &init, 3.0);
        assert!((y[0] - (100.0 - 0.5 * 9.81 * 9.0)).abs() < 1e-12, "{y:?}");
    }

    #[test]
    fn stiff_split_far_fewer_steps_than_dopri5_with_forcing_in_either_part() {
        // The fast damped oscillator driven slowly (see StiffSplit); measured at tol 1e-4:
        // ExpRk43 7 steps, Dopri5 752 (stability-limited). Unlike the IMEX Ark436, the
        // exponential method is as good with the forcing in N as in A.
        for forcing_in_a in [true, false] {
            let sys0 = StiffSplit {
                forcing_in_a,
                ..Default::default()
            };
            let reference = sys0.reference(sys0.t_end);
            let tol = 1e-4;
            let mut st = ExpRk43::new(6, StepperOptions::with_tol(tol, tol));
            let mut sys = sys0.clone();
            let (y, _) = run_to(&mut st, &mut sys, &sys0.y0(), sys0.t_end);
            let err = (0..6)
                .map(|i| (y[i] - reference[i]).abs() / (1.0 + reference[i].abs()))
                .fold(0.0, f64::max);
            let s = Stepper::<StiffSplit>::stats(&st);
            assert!(s.steps < 752 / 20, "{forcing_in_a}: {s:?}");
            // Global error over ~320 fast periods in 7 steps of ~290 s: measured 1.7e-3 (RMS
            // local tolerance per step, summed over the steps); an O(1) error would mean the
            // fast mode is not treated exactly.
            assert!(err < 30.0 * tol, "{forcing_in_a}: {err}");
        }
    }

    #[test]
    fn dense_output_mid_step() {
        let worst = dense_output_worst(&mut ExpRk43::new(2, StepperOptions::with_tol(1e-8, 1e-8)));
        // The oscillator is linear, so the dense output is exact up to round-off.
        assert!(worst < 1e-10, "{worst}");
        // A nonlinear N: the order-3 continuous extension at quarter points against the exact
        // flow from the step's starting state (x0/(1 + x0 s), v0 exp(-s)), so global error does
        // not enter.
        let mut sys = NonlinearSplit::default();
        let mut st = ExpRk43::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let (mut worst, mut y) = (0.0f64, [0.0; 2]);
        while Stepper::<NonlinearSplit>::t(&st) < 4.0 {
            let y0 = Stepper::<NonlinearSplit>::y(&st).to_vec();
            st.step(&mut sys, 4.0).unwrap();
            let (a, b) = (
                Stepper::<NonlinearSplit>::t_prev(&st),
                Stepper::<NonlinearSplit>::t(&st),
            );
            for q in [0.25, 0.5, 0.75] {
                let t = a + q * (b - a);
                Stepper::<NonlinearSplit>::interpolate(&st, t, &mut y);
                let sd = t - a;
                let ex = [y0[0] / (1.0 + y0[0] * sd), y0[1] * (-sd).exp()];
                worst = worst.max((y[0] - ex[0]).abs()).max((y[1] - ex[1]).abs());
                // The quarters come from the step's kept sets; just off a quarter (beyond
                // FRACTION_SNAP) the φ-functions are computed afresh: the two must agree to
                // the slope times the offset.
                let off = a + (q + 3.0 * FRACTION_SNAP) * (b - a);
                let mut y_off = [0.0; 2];
                Stepper::<NonlinearSplit>::interpolate(&st, off, &mut y_off);
                for i in 0..2 {
                    assert!(
                        (y_off[i] - y[i]).abs() < 1e-9,
                        "θ = {q}: {y_off:?} vs {y:?}"
                    );
                }
            }
        }
        // Order 3: local error O(h^4) against the step's O(h^5); measured 1.1e-6 at tol 1e-8
        // (96 steps over [0, 4]), 5.7e-5 at 1e-6 and 7.1e-8 at 1e-10. A linear interpolant
        // would be off by ~1e-3.
        assert!(worst < 3e-6, "{worst}");
    }

    #[test]
    fn dense_output_between_the_quarters() {
        // Away from the quarters the dense output is advanced from the nearest quarter (or an
        // end) by the vector series: on the split oscillator (linear, so the dense output is
        // exact) it must match the exact flow from the step's start to round-off at every θ,
        // including just past 0, on both sides of each quarter and just before 1; the steps
        // are long (rtol 1e-6: about a radian each), so δ reaches h/8 of a stiff-ish block.
        let mut sys = SplitOscillator::new(1.0, 0.5);
        let mut st = ExpRk43::new(2, StepperOptions::with_tol(1e-6, 1e-6));
        let init = sys.y0();
        st.reset(&mut sys, 0.0, &init);
        let (mut y, mut ex) = ([0.0; 2], [0.0; 2]);
        let mut worst: f64 = 0.0;
        let mut longest: f64 = 0.0;
        while Stepper::<SplitOscillator>::t(&st) < 20.0 {
            let y0 = Stepper::<SplitOscillator>::y(&st).to_vec();
            st.step(&mut sys, 20.0).unwrap();
            let a = Stepper::<SplitOscillator>::t_prev(&st);
            let b = Stepper::<SplitOscillator>::t(&st);
            longest = longest.max(b - a);
            for q in [
                1e-3, 0.1, 0.2, 0.3, 0.37, 0.45, 0.55, 0.61, 0.7, 0.8, 0.874, 0.9, 0.999,
            ] {
                let t = a + q * (b - a);
                Stepper::<SplitOscillator>::interpolate(&st, t, &mut y);
                sys.flow(&y0, t - a, &mut ex);
                worst = worst.max((y[0] - ex[0]).abs()).max((y[1] - ex[1]).abs());
            }
        }
        assert!(longest > 0.5, "steps too short to test anything: {longest}");
        assert!(worst < 1e-10, "{worst}");
    }

    /// The first time in (0, `t_end`) at which y₀ crosses zero in direction `dir`, located on
    /// the dense output of `st` started at (0, `y0`) to 1e-12 s.
    fn first_zero_of_y0<S: SplitSystem>(
        st: &mut ExpRk43,
        sys: &mut S,
        y0: &[f64],
        t_end: f64,
        dir: Direction,
    ) -> f64 {
        st.reset(sys, 0.0, y0);
        let mut loc = EventLocator::new(2, 1);
        let ev = |_: &mut S, _t: f64, y: &[f64], g: &mut [f64]| g[0] = y[0];
        let r = solve_until(st, sys, t_end, &[dir], 1e-12, ev, &mut loc);
        let Ok(StopReason::RootFound { t, .. }) = r else {
            panic!("{r:?}")
        };
        t
    }

    #[test]
    fn events_located_through_the_driver() {
        // x = cos t crosses zero at pi/2 and 3 pi/2 (exact), found on the dense output.
        let mut sys = SplitOscillator::new(1.0, 0.5);
        // The method is exact on this linear problem, so its steps grow without bound; h_max
        // keeps two crossings out of one step (the locator's documented requirement).
        let mut st = ExpRk43::new(
            2,
            StepperOptions {
                h_max: 1.0,
                ..StepperOptions::with_tol(1e-6, 1e-6)
            },
        );
        let init = sys.y0();
        let t = first_zero_of_y0(&mut st, &mut sys, &init, 10.0, Direction::Either);
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{t}");
        // Free fall: ground impact at sqrt(2 h0 / g), also exact.
        let mut ff = FreeFall::new(9.81, 100.0);
        let mut st = ExpRk43::new(2, StepperOptions::with_tol(1e-6, 1e-6));
        let init = ff.y0();
        let t = first_zero_of_y0(&mut st, &mut ff, &init, 100.0, Direction::Falling);
        assert!((t - ff.impact_time()).abs() < 1e-9, "{t}");
    }

    #[test]
    fn stats_and_counts() {
        let mut sys = NonlinearSplit::default();
        let mut st = ExpRk43::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        let (_, s) = run_to(&mut st, &mut sys, &init, 4.0);
        // Reset: N(t0, y0), 2 differences (both variables are in A's block), the first-step
        // estimate; then 4 per attempt and 1 per accepted step (next first stage).
        assert_eq!(s.rhs_evals, 4 + 4 * (s.steps + s.rejected) + s.steps);
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.matrix_functions >= 1 && s.matrix_functions <= s.steps + s.rejected);
    }

    #[test]
    fn failures_reported() {
        check_failures(|| ExpRk43::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }

    #[test]
    fn nonlinear_split_exact_solution() {
        // The reference formulas satisfy the ODE (central differences, h = 1e-5).
        let mut sys = NonlinearSplit::default();
        let (t, d) = (0.7, 1e-5);
        let (a, b, y) = (sys.exact(t - d), sys.exact(t + d), sys.exact(t));
        let mut f = [0.0; 2];
        sys.rhs(t, &y, &mut f);
        for i in 0..2 {
            assert!(((b[i] - a[i]) / (2.0 * d) - f[i]).abs() < 1e-8);
        }
    }
}
