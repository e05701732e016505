//! Kennedy & Carpenter's IMEX additive Runge–Kutta method ARK4(3)6L\[2\]SA ([`Ark436`]) for
//! [`SplitSystem`]s y' = A y + N(t, y) with constant A: the ESDIRK tableau (L-stable, stiffly
//! accurate, gamma = 1/4) integrates `A y`, the explicit tableau integrates `N`. Because A is
//! constant every implicit stage is one LINEAR solve with `I - h*gamma*A`, LU-factorised
//! (nalgebra's partial-pivoting Gauss steps on a preallocated matrix) once per new step size. Embedded 3rd-order error estimate,
//! and Kennedy & Carpenter's 3rd-order dense output; the step-size control is the shared
//! [`Adaptive`] driver.
//!
//! Sources of the coefficient VALUES: Kennedy & Carpenter, Appl. Numer. Math. 44 (2003)
//! 139–181, as tabulated in SUNDIALS ARKODE (`ARK436L2SA_ERK_6_3_4`, `ARK436L2SA_DIRK_6_3_4`,
//! exact rationals); the dense-output coefficients b*_ij (15 digits) as tabulated in Chombo's
//! `ARK4DenseOutput.H`. The code is written independently.

// Coefficients are kept with all the digits of their published source.
#![allow(clippy::excessive_precision)]
// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{
    add_matvec, all_finite, checked_error_norm, constant_dense, matvec, Adaptive, ControlParams,
    RkScheme, SchemeInfo, Step,
};
use super::{SplitSystem, Stats};
use nalgebra::linalg::{gauss_step, gauss_step_swap};
use nalgebra::{DMatrix, DVectorViewMut};

const S: usize = 6;
/// Diagonal of the ESDIRK tableau.
const GAMMA: f64 = 0.25;

const C: [f64; S] = [0.0, 0.5, 83.0 / 250.0, 31.0 / 50.0, 17.0 / 20.0, 1.0];

