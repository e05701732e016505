//! The φ-functions of a constant matrix A, for exponential integrators: for a time τ,
//! ψₖ(τ) = τᵏ φₖ(τA) with φ₀(z) = eᶻ, φₖ₊₁(z) = (φₖ(z) − 1/k!)/z, k = 1, 2, 3, so that
//! x(τ) = ψ₁(τ) w₁ + ψ₂(τ) w₂ + ψ₃(τ) w₃ solves x' = A x + w₁ + τ w₂ + τ²/2 w₃, x(0) = 0.
//!
//! Only the *core* block of A is computed with: the indices whose column of A has a non-zero
//! entry (for the tether model the modal coordinates and rates and the reel rate). It is
//! closed: a core variable's rate depends only on core variables. The *tail* indices have a
//! non-zero row but a zero column (nothing depends on them linearly: the length, the angles'
//! rates, the impulses); their part of the solution is the integral of the core's,
//! x_tail(τ) = Σₖ A_tail,core ψₖ₊₁(τ) wₖ + τᵏ/k! wₖ,tail, so they need ψ₄ but no larger
//! matrices. On the remaining indices A is zero and ψₖ(τ) = τᵏ/k! exactly.
//!
//! Algorithm: scaling and squaring for φ-functions (Skaflestad & Wright, Appl. Numer. Math. 59
//! (2009) 783–799): a Taylor series of φ₄ at σ = τ/2ˢ with ‖σA‖₁ ≤ 1/2 (12 terms: truncation
//! below 10⁻¹⁶ relative), φ₃ … φ₁, e from φₖ(X) = X φₖ₊₁(X) + I/k!, then s doublings
//! φₖ(2X) = 2⁻ᵏ [eˣ φₖ(X) + Σⱼ₌₁..ₖ φⱼ(X)/(k − j)!]. All buffers are allocated in `new`.

// Index loops mirror the matrix formulas.
#![allow(clippy::needless_range_loop)]

use super::kernels::{matmul, mul_rows, pack_submatrix, packed_matvec};

/// Taylor terms of φ₄ at the scaled argument (‖X‖₁ ≤ 1/2): the first omitted term is below
/// 0.5¹² / 16! ≈ 10⁻¹⁷.
const TAYLOR_TERMS: usize = 12;
/// Largest ‖σA‖₁ at which the Taylor series is used.
const SCALED_NORM: f64 = 0.5;

/// Largest ‖δA‖₁ at which [`PhiBlock::advance`] sums its series (beyond, its terms grow to
/// e⁴ ≈ 55 times the result before they fall, and rounding costs more than two digits).
const ADVANCE_NORM: f64 = 4.0;
/// Most terms [`PhiBlock::advance`] sums: at ‖δA‖₁ = 4 the 40th term is below 4⁴⁰/40! ≈ 10⁻²⁴.
const ADVANCE_TERMS: usize = 40;

/// ψ₀ = e^{τA}, ψ₁ … ψ₄ on the core block (m×m, row-major) for one τ, and the tail rows
/// A_tail,core ψₖ₊₁ for k = 1, 2, 3 (t×m).
#[derive(Clone, Debug)]
pub struct PhiSet {
    /// The time τ (s) these are for (NaN: none yet).
    pub tau: f64,
    e: Vec<f64>,
    p: [Vec<f64>; 4],
    tail: [Vec<f64>; 3],
    /// What [`PhiBlock::apply_add`] multiplies with: for k = 1, 2, 3 the core rows of ψₖ
    /// followed by the tail rows A_tail,core ψₖ₊₁, packed by [`pack_columns`], so that a
    /// product is a sum of columns held in registers (`kernels::packed_matvec`).
    cols: [Vec<f64>; 3],
}

