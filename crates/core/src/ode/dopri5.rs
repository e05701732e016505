//! Dormand–Prince 5(4) explicit Runge–Kutta method ([`Dopri5`]): the tableau, the FSAL stages,
//! the embedded error estimate and Shampine's 4th-order dense output, driven by the shared
//! [`Adaptive`] step control (Hairer's PI-stabilised controller), as in Hairer's DOPRI5
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., §II.4–II.6). Coefficient values are
//! those published there (also in SUNDIALS `DORMAND_PRINCE_7_4_5`).

// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{all_finite, error_norm, Adaptive, ControlParams, RkScheme, SchemeInfo};
use super::{OdeSystem, Stats, Tolerances};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order weights minus the embedded 4th-order ones.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Shampine's (1986) dense output, as in Hairer's DOPRI5.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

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
        let n = self.n;
        sys.rhs(t, y, &mut self.k[..n]);
        stats.rhs_evals += 1;
        // Dense output degenerates to the constant y until the first step.
        self.rcont[..n].copy_from_slice(y);
        self.rcont[n..].fill(0.0);
        all_finite(&self.k[..n])
    }

    fn start_derivative(&self, f0: &mut [f64]) {
        f0.copy_from_slice(&self.k[..self.n]);
    }

    fn eval_full(&mut self, sys: &mut S, t: f64, y: &[f64], f: &mut [f64]) {
        sys.rhs(t, y, f);
    }

    /// Stages 2..7 (the 7th is FSAL, f at the new point) and the error norm.
    fn attempt(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
        yn: &mut [f64],
        tol: &Tolerances,
        stats: &mut Stats,
    ) -> f64 {
        let n = self.n;
        let ys = &mut self.y_stage;
        let (k1, r) = self.k.split_at_mut(n);
        let (k2, r) = r.split_at_mut(n);
        let (k3, r) = r.split_at_mut(n);
        let (k4, r) = r.split_at_mut(n);
        let (k5, r) = r.split_at_mut(n);
        let (k6, k7) = r.split_at_mut(n);
        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, ys, k2);
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, ys, k3);
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, ys, k4);
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, ys, k5);
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.rhs(t + h, ys, k6);
        for i in 0..n {
            yn[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        sys.rhs(t + h, yn, k7);
        stats.rhs_evals += 6;
        // Error estimate into y_stage.
        for i in 0..n {
            ys[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        let err = error_norm(ys, y, yn, tol);
        if all_finite(yn) && all_finite(k7) {
            err
        } else {
            f64::NAN
        }
    }

    /// Shampine's dense output; the FSAL stage becomes the next k1. Never fails (the FSAL
    /// stage was checked in `attempt`).
    fn accept(
        &mut self,
        _sys: &mut S,
        _t: f64,
        h: f64,
        _t_new: f64,
        y: &[f64],
        y_new: &[f64],
        _stats: &mut Stats,
    ) -> bool {
        let n = self.n;
        let (k1, r) = self.k.split_at_mut(n);
        let (_k2, r) = r.split_at_mut(n);
        let (k3, r) = r.split_at_mut(n);
        let (k4, r) = r.split_at_mut(n);
        let (k5, r) = r.split_at_mut(n);
        let (k6, k7) = r.split_at_mut(n);
        let (r1, r) = self.rcont.split_at_mut(n);
        let (r2, r) = r.split_at_mut(n);
        let (r3, r) = r.split_at_mut(n);
        let (r4, r5) = r.split_at_mut(n);
        for i in 0..n {
            let ydiff = y_new[i] - y[i];
            let bspl = h * k1[i] - ydiff;
            r1[i] = y[i];
            r2[i] = ydiff;
            r3[i] = bspl;
            r4[i] = ydiff - h * k7[i] - bspl;
            r5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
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
    use super::super::{Stepper, StepperOptions};
    use super::*;

    #[test]
    fn coefficients_consistent() {
        // Row sums equal the nodes, weights sum to one, error weights sum to zero: basic
        // Runge–Kutta consistency conditions, which catch mistyped coefficients.
        let rows: [(&[f64], f64); 6] = [
            (&[A21], C2),
            (&[A31, A32], C3),
            (&[A41, A42, A43], C4),
            (&[A51, A52, A53, A54], C5),
            (&[A61, A62, A63, A64, A65], 1.0),
            (&[A71, A73, A74, A75, A76], 1.0),
        ];
        for (r, c) in rows {
            assert!((r.iter().sum::<f64>() - c).abs() < 1e-14);
        }
        assert!((E1 + E3 + E4 + E5 + E6 + E7).abs() < 1e-15);
        assert!((D1 + D3 + D4 + D5 + D6 + D7).abs() < 1e-13);
    }

    #[test]
    fn fixed_step_order_five() {
        // Fixed steps (h_init = h_max, tolerance so loose every step passes): halving h must
        // reduce the global error of the harmonic oscillator by ~2^5 = 32.
        let errs: Vec<f64> = [0.2, 0.1]
            .iter()
            .map(|&h| fixed_step_error(&mut Dopri5::new(2, fixed_opts(h)), 10.0))
            .collect();
        let ratio = errs[0] / errs[1];
        assert!(ratio > 25.0 && ratio < 40.0, "ratio {ratio}, errs {errs:?}");
    }

    #[test]
    fn tolerance_proportionality() {
        // Global error must fall roughly like tol^(5/6) or faster over 3 decades.
        let e = |tol| {
            adaptive_error(
                &mut Dopri5::new(2, StepperOptions::with_tol(tol, tol)),
                20.0,
            )
        };
        let (e1, e2) = (e(1e-5), e(1e-8));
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
        st.reset(&mut sys, 0.0, &init);
        while Stepper::<HarmonicOscillator>::t(&st) < 10.0 {
            st.step(&mut sys, 10.0).unwrap();
        }
        let s = Stepper::<HarmonicOscillator>::stats(&st);
        // 2 evaluations in reset (f0, first-step estimate) + 6 per attempt.
        assert_eq!(s.rhs_evals, 2 + 6 * (s.steps + s.rejected));
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.steps > 10 && s.steps < 1000, "{s:?}");
        assert_eq!(Stepper::<HarmonicOscillator>::t(&st), 10.0);
    }

    #[test]
    fn failures_reported() {
        check_failures(|| Dopri5::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }
}