/// Explicit tableau (strictly lower triangular).
#[rustfmt::skip]
const AE: [[f64; S]; S] = [
    [0.0; S],
    [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [13861.0 / 62500.0, 6889.0 / 62500.0, 0.0, 0.0, 0.0, 0.0],
    [-116923316275.0 / 2393684061468.0, -2731218467317.0 / 15368042101831.0,
     9408046702089.0 / 11113171139209.0, 0.0, 0.0, 0.0],
    [-451086348788.0 / 2902428689909.0, -2682348792572.0 / 7519795681897.0,
     12662868775082.0 / 11960479115383.0, 3355817975965.0 / 11060851509271.0, 0.0, 0.0],
    [647845179188.0 / 3216320057751.0, 73281519250.0 / 8382639484533.0,
     552539513391.0 / 3454668386233.0, 3354512671639.0 / 8306763924573.0,
     4040.0 / 17871.0, 0.0],
];

/// Implicit (ESDIRK) tableau, strictly lower part; the diagonal is GAMMA for stages 1..5.
#[rustfmt::skip]
const AI: [[f64; S]; S] = [
    [0.0; S],
    [0.25, 0.0, 0.0, 0.0, 0.0, 0.0],
    [8611.0 / 62500.0, -1743.0 / 31250.0, 0.0, 0.0, 0.0, 0.0],
    [5012029.0 / 34652500.0, -654441.0 / 2922500.0, 174375.0 / 388108.0, 0.0, 0.0, 0.0],
    [15267082809.0 / 155376265600.0, -71443401.0 / 120774400.0,
     730878875.0 / 902184768.0, 2285395.0 / 8070912.0, 0.0, 0.0],
    [82889.0 / 524892.0, 0.0, 15625.0 / 83664.0, 69875.0 / 102672.0,
     -2260.0 / 8211.0, 0.0],
];

/// 4th-order weights (shared by both tableaux).
const B: [f64; S] = [
    82889.0 / 524892.0,
    0.0,
    15625.0 / 83664.0,
    69875.0 / 102672.0,
    -2260.0 / 8211.0,
    0.25,
];

/// Embedded 3rd-order weights (shared).
const BHAT: [f64; S] = [
    4586570599.0 / 29645900160.0,
    0.0,
    178811875.0 / 945068544.0,
    814220225.0 / 1159782912.0,
    -3700637.0 / 11593932.0,
    61727.0 / 225920.0,
];

/// Dense output b_i(theta) = sum_j BSTAR[j][i] theta^(j+1) (K&C 2003, 3rd order).
#[rustfmt::skip]
const BSTAR: [[f64; S]; 3] = [
    [0.961753400252887, 0.0, 0.787405595186356, -2.74544192086633, 3.70351728061223,
     -1.70723435518514],
    [-1.76418754019038, 0.0, -0.774504669155511, 9.64023584441292, -12.544886411271,
     5.44334277620397],
    [0.960350435099165, 0.0, 0.173858014493155, -6.21422862823726, 8.56612859966376,
     -3.48610842101883],
];

/// ARK4(3)6L\[2\]SA IMEX stepper for [`SplitSystem`]s under the shared [`Adaptive`] driver.
///
/// Work per accepted step: 6 evaluations of `nonlinear` (5 per rejected retry: the first stage
/// is reused), 5 triangular solves, 6 products with A, and one LU factorisation of
/// `I - h/4 A` whenever h changed (step-size increases of less than 20 % are suppressed to
/// save factorisations, as in Hairer's RADAU5). `Stats::rhs_evals` counts `nonlinear` calls
/// (`rhs` is never called). Controller: safety 0.9, ratio in [0.2, 5], exponent 1/4.
/// Dense output is Kennedy & Carpenter's 3rd-order interpolant.
pub type Ark436 = Adaptive<Ark436Scheme>;

/// The ARK4(3)6L\[2\]SA stages, linear solves, error estimate and dense output (see
/// [`Ark436`]).
#[derive(Clone, Debug)]
pub struct Ark436Scheme {
    n: usize,
    /// A, row-major n*n.
    a: Vec<f64>,
    /// LU factors of I - h*GAMMA*A (unit lower L below the diagonal), by nalgebra's Gauss
    /// steps in place (no allocation per factorisation).
    lu: DMatrix<f64>,
    /// Row swapped with row k at step k of the factorisation.
    piv: Vec<usize>,
    /// Step size of the current factorisation (NaN = none).
    h_lu: f64,
    lu_ok: bool,
    z: Vec<f64>,
    err: Vec<f64>,
    /// Explicit stage derivatives N_i, S blocks of n; block 0 = N(t, y) between steps.
    kn: Vec<f64>,
    /// Implicit stage derivatives A z_i, S blocks of n; block 0 = A y between steps.
    kl: Vec<f64>,
    /// Dense output: y_prev then 3 coefficient vectors.
    cont: Vec<f64>,
}

impl SchemeInfo for Ark436Scheme {
    /// Intended for small dense A (dim <= ~50).
    fn new(dim: usize) -> Self {
        Ark436Scheme {
            n: dim,
            a: vec![0.0; dim * dim],
            lu: DMatrix::zeros(dim, dim),
            piv: vec![0; dim],
            h_lu: f64::NAN,
            lu_ok: false,
            z: vec![0.0; dim],
            err: vec![0.0; dim],
            kn: vec![0.0; S * dim],
            kl: vec![0.0; S * dim],
            cont: vec![0.0; 4 * dim],
        }
    }
    fn control() -> ControlParams {
        ControlParams {
            hold_below: 1.2,
            ..ControlParams::SPLIT_ORDER4
        }
    }
}

impl Ark436Scheme {
    /// Factorises M = I - h*GAMMA*A in place with partial pivoting (nalgebra's `LU::new`
    /// algorithm on a preallocated matrix). Returns false if M is singular or non-finite.
    fn factor(&mut self, h: f64, stats: &mut Stats) -> bool {
        let n = self.n;
        stats.lu_decomps += 1;
        self.h_lu = h;
        let m = &mut self.lu;
        for i in 0..n {
            for j in 0..n {
                let d = if i == j { 1.0 } else { 0.0 };
                m[(i, j)] = d - h * GAMMA * self.a[i * n + j];
            }
        }
        self.lu_ok = false;
        for k in 0..n {
            let p = m.view_range(k.., k).icamax() + k;
            let diag = m[(p, k)];
            if diag == 0.0 || !diag.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p == k {
                gauss_step(m, diag, k);
            } else {
                m.columns_range_mut(..k).swap_rows(k, p);
                gauss_step_swap(m, diag, k, p);
            }
        }
        self.lu_ok = true;
        true
    }

    /// Stage `s` ≥ 1 of the step from (t, y) with size h: solves (I − hγA) z = y +
    /// h Σ_{j<s} (AE[s][j] N_j + AI[s][j] A z_j), then A z and N(t + c_s h, z) into block `s`.
    fn implicit_stage<Sy: SplitSystem + ?Sized>(
        &mut self,
        sys: &mut Sy,
        s: usize,
        t: f64,
        h: f64,
        y: &[f64],
    ) {
        let n = self.n;
        self.z.copy_from_slice(y);
        for j in 0..s {
            let (ce, ci) = (h * AE[s][j], h * AI[s][j]);
            let knj = &self.kn[j * n..(j + 1) * n];
            let klj = &self.kl[j * n..(j + 1) * n];
            for i in 0..n {
                self.z[i] += ce * knj[i] + ci * klj[i];
            }
        }
        Self::solve(&self.lu, &self.piv, &mut self.z);
        matvec(&self.a, &self.z, &mut self.kl[s * n..(s + 1) * n]);
        sys.nonlinear(t + C[s] * h, &self.z, &mut self.kn[s * n..(s + 1) * n]);
    }

    /// Solves M x = b in place (b in `x`) with the stored factors.
    fn solve(lu: &DMatrix<f64>, piv: &[usize], x: &mut [f64]) {
        for (k, &p) in piv.iter().enumerate() {
            x.swap(k, p);
        }
        let n = x.len();
        let mut v = DVectorViewMut::from_slice(x, n);
        lu.solve_lower_triangular_with_diag_mut(&mut v, 1.0);
        lu.solve_upper_triangular_mut(&mut v);
    }
}

impl<Sy: SplitSystem + ?Sized> RkScheme<Sy> for Ark436Scheme {
    /// Reads A, evaluates N(t, y) and A y.
    fn start(&mut self, sys: &mut Sy, t: f64, y: &[f64], stats: &mut Stats) -> bool {
        let n = self.n;
        sys.linear_part(&mut self.a);
        self.h_lu = f64::NAN;
        self.lu_ok = false;
        sys.nonlinear(t, y, &mut self.kn[..n]);
        matvec(&self.a, y, &mut self.kl[..n]);
        stats.rhs_evals += 1;
        constant_dense(&mut self.cont, y);
        all_finite(&self.kn[..n]) && all_finite(&self.a)
    }

    fn start_derivative(&self, f0: &mut [f64]) {
        for i in 0..self.n {
            f0[i] = self.kn[i] + self.kl[i];
        }
    }

    fn eval_full(&mut self, sys: &mut Sy, t: f64, y: &[f64], f: &mut [f64]) {
        sys.nonlinear(t, y, f);
        add_matvec(&self.a, y, f);
    }

    /// Stages 2..6, y_new and the error norm (NaN on non-finite values or a singular
    /// iteration matrix).
    fn attempt(&mut self, sys: &mut Sy, at: &Step<'_>, yn: &mut [f64], st: &mut Stats) -> f64 {
        let (t, h, y) = (at.t, at.h, at.y);
        if self.h_lu != h && !self.factor(h, st) {
            return f64::NAN;
        }
        if !self.lu_ok {
            return f64::NAN;
        }
        for s in 1..S {
            self.implicit_stage(sys, s, t, h, y);
        }
        st.rhs_evals += (S - 1) as u64;
        let n = self.n;
        for i in 0..n {
            let (mut sb, mut se) = (0.0, 0.0);
            for j in 0..S {
                let kj = self.kn[j * n + i] + self.kl[j * n + i];
                sb += B[j] * kj;
                se += (B[j] - BHAT[j]) * kj;
            }
            yn[i] = y[i] + h * sb;
            self.err[i] = h * se;
        }
        checked_error_norm(sys, &self.err, y, yn, &at.tol)
    }

    /// Builds the dense output and evaluates the next step's first stage at the new point.
    /// Returns false if N there is non-finite.
    fn accept(&mut self, sys: &mut Sy, at: &Step<'_>, y_new: &[f64], st: &mut Stats) -> bool {
        let (n, h) = (self.n, at.h);
        // First stage of the next step, computed into z (scratch) before committing.
        sys.nonlinear(at.t_new, y_new, &mut self.z);
        st.rhs_evals += 1;
        if !all_finite(&self.z) {
            return false;
        }
        let (yp, cont) = self.cont.split_at_mut(n);
        yp.copy_from_slice(at.y);
        for i in 0..n {
            for (r, bs) in BSTAR.iter().enumerate() {
                let mut s = 0.0;
                for j in 0..S {
                    s += bs[j] * (self.kn[j * n + i] + self.kl[j * n + i]);
                }
                cont[r * n + i] = h * s;
            }
        }
        self.kn[..n].copy_from_slice(&self.z);
        matvec(&self.a, y_new, &mut self.kl[..n]);
        true
    }

    fn interpolate(&self, th: f64, out: &mut [f64]) {
        let n = self.n;
        let (yp, c) = self.cont.split_at(n);
        for i in 0..n {
            out[i] = yp[i] + th * (c[i] + th * (c[n + i] + th * c[2 * n + i]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::*;
    use super::super::{Dopri5, Stepper, StepperOptions};
    use super::*;

    #[test]
    fn coefficients_consistent() {
        // Row sums equal the nodes for both tableaux (implicit one including its diagonal),
        // both weight vectors sum to one, the method is stiffly accurate (last implicit row =
        // b), and the dense-output weights reproduce b at theta = 1 (to their 15 digits).
        for s in 0..S {
            let se: f64 = AE[s].iter().sum();
            let si: f64 = AI[s].iter().sum::<f64>() + if s > 0 { GAMMA } else { 0.0 };
            assert!((se - C[s]).abs() < 1e-12, "explicit row {s}");
            assert!((si - C[s]).abs() < 1e-12, "implicit row {s}");
        }
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!((BHAT.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        for j in 0..S - 1 {
            assert!((AI[S - 1][j] - B[j]).abs() < 1e-16);
        }
        assert_eq!(B[S - 1], GAMMA);
        for i in 0..S {
            let s: f64 = (0..3).map(|j| BSTAR[j][i]).sum();
            assert!((s - B[i]).abs() < 1e-13, "bstar column {i}");
        }
        // Order-4 condition sum b_i c_i^3 = 1/4 for the shared weights/nodes.
        let q: f64 = (0..S).map(|i| B[i] * C[i].powi(3)).sum();
        assert!((q - 0.25).abs() < 1e-14);
    }

    #[test]
    fn fixed_step_order_four_with_coupling() {
        // The split oscillator puts half the stiffness in A and half in N, so the IMEX
        // coupling conditions matter; halving h must cut the error by ~2^4 = 16.
        let (ratio, errs) = halving_ratio(|o| Ark436::new(2, o), 0.2, 10.0);
        assert!(ratio > 13.0 && ratio < 20.0, "ratio {ratio}, errs {errs:?}");
    }

    #[test]
    fn tolerance_proportionality() {
        let [e1, e2] = errors_at_tolerances(|o| Ark436::new(2, o), [1e-5, 1e-8], 20.0);
        assert!(e1 / e2 > 100.0, "{e1} {e2}");
        assert!(e2 < 1e-5, "{e2}");
    }

    #[test]
    fn dense_output_mid_step() {
        let worst = dense_output_worst(&mut Ark436::new(2, StepperOptions::with_tol(1e-8, 1e-8)));
        // 3rd-order interpolant of a 4th-order method: error at mid-step somewhat above the
        // local tolerance; 100x tol still excludes a linear interpolant (~1e-4 here).
        assert!(worst < 100.0 * 1e-8, "{worst}");
    }

    #[test]
    fn lu_solve_matches_matrix() {
        // Solving M x = b with the stored factors must reproduce b = M x for a non-symmetric
        // A needing pivoting (h*gamma*A dominates the identity).
        let mut st = Ark436Scheme::new(3);
        st.a.copy_from_slice(&[0.0, 2.0, -1.0, 3.0, 0.5, 4.0, -2.0, 1.0, 0.0]);
        assert!(st.factor(10.0, &mut Stats::default()));
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        for i in 0..3 {
            let mut s = x[i];
            for j in 0..3 {
                s -= 10.0 * GAMMA * st.a[i * 3 + j] * x[j];
            }
            b[i] = s;
        }
        Ark436Scheme::solve(&st.lu, &st.piv, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-13, "{b:?}");
        }
    }

    #[test]
    fn stats_and_counts() {
        let mut sys = SplitOscillator::new(1.0, 0.5);
        let mut st = Ark436::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        let (_, s) = run_to(&mut st, &mut sys, &init, 10.0);
        // 2 in reset + 5 per attempt + 1 per accepted step (first stage of the next step).
        assert_eq!(s.rhs_evals, 2 + 5 * (s.steps + s.rejected) + s.steps);
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.lu_decomps >= 1 && s.lu_decomps <= s.steps + s.rejected);
        assert!(s.steps > 10 && s.steps < 2000, "{s:?}");
    }

    #[test]
    fn failures_reported() {
        check_failures(|| Ark436::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }

    #[test]
    fn stiff_split_far_fewer_steps_than_dopri5() {
        // Damped fast oscillator (omega = 1 rad/s) driven slowly, coupled to a slow pendulum
        // (see `StiffSplit`, forcing in A); reference from DOP853 at rtol 1e-13. Measured at
        // tol 1e-4: ARK ~57 steps, DOPRI5 ~750 (stability-limited, h ~ 2.7 s).
        let sys0 = StiffSplit::default();
        let t_end = sys0.t_end;
        let reference = sys0.reference(t_end);
        let tol = 1e-4;
        let run = |st: &mut dyn Stepper<StiffSplit>| {
            let mut sys = StiffSplit::default();
            let init = sys.y0();
            st.reset(&mut sys, 0.0, &init);
            while st.t() < t_end {
                st.step(&mut sys, t_end).unwrap();
            }
            let y = st.y();
            let err = (0..6)
                .map(|i| (y[i] - reference[i]).abs() / (1.0 + reference[i].abs()))
                .fold(0.0, f64::max);
            (st.stats().steps, err)
        };
        let o = StepperOptions::with_tol(tol, tol);
        let (n_ark, e_ark) = run(&mut Ark436::new(6, o));
        let (n_dp, e_dp) = run(&mut Dopri5::new(6, o));
        println!(
            "stiff split: ARK {n_ark} steps err {e_ark:.1e}; DOPRI5 {n_dp} steps err {e_dp:.1e}"
        );
        // "Far fewer": at least 5x fewer steps. Accuracy: global error (relative to 1 + |y|)
        // within the tolerance over ~320 fast periods.
        assert!(n_ark * 5 < n_dp, "{n_ark} vs {n_dp}");
        assert!(e_ark < tol, "{e_ark}");
    }
}