/// The constant matrix A split into its core block and tail rows, with scratch for computing
/// [`PhiSet`]s.
#[derive(Clone, Debug)]
pub struct PhiBlock {
    n: usize,
    /// Global indices of the core block (non-zero column), ascending.
    active: Vec<usize>,
    /// Global indices with a non-zero row and a zero column, ascending.
    tail: Vec<usize>,
    /// Core and tail together, ascending: every index A touches.
    touched: Vec<usize>,
    /// Indices A does not touch.
    inactive: Vec<usize>,
    /// A on the core block (m×m row-major; capacity n×n).
    a: Vec<f64>,
    /// A on the tail rows and core columns (t×m row-major).
    a_tail: Vec<f64>,
    /// A on the core columns, core rows then tail rows, packed for [`Self::mul_a`].
    a_cols: Vec<f64>,
    /// ‖A‖₁ of the core block.
    norm1: f64,
    /// Scratch matrices.
    x: Vec<f64>,
    /// Row sums of `apply_add` and `mul_a` (one per packed row).
    gather: Vec<f64>,
    t1: Vec<f64>,
    t2: Vec<f64>,
    /// Scratch vectors of [`Self::advance`] (length n).
    deriv: Vec<f64>,
    deriv_a: Vec<f64>,
}

impl PhiSet {
    /// Storage for a block of up to `n` × `n`.
    pub fn new(n: usize) -> Self {
        let z = || vec![0.0; n * n];
        PhiSet {
            tau: f64::NAN,
            e: z(),
            p: [z(), z(), z(), z()],
            tail: [z(), z(), z()],
            cols: std::array::from_fn(|_| vec![0.0; (n + 4) * n]),
        }
    }
}

/// Packs the core columns of a matrix given as its m×m core block `core` and its t×m tail rows
/// `tail` (both row-major) into `dst`: column-major, core rows then tail rows, zero up to
/// `stride` rows per column (the layout `kernels::packed_matvec` multiplies with).
fn pack_columns(m: usize, t: usize, stride: usize, core: &[f64], tail: &[f64], dst: &mut [f64]) {
    for (c, col) in dst[..stride * m].chunks_exact_mut(stride).enumerate() {
        for r in 0..m {
            col[r] = core[r * m + c];
        }
        for r in 0..t {
            col[m + r] = tail[r * m + c];
        }
        col[m + t..].fill(0.0);
    }
}

/// Adds `d` to the diagonal of the m×m matrix `c`.
fn add_diag(m: usize, c: &mut [f64], d: f64) {
    for i in 0..m {
        c[i * m + i] += d;
    }
}

impl PhiBlock {
    /// Scratch for an n×n matrix A.
    pub fn new(n: usize) -> Self {
        PhiBlock {
            n,
            active: Vec::with_capacity(n),
            tail: Vec::with_capacity(n),
            touched: Vec::with_capacity(n),
            inactive: Vec::with_capacity(n),
            a: vec![0.0; n * n],
            a_tail: vec![0.0; n * n],
            a_cols: vec![0.0; (n + 4) * n],
            norm1: 0.0,
            x: vec![0.0; n * n],
            gather: vec![0.0; n + 4],
            t1: vec![0.0; n * n],
            t2: vec![0.0; n * n],
            deriv: vec![0.0; n],
            deriv_a: vec![0.0; n],
        }
    }

    /// Reads A (n×n row-major): finds the core block, the tail rows and the core's 1-norm.
    /// Returns false if A has a non-finite entry. Does not allocate (the index lists have
    /// capacity n).
    pub fn set(&mut self, a_full: &[f64]) -> bool {
        let n = self.n;
        self.active.clear();
        self.tail.clear();
        self.touched.clear();
        self.inactive.clear();
        for i in 0..n {
            let col = (0..n).any(|j| a_full[j * n + i] != 0.0);
            let row = (0..n).any(|j| a_full[i * n + j] != 0.0);
            match (col, row) {
                (true, _) => self.active.push(i),
                (false, true) => self.tail.push(i),
                (false, false) => self.inactive.push(i),
            }
            if col || row {
                self.touched.push(i);
            }
        }
        let m = self.active.len();
        let mut norm1: f64 = 0.0;
        for (c, &jc) in self.active.iter().enumerate() {
            let mut col = 0.0;
            for (r, &ir) in self.active.iter().enumerate() {
                let v = a_full[ir * n + jc];
                self.a[r * m + c] = v;
                col += v.abs();
            }
            for (r, &ir) in self.tail.iter().enumerate() {
                self.a_tail[r * m + c] = a_full[ir * n + jc];
            }
            norm1 = norm1.max(col);
        }
        self.norm1 = norm1;
        let rows = self.active.iter().chain(&self.tail).copied();
        pack_submatrix(
            n,
            a_full,
            rows,
            &self.active,
            self.stride(),
            &mut self.a_cols,
        );
        a_full.iter().all(|v| v.is_finite())
    }

