//! Dormand–Prince 5(4) explicit Runge–Kutta method ([`Dopri5`]): the tableau, the FSAL stages,
//! the embedded error estimate and Shampine's 4th-order dense output, driven by the shared
//! [`Adaptive`] step control (Hairer's PI-stabilised controller), as in Hairer's DOPRI5
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., §II.4–II.6). Coefficient values are
//! those published there (also in SUNDIALS `DORMAND_PRINCE_7_4_5`).

// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{
    all_finite, blocks_mut, checked_error_norm, start_explicit, Adaptive, ControlParams, RkScheme,
    SchemeInfo, Step,
};
use super::{OdeSystem, Stats};

/// Nodes c₂..c₅ (c₆ = c₇ = 1).
const C: [f64; 4] = [1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0];
/// Rows 2..6 of the Runge–Kutta matrix (a_ij, j < i).
const A2: [f64; 1] = [1.0 / 5.0];
const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
const A5: [f64; 4] = [
    19372.0 / 6561.0,
    -25360.0 / 2187.0,
    64448.0 / 6561.0,
    -212.0 / 729.0,
];
#[rustfmt::skip]
const A6: [f64; 5] = [
    9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0,
];
/// 5th-order weights b₁..b₆ (= row 7 of the matrix, FSAL; b₂ = 0 is never multiplied).
#[rustfmt::skip]
const B: [f64; 6] = [
    35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0,
];
/// Error coefficients e₁..e₇: 5th-order weights minus the embedded 4th-order ones (e₂ = 0).
#[rustfmt::skip]
const E: [f64; 7] = [
    71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0,
    -1.0 / 40.0,
];
/// Shampine's (1986) dense output d₁..d₇, as in Hairer's DOPRI5 (d₂ = 0).
#[rustfmt::skip]
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0,
];

/// Dormand–Prince 5(4) with FSAL and 4th-order dense output under the shared
/// [`Adaptive`] driver. 6 RHS evaluations per attempted step (+2 per `reset` with automatic
/// first step). Controller: safety 0.9, step ratio in [0.2, 10], Lund stabilisation
/// beta = 0.04 (Hairer's defaults).
pub type Dopri5 = Adaptive<Dopri5Scheme>;

/// The Dormand–Prince 5(4) stages, error estimate and dense output (see [`Dopri5`]).
#[derive(Clone, Debug)]
pub struct Dopri5Scheme {
    n: usize,
    y_stage: Vec<f64>,
    /// Stage derivatives k1..k7, each of length n (k[0] holds f(t, y) between steps).
    k: Vec<f64>,
    /// Dense-output coefficients r1..r5.
    rcont: Vec<f64>,
}

impl SchemeInfo for Dopri5Scheme {
    fn new(dim: usize) -> Self {
        Dopri5Scheme {
            n: dim,
            y_stage: vec![0.0; dim],
            k: vec![0.0; 7 * dim],
            rcont: vec![0.0; 5 * dim],
        }
    }
    fn control() -> ControlParams {
        ControlParams {
            expo: 0.2,
            beta: 0.04,
            fac_min: 0.2,
            fac_max: 10.0,
            hold_below: 1.0,
            step_grid: 0,
            init_order: 5,
        }
    }
}

impl<S: OdeSystem + ?Sized> RkScheme<S> for Dopri5Scheme {
    fn start(&mut self, sys: &mut S, t: f64, y: &[f64], stats: &mut Stats) -> bool {
        start_explicit(sys, t, y, &mut self.k[..self.n], &mut self.rcont, stats)
    }

    fn start_derivative(&self, f0: &mut [f64]) {
        f0.copy_from_slice(&self.k[..self.n]);
    }

    /// Stages 2..7 (the 7th is FSAL, f at the new point) and the error norm.
    fn attempt(&mut self, sys: &mut S, at: &Step<'_>, yn: &mut [f64], stats: &mut Stats) -> f64 {
        let (n, t, h, y) = (self.n, at.t, at.h, at.y);
        let ys = &mut self.y_stage;
        let [k1, k2, k3, k4, k5, k6, k7] = blocks_mut(&mut self.k, n);
        for i in 0..n {
            ys[i] = y[i] + h * A2[0] * k1[i];
        }
        sys.rhs(t + C[0] * h, ys, k2);
        for i in 0..n {
            ys[i] = y[i] + h * (A3[0] * k1[i] + A3[1] * k2[i]);
        }
        sys.rhs(t + C[1] * h, ys, k3);
        for i in 0..n {
            ys[i] = y[i] + h * (A4[0] * k1[i] + A4[1] * k2[i] + A4[2] * k3[i]);
        }
        sys.rhs(t + C[2] * h, ys, k4);
        for i in 0..n {
            let s = A5[0] * k1[i] + A5[1] * k2[i] + A5[2] * k3[i] + A5[3] * k4[i];
            ys[i] = y[i] + h * s;
        }
        sys.rhs(t + C[3] * h, ys, k5);
        for i in 0..n {
            let s = A6[0] * k1[i] + A6[1] * k2[i] + A6[2] * k3[i] + A6[3] * k4[i] + A6[4] * k5[i];
            ys[i] = y[i] + h * s;
        }
        sys.rhs(t + h, ys, k6);
        for i in 0..n {
            let s = B[0] * k1[i] + B[2] * k3[i] + B[3] * k4[i] + B[4] * k5[i] + B[5] * k6[i];
            yn[i] = y[i] + h * s;
        }
        sys.rhs(t + h, yn, k7);
        stats.rhs_evals += 6;
        // Error estimate into y_stage.
        for i in 0..n {
            let s = E[0] * k1[i] + E[2] * k3[i] + E[3] * k4[i] + E[4] * k5[i] + E[5] * k6[i];
            ys[i] = h * (s + E[6] * k7[i]);
        }
        if all_finite(k7) {
            checked_error_norm(sys, ys, y, yn, &at.tol)
        } else {
            f64::NAN
        }
    }