    /// Size of the core block.
    pub fn active_len(&self) -> usize {
        self.active.len()
    }

    /// Rows of the packed [`PhiSet`] columns: core and tail rows, rounded up to a multiple of
    /// four (at least four).
    fn stride(&self) -> usize {
        (self.active.len() + self.tail.len())
            .next_multiple_of(4)
            .max(4)
    }

    /// Every index A touches (a non-zero row or column), ascending.
    pub fn touched(&self) -> &[usize] {
        &self.touched
    }

    /// Computes ψ₀..ψ₃ at `tau` into `out`.
    pub fn compute(&mut self, tau: f64, out: &mut PhiSet) {
        let s = self.squarings(tau);
        let sigma = tau / f64::powi(2.0, s as i32);
        self.taylor(sigma, out);
        let mut t = sigma;
        for _ in 0..s {
            self.double(t, out);
            t *= 2.0;
        }
        out.tau = tau;
        self.tail_rows(out);
    }

    /// out.tail[k] = A_tail,core ψₖ₊₂ (t×m), k = 0, 1, 2, then the packed `out.cols`.
    fn tail_rows(&self, out: &mut PhiSet) {
        let (m, t) = (self.active.len(), self.tail.len());
        for k in 0..3 {
            mul_rows(m, t, &self.a_tail, &out.p[k + 1], &mut out.tail[k]);
        }
        let stride = self.stride();
        for k in 0..3 {
            pack_columns(m, t, stride, &out.p[k], &out.tail[k], &mut out.cols[k]);
        }
    }

    /// Computes ψ₀..ψ₃ at 2·`half.tau` from those at `half.tau` (one doubling) into `out`.
    pub fn double_from(&mut self, half: &PhiSet, out: &mut PhiSet) {
        let mm = self.active.len() * self.active.len();
        out.e[..mm].copy_from_slice(&half.e[..mm]);
        for k in 0..4 {
            out.p[k][..mm].copy_from_slice(&half.p[k][..mm]);
        }
        self.double(half.tau, out);
        out.tau = 2.0 * half.tau;
        self.tail_rows(out);
    }

    /// ψ at a.τ + b.τ from the sets at a.τ and b.τ (the addition formula, of which doubling is
    /// the case a = b): e(a + b) = e(b) e(a), ψₖ(a + b) = e(b) ψₖ(a) + Σⱼ₌₀..ₖ₋₁
    /// a.τᵏ⁻¹⁻ʲ/(k − 1 − j)! ψⱼ₊₁(b).
    pub fn add_from(&mut self, a: &PhiSet, b: &PhiSet, out: &mut PhiSet) {
        let m = self.active.len();
        let mm = m * m;
        let ta = a.tau;
        let poly = [1.0, ta, 0.5 * ta * ta, ta * ta * ta / 6.0];
        for k in 0..4 {
            matmul(m, &b.e, &a.p[k], &mut self.t1);
            for j in 0..=k {
                let c = poly[k - j];
                for i in 0..mm {
                    self.t1[i] += c * b.p[j][i];
                }
            }
            out.p[k][..mm].copy_from_slice(&self.t1[..mm]);
        }
        matmul(m, &b.e, &a.e, &mut out.e);
        out.tau = a.tau + b.tau;
        self.tail_rows(out);
    }

    /// Number of doublings s so that ‖τA‖₁ / 2ˢ ≤ 1/2.
    fn squarings(&self, tau: f64) -> u32 {
        let x = tau.abs() * self.norm1;
        if x.is_nan() || x <= SCALED_NORM {
            return 0;
        }
        let s = (x / SCALED_NORM).log2().ceil();
        if s.is_finite() {
            s.min(1000.0) as u32
        } else {
            0
        }
    }

    /// ψₖ(σ) = σᵏ φₖ(σA) by the Taylor series of φ₃ and the recurrence downwards.
    fn taylor(&mut self, sigma: f64, out: &mut PhiSet) {
        let m = self.active.len();
        let mm = m * m;
        for i in 0..mm {
            self.x[i] = sigma * self.a[i];
        }
        // Horner for φ₄(X) = Σⱼ Xʲ/(j+4)!.
        let fact = |k: usize| (1..=k).fold(1.0, |f, i| f * i as f64);
        let p4 = &mut self.t1;
        p4[..mm].fill(0.0);
        add_diag(m, p4, 1.0 / fact(TAYLOR_TERMS + 3));
        for j in (0..TAYLOR_TERMS - 1).rev() {
            matmul(m, &self.x, p4, &mut self.t2);
            p4[..mm].copy_from_slice(&self.t2[..mm]);
            add_diag(m, p4, 1.0 / fact(j + 4));
        }
        // φ₃ = X φ₄ + I/6, φ₂ = X φ₃ + I/2, φ₁ = X φ₂ + I, e = X φ₁ + I.
        let [q1, q2, q3, q4] = &mut out.p;
        q4[..mm].copy_from_slice(&p4[..mm]);
        matmul(m, &self.x, q4, q3);
        add_diag(m, q3, 1.0 / 6.0);
        matmul(m, &self.x, q3, q2);
        add_diag(m, q2, 0.5);
        matmul(m, &self.x, q2, q1);
        add_diag(m, q1, 1.0);
        matmul(m, &self.x, q1, &mut out.e);
        add_diag(m, &mut out.e, 1.0);
        // Scale φₖ to ψₖ = σᵏ φₖ.
        for (k, q) in [q1, q2, q3, q4].into_iter().enumerate() {
            let c = sigma.powi(k as i32 + 1);
            for v in q[..mm].iter_mut() {
                *v *= c;
            }
        }
    }

    /// ψ at τ → ψ at 2τ: ψ₁ ← e ψ₁ + ψ₁, ψ₂ ← e ψ₂ + τ ψ₁ + ψ₂,
    /// ψ₃ ← e ψ₃ + τ²/2 ψ₁ + τ ψ₂ + ψ₃, ψ₄ ← e ψ₄ + τ³/6 ψ₁ + τ²/2 ψ₂ + τ ψ₃ + ψ₄, e ← e².
    fn double(&mut self, tau: f64, out: &mut PhiSet) {
        let m = self.active.len();
        let mm = m * m;
        let [q1, q2, q3, q4] = &mut out.p;
        matmul(m, &out.e, q4, &mut self.t1);
        for i in 0..mm {
            self.t1[i] +=
                tau * tau * tau / 6.0 * q1[i] + 0.5 * tau * tau * q2[i] + tau * q3[i] + q4[i];
        }
        q4[..mm].copy_from_slice(&self.t1[..mm]);
        matmul(m, &out.e, q3, &mut self.t1);
        for i in 0..mm {
            self.t1[i] += 0.5 * tau * tau * q1[i] + tau * q2[i] + q3[i];
        }
        q3[..mm].copy_from_slice(&self.t1[..mm]);
        matmul(m, &out.e, q2, &mut self.t1);
        for i in 0..mm {
            self.t1[i] += tau * q1[i] + q2[i];
        }
        q2[..mm].copy_from_slice(&self.t1[..mm]);
        matmul(m, &out.e, q1, &mut self.t1);
        for i in 0..mm {
            self.t1[i] += q1[i];
        }
        q1[..mm].copy_from_slice(&self.t1[..mm]);
        matmul(m, &out.e, &out.e, &mut self.t1);
        out.e[..mm].copy_from_slice(&self.t1[..mm]);
    }