    /// Shampine's dense output; the FSAL stage becomes the next k1. Never fails (the FSAL
    /// stage was checked in `attempt`).
    fn accept(&mut self, _sys: &mut S, at: &Step<'_>, y_new: &[f64], _st: &mut Stats) -> bool {
        let (n, h, y) = (self.n, at.h, at.y);
        let [k1, _k2, k3, k4, k5, k6, k7] = blocks_mut(&mut self.k, n);
        let [r1, r2, r3, r4, r5] = blocks_mut(&mut self.rcont, n);
        for i in 0..n {
            let ydiff = y_new[i] - y[i];
            let bspl = h * k1[i] - ydiff;
            r1[i] = y[i];
            r2[i] = ydiff;
            r3[i] = bspl;
            r4[i] = ydiff - h * k7[i] - bspl;
            let s = D[0] * k1[i] + D[2] * k3[i] + D[3] * k4[i] + D[4] * k5[i] + D[5] * k6[i];
            r5[i] = h * (s + D[6] * k7[i]);
        }
        k1.copy_from_slice(k7);
        true
    }

    fn interpolate(&self, s: f64, out: &mut [f64]) {
        let n = self.n;
        let s1 = 1.0 - s;
        let r = &self.rcont;
        for i in 0..n {
            out[i] = r[i]
                + s * (r[n + i] + s1 * (r[2 * n + i] + s * (r[3 * n + i] + s1 * r[4 * n + i])));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::*;
    use super::super::StepperOptions;
    use super::*;

    #[test]
    fn coefficients_consistent() {
        // Row sums equal the nodes, weights sum to one, error weights sum to zero: basic
        // Runge–Kutta consistency conditions, which catch mistyped coefficients.
        let rows: [(&[f64], f64); 6] = [
            (&A2, C[0]),
            (&A3, C[1]),
            (&A4, C[2]),
            (&A5, C[3]),
            (&A6, 1.0),
            (&B, 1.0),
        ];
        for (r, c) in rows {
            assert!((r.iter().sum::<f64>() - c).abs() < 1e-14);
        }
        assert_eq!((B[1], E[1], D[1]), (0.0, 0.0, 0.0));
        assert!(E.iter().sum::<f64>().abs() < 1e-15);
        assert!(D.iter().sum::<f64>().abs() < 1e-13);
    }

    #[test]
    fn fixed_step_order_five() {
        // Fixed steps (h_init = h_max, tolerance so loose every step passes): halving h must
        // reduce the global error of the harmonic oscillator by ~2^5 = 32.
        let (ratio, errs) = halving_ratio(|o| Dopri5::new(2, o), 0.2, 10.0);
        assert!(ratio > 25.0 && ratio < 40.0, "ratio {ratio}, errs {errs:?}");
    }

    #[test]
    fn tolerance_proportionality() {
        // Global error must fall roughly like tol^(5/6) or faster over 3 decades.
        let [e1, e2] = errors_at_tolerances(|o| Dopri5::new(2, o), [1e-5, 1e-8], 20.0);
        assert!(e1 / e2 > 100.0, "{e1} {e2}");
        assert!(e2 < 1e-6, "{e2}");
    }

    #[test]
    fn dense_output_mid_step() {
        let worst = dense_output_worst(&mut Dopri5::new(2, StepperOptions::with_tol(1e-8, 1e-8)));
        // 4th-order interpolant: error at mid-steps comparable to the local tolerance; 50x
        // tol is a loose but order-sensitive bound (a linear interpolant would give ~1e-3).
        assert!(worst < 50.0 * 1e-8, "{worst}");
    }

    #[test]
    fn stats_and_counts() {
        let mut sys = HarmonicOscillator::new(1.0);
        let mut st = Dopri5::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        let (_, s) = run_to(&mut st, &mut sys, &init, 10.0);
        // 2 evaluations in reset (f0, first-step estimate) + 6 per attempt.
        assert_eq!(s.rhs_evals, 2 + 6 * (s.steps + s.rejected));
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.steps > 10 && s.steps < 1000, "{s:?}");
    }

    #[test]
    fn failures_reported() {
        check_failures(|| Dopri5::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }
}