    /// x(τ₀ + δ) of x' = A x + w₁ + τ w₂ + τ²/2 w₃ from x(τ₀) = `x0` (full-length vectors,
    /// into `out`), by the Taylor series in δ on vectors: x⁽ʲ⁾(τ₀) = A x⁽ʲ⁻¹⁾(τ₀) plus the
    /// forcing's j-th derivative, summed until two terms in a row are below 2⁻⁵³ of the sum.
    /// About m² operations a term where [`Self::compute`] takes some forty m×m products: the
    /// way to the solution at an arbitrary time from a nearby time whose ψ are at hand.
    /// Returns false, with `out` unspecified, when ‖δA‖₁ > [`ADVANCE_NORM`] (the caller then
    /// computes the ψ at τ₀ + δ) or the series has not converged in [`ADVANCE_TERMS`] terms.
    pub fn advance(
        &mut self,
        tau0: f64,
        x0: &[f64],
        w: [&[f64]; 3],
        delta: f64,
        out: &mut [f64],
    ) -> bool {
        let reach = delta.abs() * self.norm1;
        if reach.is_nan() || reach > ADVANCE_NORM {
            return false;
        }
        let n = self.n;
        out[..n].copy_from_slice(&x0[..n]);
        // d = x'(τ₀); then each term's derivative from the last one's.
        let mut d = std::mem::take(&mut self.deriv);
        let mut ad = std::mem::take(&mut self.deriv_a);
        self.mul_a(x0, &mut ad);
        for i in 0..n {
            d[i] = ad[i] + w[0][i] + tau0 * w[1][i] + 0.5 * tau0 * tau0 * w[2][i];
        }
        let mut coef = 1.0;
        let mut small = 0;
        let mut converged = false;
        for j in 1..=ADVANCE_TERMS {
            if j > 1 {
                self.mul_a(&d, &mut ad);
                // The forcing's derivatives: w₂ + τ₀ w₃ in the second, w₃ in the third.
                let (f2, f3) = match j {
                    2 => (1.0, tau0),
                    3 => (0.0, 1.0),
                    _ => (0.0, 0.0),
                };
                for i in 0..n {
                    d[i] = ad[i] + f2 * w[1][i] + f3 * w[2][i];
                }
            }
            coef *= delta / j as f64;
            let (mut term_max, mut sum_max) = (0.0_f64, 0.0_f64);
            for i in 0..n {
                let term = coef * d[i];
                out[i] += term;
                term_max = term_max.max(term.abs());
                sum_max = sum_max.max(out[i].abs());
            }
            small = if term_max <= 0.5 * f64::EPSILON * sum_max {
                small + 1
            } else {
                0
            };
            if j >= 3 && small >= 2 {
                converged = sum_max.is_finite();
                break;
            }
        }
        self.deriv = d;
        self.deriv_a = ad;
        converged
    }

    /// out = A v for a full-length v (core rows from the core block, tail rows from the tail
    /// rows, zero elsewhere; each row's sum over the core columns in order).
    fn mul_a(&mut self, v: &[f64], out: &mut [f64]) {
        let m = self.active.len();
        let stride = self.stride();
        let acc = &mut self.gather[..stride];
        packed_matvec(stride, &self.a_cols[..stride * m], &self.active, v, acc);
        out[..self.n].fill(0.0);
        for (&a, &ir) in acc[..m].iter().zip(&self.active) {
            out[ir] = a;
        }
        for (&a, &ir) in acc[m..].iter().zip(&self.tail) {
            out[ir] = a;
        }
    }

    /// out += ψ₁ w₁ + ψ₂ w₂ + ψ₃ w₃ (full-length vectors) with the set `ps`; `None` stands for
    /// a zero vector.
    pub fn apply_add(&mut self, ps: &PhiSet, w: [Option<&[f64]>; 3], out: &mut [f64]) {
        let m = self.active.len();
        let stride = self.stride();
        let tau = ps.tau;
        let poly = [tau, 0.5 * tau * tau, tau * tau * tau / 6.0];
        let acc = &mut self.gather[..stride];
        for (k, wk) in w.iter().enumerate() {
            let Some(wk) = wk else { continue };
            let cols = &ps.cols[k][..stride * m];
            packed_matvec(stride, cols, &self.active, wk, acc);
            for (&a, &ir) in acc[..m].iter().zip(&self.active) {
                out[ir] += a;
            }
            for (&a, &ir) in acc[m..].iter().zip(&self.tail) {
                out[ir] += poly[k] * wk[ir] + a;
            }
            for &i in &self.inactive {
                out[i] += poly[k] * wk[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ψₖ(τ) of the scalar a by the closed forms (τ|a| not small).
    fn psi_scalar(a: f64, tau: f64) -> [f64; 4] {
        let z = a * tau;
        let e = z.exp();
        let p1 = (e - 1.0) / z;
        let p2 = (p1 - 1.0) / z;
        let p3 = (p2 - 0.5) / z;
        [e, tau * p1, tau * tau * p2, tau.powi(3) * p3]
    }

    #[test]
    fn scalar_matches_closed_form() {
        // A = diag(-0.3, 0.2) with an inactive third index: ψₖ against the closed forms
        // (exact formulas; relative error at round-off level after up to 7 doublings).
        let a = [-0.3, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0];
        let mut b = PhiBlock::new(3);
        assert!(b.set(&a));
        assert_eq!(b.active_len(), 2);
        for tau in [0.7, 13.0, 100.0] {
            let mut ps = PhiSet::new(3);
            b.compute(tau, &mut ps);
            for (d, ad) in [-0.3, 0.2].iter().enumerate() {
                let ex = psi_scalar(*ad, tau);
                // Diagonal entries of the 2x2 active block (row-major, stride 2).
                let got = [
                    ps.e[d * 2 + d],
                    ps.p[0][d * 2 + d],
                    ps.p[1][d * 2 + d],
                    ps.p[2][d * 2 + d],
                ];
                for k in 0..4 {
                    let rel = (got[k] - ex[k]).abs() / ex[k].abs();
                    assert!(
                        rel < 1e-12,
                        "tau {tau} a {ad} k {k}: {} vs {}",
                        got[k],
                        ex[k]
                    );
                }
            }
            // The inactive index: x = τ w1 + τ²/2 w2 + τ³/6 w3.
            let mut out = [0.0; 3];
            b.apply_add(
                &ps,
                [Some(&[0.0, 0.0, 1.0]), None, Some(&[0.0, 0.0, 2.0])],
                &mut out,
            );
            assert!((out[2] - (tau + tau.powi(3) / 3.0)).abs() < 1e-12 * tau.powi(3));
        }
    }

    #[test]
    fn tail_rows_integrate_the_core() {
        // A = [[0, 1], [0, 0]] (x' = v): v is the core (its column is non-zero), x a tail row.
        // x' = v + 0, v' = g from 0: v = g τ, x = g τ²/2 (exact); and with w₂ = (1, 0):
        // x = τ²/2.
        let mut b = PhiBlock::new(2);
        b.set(&[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(b.active_len(), 1);
        assert_eq!(b.touched(), &[0, 1]);
        let (g, tau) = (9.81, 37.0);
        let mut ps = PhiSet::new(2);
        b.compute(tau, &mut ps);
        let mut out = [0.0; 2];
        b.apply_add(&ps, [Some(&[0.0, g]), Some(&[1.0, 0.0]), None], &mut out);
        assert!((out[1] - g * tau).abs() < 1e-12 * g * tau, "{out:?}");
        let x = 0.5 * g * tau * tau + 0.5 * tau * tau;
        assert!((out[0] - x).abs() < 1e-12 * x, "{out:?}");
    }

    #[test]
    fn oscillator_matches_rotation() {
        // A = [[0, 1], [-w², 0]]: e^{τA} is the rotation with cos(wτ), sin(wτ)/w; ψ₁ = ∫e^{sA}ds
        // = [[sin(wτ)/w, (1 - cos wτ)/w²], [-(1 - cos wτ), sin(wτ)/w]] (exact integrals).
        let w: f64 = 0.267;
        let a = [0.0, 1.0, -w * w, 0.0];
        let mut b = PhiBlock::new(2);
        b.set(&a);
        let tau = 95.0;
        let mut ps = PhiSet::new(2);
        b.compute(tau, &mut ps);
        let (s, c) = (w * tau).sin_cos();
        let e = [c, s / w, -w * s, c];
        let p1 = [s / w, (1.0 - c) / (w * w), -(1.0 - c), s / w];
        for i in 0..4 {
            assert!(
                (ps.e[i] - e[i]).abs() < 1e-11,
                "e {i}: {} vs {}",
                ps.e[i],
                e[i]
            );
            assert!(
                (ps.p[0][i] - p1[i]).abs() < 1e-9,
                "p1 {i}: {} vs {}",
                ps.p[0][i],
                p1[i]
            );
        }
        // Doubling from τ/2 gives the same as computing at τ.
        let mut half = PhiSet::new(2);
        let mut full = PhiSet::new(2);
        b.compute(tau / 2.0, &mut half);
        b.double_from(&half, &mut full);
        for k in 0..3 {
            for i in 0..4 {
                assert!((full.p[k][i] - ps.p[k][i]).abs() <= 1e-12 * (1.0 + ps.p[k][i].abs()));
            }
        }
    }

    #[test]
    fn addition_formula_matches_the_series_and_the_tail() {
        // A damped oscillator core (as the tether's modal pair) with one tail row: ψ(τ₁ + τ₂)
        // from ψ(τ₁) and ψ(τ₂) must equal the directly computed ψ(τ₁ + τ₂) in every ψₖ, k =
        // 1..4, the exponential and the tail rows, for unequal parts (doubling is the equal
        // case) in either order.
        let w: f64 = 0.267;
        let a = [0.0, 1.0, 0.0, -w * w, -0.096, 0.0, 0.3, 0.7, 0.0];
        let mut b = PhiBlock::new(3);
        b.set(&a);
        let (t1, t2) = (47.5, 23.75);
        let [mut p1, mut p2, mut direct, mut added] = std::array::from_fn(|_| PhiSet::new(3));
        b.compute(t1, &mut p1);
        b.compute(t2, &mut p2);
        b.compute(t1 + t2, &mut direct);
        for (x, y) in [(&p1, &p2), (&p2, &p1)] {
            b.add_from(x, y, &mut added);
            assert_eq!(added.tau, t1 + t2);
            let close = |u: &[f64], v: &[f64]| {
                u.iter()
                    .zip(v)
                    .all(|(u, v)| (u - v).abs() <= 1e-11 * (1.0 + v.abs()))
            };
            assert!(close(&added.e[..4], &direct.e[..4]), "e");
            for k in 0..4 {
                assert!(close(&added.p[k][..4], &direct.p[k][..4]), "psi {}", k + 1);
            }
            for k in 0..3 {
                assert!(close(&added.tail[k][..2], &direct.tail[k][..2]), "tail {k}");
            }
        }
    }

    #[test]
    fn advance_matches_the_phi_functions_at_the_new_time() {
        // A damped oscillator core, one tail row and one inactive index (the tether's
        // structure), with forcing in every component: x(τ₀ + δ) advanced from x(τ₀) by the
        // vector series must equal x(τ₀ + δ) from the ψ at τ₀ + δ (an independent algorithm:
        // scaling and squaring on matrices), forwards and backwards, up to ‖δA‖₁ = 4.
        let w: f64 = 0.267;
        let a = [
            0.0,
            1.0,
            0.0,
            0.0,
            -w * w,
            -0.096,
            0.0,
            0.0,
            0.3,
            0.7,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let mut b = PhiBlock::new(4);
        b.set(&a);
        let w1 = [0.4, -1.3, 2.0, 0.8];
        let w2 = [0.01, 0.05, -0.02, 0.003];
        let w3 = [-1e-4, 2e-4, 3e-4, -5e-5];
        let x_at = |b: &mut PhiBlock, tau: f64| {
            let mut ps = PhiSet::new(4);
            b.compute(tau, &mut ps);
            let mut x = [0.0; 4];
            b.apply_add(&ps, [Some(&w1), Some(&w2), Some(&w3)], &mut x);
            x
        };
        let tau0 = 30.0;
        let x0 = x_at(&mut b, tau0);
        // ‖A‖₁ of the core is 1.096 (its second column), so δ reaches ±3.65 s.
        let norm = b.norm1;
        for delta in [1e-3, 0.7, -2.2, 4.0 / norm, -4.0 / norm] {
            let want = x_at(&mut b, tau0 + delta);
            let mut got = [0.0; 4];
            assert!(
                b.advance(tau0, &x0, [&w1, &w2, &w3], delta, &mut got),
                "delta {delta}"
            );
            for i in 0..4 {
                let tol = 1e-13 * want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                assert!(
                    (got[i] - want[i]).abs() <= tol,
                    "delta {delta} [{i}]: {got:?} vs {want:?}"
                );
            }
        }
        // Past ‖δA‖₁ = 4 it declines and the caller computes the ψ instead.
        let mut out = [0.0; 4];
        assert!(!b.advance(tau0, &x0, [&w1, &w2, &w3], 4.01 / norm, &mut out));
    }
}
