//! Hairer's DOP853 ([`Dop853`]): explicit Runge–Kutta of order 8 (Dormand & Prince, 12 stages,
//! FSAL): the tableau, the combined embedded 5th/3rd-order error estimator and the 7th-order
//! dense output (3 extra stages per step), under the shared [`Adaptive`] step-size control. Coefficient VALUES are those of
//! Hairer's `dop853.f` as reproduced in SciPy's `scipy/integrate/_ivp/dop853_coefficients.py`;
//! the code is written independently.

// Coefficients are kept with all the digits of their published source.
#![allow(clippy::excessive_precision)]
// Index loops mirror the published formulas in these numeric kernels.
#![allow(clippy::needless_range_loop)]

use super::adaptive::{
    all_finite, start_explicit, Adaptive, ControlParams, RkScheme, SchemeInfo, Step,
};
use super::{OdeSystem, Stats, Tolerances};

/// Stages of the main method (stage 13, index 12, is f(t+h, y_new), reused as the next k1).
const N_STAGES: usize = 12;
/// Stages including the three extra ones for dense output.
const N_EXT: usize = 16;

/// Nodes c_i, i = 0..16.
const C: [f64; N_EXT] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];

/// Nonzero entries (row, column, value) of the extended Runge–Kutta matrix; row 12 holds the
/// 8th-order weights b.
#[rustfmt::skip]
const A_ENTRIES: &[(usize, usize, f64)] = &[
    (1, 0, 5.26001519587677318785587544488e-2),
    (2, 0, 1.97250569845378994544595329183e-2),
    (2, 1, 5.91751709536136983633785987549e-2),
    (3, 0, 2.95875854768068491816892993775e-2),
    (3, 2, 8.87627564304205475450678981324e-2),
    (4, 0, 2.41365134159266685502369798665e-1),
    (4, 2, -8.84549479328286085344864962717e-1),
    (4, 3, 9.24834003261792003115737966543e-1),
    (5, 0, 3.7037037037037037037037037037e-2),
    (5, 3, 1.70828608729473871279604482173e-1),
    (5, 4, 1.25467687566822425016691814123e-1),
    (6, 0, 3.7109375e-2),
    (6, 3, 1.70252211019544039314978060272e-1),
    (6, 4, 6.02165389804559606850219397283e-2),
    (6, 5, -1.7578125e-2),
    (7, 0, 3.70920001185047927108779319836e-2),
    (7, 3, 1.70383925712239993810214054705e-1),
    (7, 4, 1.07262030446373284651809199168e-1),
    (7, 5, -1.53194377486244017527936158236e-2),
    (7, 6, 8.27378916381402288758473766002e-3),
    (8, 0, 6.24110958716075717114429577812e-1),
    (8, 3, -3.36089262944694129406857109825),
    (8, 4, -8.68219346841726006818189891453e-1),
    (8, 5, 2.75920996994467083049415600797e1),
    (8, 6, 2.01540675504778934086186788979e1),
    (8, 7, -4.34898841810699588477366255144e1),
    (9, 0, 4.77662536438264365890433908527e-1),
    (9, 3, -2.48811461997166764192642586468),
    (9, 4, -5.90290826836842996371446475743e-1),
    (9, 5, 2.12300514481811942347288949897e1),
    (9, 6, 1.52792336328824235832596922938e1),
    (9, 7, -3.32882109689848629194453265587e1),
    (9, 8, -2.03312017085086261358222928593e-2),
    (10, 0, -9.3714243008598732571704021658e-1),
    (10, 3, 5.18637242884406370830023853209),
    (10, 4, 1.09143734899672957818500254654),
    (10, 5, -8.14978701074692612513997267357),
    (10, 6, -1.85200656599969598641566180701e1),
    (10, 7, 2.27394870993505042818970056734e1),
    (10, 8, 2.49360555267965238987089396762),
    (10, 9, -3.0467644718982195003823669022),
    (11, 0, 2.27331014751653820792359768449),
    (11, 3, -1.05344954667372501984066689879e1),
    (11, 4, -2.00087205822486249909675718444),
    (11, 5, -1.79589318631187989172765950534e1),
    (11, 6, 2.79488845294199600508499808837e1),
    (11, 7, -2.85899827713502369474065508674),
    (11, 8, -8.87285693353062954433549289258),
    (11, 9, 1.23605671757943030647266201528e1),
    (11, 10, 6.43392746015763530355970484046e-1),
    (12, 0, 5.42937341165687622380535766363e-2),
    (12, 5, 4.45031289275240888144113950566),
    (12, 6, 1.89151789931450038304281599044),
    (12, 7, -5.8012039600105847814672114227),
    (12, 8, 3.1116436695781989440891606237e-1),
    (12, 9, -1.52160949662516078556178806805e-1),
    (12, 10, 2.01365400804030348374776537501e-1),
    (12, 11, 4.47106157277725905176885569043e-2),
    (13, 0, 5.61675022830479523392909219681e-2),
    (13, 6, 2.53500210216624811088794765333e-1),
    (13, 7, -2.46239037470802489917441475441e-1),
    (13, 8, -1.24191423263816360469010140626e-1),
    (13, 9, 1.5329179827876569731206322685e-1),
    (13, 10, 8.20105229563468988491666602057e-3),
    (13, 11, 7.56789766054569976138603589584e-3),
    (13, 12, -8.298e-3),
    (14, 0, 3.18346481635021405060768473261e-2),
    (14, 5, 2.83009096723667755288322961402e-2),
    (14, 6, 5.35419883074385676223797384372e-2),
    (14, 7, -5.49237485713909884646569340306e-2),
    (14, 10, -1.08347328697249322858509316994e-4),
    (14, 11, 3.82571090835658412954920192323e-4),
    (14, 12, -3.40465008687404560802977114492e-4),
    (14, 13, 1.41312443674632500278074618366e-1),
    (15, 0, -4.28896301583791923408573538692e-1),
    (15, 5, -4.69762141536116384314449447206),
    (15, 6, 7.68342119606259904184240953878),
    (15, 7, 4.06898981839711007970213554331),
    (15, 8, 3.56727187455281109270669543021e-1),
    (15, 12, -1.39902416515901462129418009734e-3),
    (15, 13, 2.9475147891527723389556272149),
    (15, 14, -9.15095847217987001081870187138),
];

/// b minus the 3rd-order weights (`bhh`) are subtracted at stages 0, 8, 11.
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// 5th-order error weights (b minus the embedded 5th-order weights), stages 0..12.
const E5: [f64; N_STAGES] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

/// Dense-output coefficients for the polynomial terms 4..7 (the first three follow from the
/// step's end values and derivatives).
#[rustfmt::skip]
const D: [[f64; N_EXT]; 4] = [
    [-0.84289382761090128651353491142e1, 0.0, 0.0, 0.0, 0.0,
     0.56671495351937776962531783590, -0.30689499459498916912797304727e1,
     0.23846676565120698287728149680e1, 0.21170345824450282767155149946e1,
     -0.87139158377797299206789907490, 0.22404374302607882758541771650e1,
     0.63157877876946881815570249290, -0.88990336451333310820698117400e-1,
     0.18148505520854727256656404962e2, -0.91946323924783554000451984436e1,
     -0.44360363875948939664310572000e1],
    [0.10427508642579134603413151009e2, 0.0, 0.0, 0.0, 0.0,
     0.24228349177525818288430175319e3, 0.16520045171727028198505394887e3,
     -0.37454675472269020279518312152e3, -0.22113666853125306036270938578e2,
     0.77334326684722638389603898808e1, -0.30674084731089398182061213626e2,
     -0.93321305264302278729567221706e1, 0.15697238121770843886131091075e2,
     -0.31139403219565177677282850411e2, -0.93529243588444783865713862664e1,
     0.35816841486394083752465898540e2],
    [0.19985053242002433820987653617e2, 0.0, 0.0, 0.0, 0.0,
     -0.38703730874935176555105901742e3, -0.18917813819516756882830838328e3,
     0.52780815920542364900561016686e3, -0.11573902539959630126141871134e2,
     0.68812326946963000169666922661e1, -0.10006050966910838403183860980e1,
     0.77771377980534432092869265740, -0.27782057523535084065932004339e1,
     -0.60196695231264120758267380846e2, 0.84320405506677161018159903784e2,
     0.11992291136182789328035130030e2],
    [-0.25693933462703749003312586129e2, 0.0, 0.0, 0.0, 0.0,
     -0.15418974869023643374053993627e3, -0.23152937917604549567536039109e3,
     0.35763911791061412378285349910e3, 0.93405324183624310003907691704e2,
     -0.37458323136451633156875139351e2, 0.10409964950896230045147246184e3,
     0.29840293426660503123344363579e2, -0.43533456590011143754432175058e2,
     0.96324553959188282948394950600e2, -0.39177261675615439165231486172e2,
     -0.14972683625798562581422125276e3],
];

/// Hairer's DOP853 under the shared [`Adaptive`] driver. 12 RHS evaluations per accepted
/// step (11 per rejected attempt) plus 3 for the 7th-order dense output (skipped when disabled
/// with [`Dop853::set_dense_output`]), +2 per `reset` with automatic first step. Controller:
/// safety 0.9, step ratio in [1/3, 6], no Lund stabilisation (Hairer's defaults).
pub type Dop853 = Adaptive<Dop853Scheme>;

/// The DOP853 stages, error estimator and dense output (see [`Dop853`]).
#[derive(Clone, Debug)]
pub struct Dop853Scheme {
    n: usize,
    a: Box<[[f64; N_EXT]; N_EXT]>,
    dense: bool,
    y_stage: Vec<f64>,
    /// Stage derivatives, N_EXT blocks of length n; block 0 holds f(t, y) between steps.
    k: Vec<f64>,
    /// Dense output: y_prev followed by 7 coefficient vectors.
    cont: Vec<f64>,
}

impl Adaptive<Dop853Scheme> {
    /// Enables (default) or disables the 7th-order dense output. When disabled, the 3 extra
    /// RHS evaluations per step are saved and `interpolate` uses the cubic Hermite polynomial
    /// through the step's end values and derivatives (3rd order).
    pub fn set_dense_output(&mut self, on: bool) {
        self.scheme.dense = on;
    }
}

impl SchemeInfo for Dop853Scheme {
    fn new(dim: usize) -> Self {
        let mut a = Box::new([[0.0; N_EXT]; N_EXT]);
        for &(i, j, v) in A_ENTRIES {
            a[i][j] = v;
        }
        Dop853Scheme {
            n: dim,
            a,
            dense: true,
            y_stage: vec![0.0; dim],
            k: vec![0.0; N_EXT * dim],
            cont: vec![0.0; 8 * dim],
        }
    }
    fn control() -> ControlParams {
        ControlParams {
            expo: 1.0 / 8.0,
            beta: 0.0,
            fac_min: 1.0 / 3.0,
            fac_max: 6.0,
            hold_below: 1.0,
            step_grid: 0,
            init_order: 8,
        }
    }
}

impl Dop853Scheme {
    /// ys = y + h * sum_j a[s][j] k_j over j < s.
    fn stage_state(&mut self, s: usize, h: f64, y: &[f64]) {
        let n = self.n;
        self.y_stage.copy_from_slice(y);
        for j in 0..s {
            let a = self.a[s][j];
            if a != 0.0 {
                let c = h * a;
                let kj = &self.k[j * n..(j + 1) * n];
                for (ys, kv) in self.y_stage.iter_mut().zip(kj) {
                    *ys += c * kv;
                }
            }
        }
    }

    /// Evaluates the stages `range` of the step from (t, y) with size h into `k`.
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        range: std::ops::Range<usize>,
        t: f64,
        h: f64,
        y: &[f64],
    ) {
        let n = self.n;
        for s in range {
            self.stage_state(s, h, y);
            sys.rhs(t + C[s] * h, &self.y_stage, &mut self.k[s * n..(s + 1) * n]);
        }
    }

    /// Hairer's combined 5th/3rd-order error norm of the step from `y` to `y_new`.
    fn error<S: OdeSystem + ?Sized>(
        &self,
        sys: &S,
        h: f64,
        y: &[f64],
        y_new: &[f64],
        tol: &Tolerances,
    ) -> f64 {
        let n = self.n;
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..n {
            let sk = tol.scale(sys, i, y[i], y_new[i]);
            let (mut s5, mut bsum) = (0.0, 0.0);
            for j in 0..N_STAGES {
                let kv = self.k[j * n + i];
                s5 += E5[j] * kv;
                bsum += self.a[N_STAGES][j] * kv;
            }
            let mut s3 = bsum;
            for &(j, v) in &BHH {
                s3 -= v * self.k[j * n + i];
            }
            e5 += (s5 / sk).powi(2);
            e3 += (s3 / sk).powi(2);
        }
        let mut deno = e5 + 0.01 * e3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * e5 / (deno * n.max(1) as f64).sqrt()
    }

    /// The dense-output polynomial from the stages of the step from `y` to `y_new`.
    fn build_dense(&mut self, h: f64, y: &[f64], y_new: &[f64]) {
        let n = self.n;
        let (yp, cont) = self.cont.split_at_mut(n);
        yp.copy_from_slice(y);
        for i in 0..n {
            let f_old = self.k[i];
            let f_new = self.k[N_STAGES * n + i];
            let dy = y_new[i] - y[i];
            cont[i] = dy;
            cont[n + i] = h * f_old - dy;
            cont[2 * n + i] = 2.0 * dy - h * (f_new + f_old);
            for r in 0..4 {
                let mut s = 0.0;
                if self.dense {
                    for (j, d) in D[r].iter().enumerate() {
                        if *d != 0.0 {
                            s += d * self.k[j * n + i];
                        }
                    }
                }
                cont[(3 + r) * n + i] = h * s;
            }
        }
    }
}

impl<S: OdeSystem + ?Sized> RkScheme<S> for Dop853Scheme {
    fn start(&mut self, sys: &mut S, t: f64, y: &[f64], stats: &mut Stats) -> bool {
        start_explicit(sys, t, y, &mut self.k[..self.n], &mut self.cont, stats)
    }

    fn start_derivative(&self, f0: &mut [f64]) {
        f0.copy_from_slice(&self.k[..self.n]);
    }

    /// Stages 1..11, y_new and the error norm.
    fn attempt(&mut self, sys: &mut S, at: &Step<'_>, yn: &mut [f64], stats: &mut Stats) -> f64 {
        let (t, h) = (at.t, at.h);
        self.stages(sys, 1..N_STAGES, t, h, at.y);
        stats.rhs_evals += (N_STAGES - 1) as u64;
        // y_new = y + h sum b_j k_j (row 12 of A).
        self.stage_state(N_STAGES, h, at.y);
        yn.copy_from_slice(&self.y_stage);
        let err = self.error(sys, h, at.y, yn, &at.tol);
        if all_finite(yn) {
            err
        } else {
            f64::NAN
        }
    }

    /// Evaluates f at the new point (FSAL) and the three dense-output stages, and builds the
    /// dense output. Returns false if the new derivative is non-finite.
    fn accept(&mut self, sys: &mut S, at: &Step<'_>, y_new: &[f64], stats: &mut Stats) -> bool {
        let (n, t, h) = (self.n, at.t, at.h);
        let fsal = N_STAGES * n..(N_STAGES + 1) * n;
        sys.rhs(t + h, y_new, &mut self.k[fsal.clone()]);
        stats.rhs_evals += 1;
        if !all_finite(&self.k[fsal.clone()]) {
            return false;
        }
        if self.dense {
            self.stages(sys, N_STAGES + 1..N_EXT, t, h, at.y);
            stats.rhs_evals += 3;
        }
        self.build_dense(h, at.y, y_new);
        self.k.copy_within(fsal, 0);
        true
    }

    fn interpolate(&self, x: f64, out: &mut [f64]) {
        let n = self.n;
        let x1 = 1.0 - x;
        let (yp, f) = self.cont.split_at(n);
        for i in 0..n {
            let c = |r: usize| f[r * n + i];
            out[i] = yp[i]
                + x * (c(0)
                    + x1 * (c(1) + x * (c(2) + x1 * (c(3) + x * (c(4) + x1 * (c(5) + x * c(6)))))));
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
        // Row sums of A equal the nodes C (all 16 rows, the extended ones included), the
        // 8th-order weights sum to 1, both error-weight vectors sum to 0: catches typos.
        let st = Dop853Scheme::new(1);
        for i in 1..N_EXT {
            let s: f64 = st.a[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-13, "row {i}: {s} vs {}", C[i]);
        }
        assert!((E5.iter().sum::<f64>()).abs() < 1e-13);
        let bhh: f64 = BHH.iter().map(|p| p.1).sum();
        assert!((bhh - 1.0).abs() < 1e-13);
        // The dense-output corrections vanish on constants (their weights sum to 0).
        for r in D {
            assert!(
                r.iter().sum::<f64>().abs() < 1e-10,
                "{}",
                r.iter().sum::<f64>()
            );
        }
    }

    #[test]
    fn fixed_step_order_eight() {
        // Halving a fixed step must cut the global error by ~2^8 = 256 (h = 0.8, 0.4 on the
        // oscillator over t in [0, 10]; errors ~1e-7 and ~4e-10, well above round-off).
        let (ratio, errs) = halving_ratio(|o| Dop853::new(2, o), 0.8, 10.0);
        assert!(
            ratio > 180.0 && ratio < 400.0,
            "ratio {ratio}, errs {errs:?}"
        );
    }

    #[test]
    fn tolerance_proportionality() {
        let [e1, e2] = errors_at_tolerances(|o| Dop853::new(2, o), [1e-5, 1e-9], 20.0);
        // 4 decades of tolerance should buy at least 3 decades of global error.
        assert!(e1 / e2 > 1000.0, "{e1} {e2}");
        assert!(e2 < 1e-7, "{e2}");
    }

    #[test]
    fn dense_output_mid_step() {
        let mut st = Dop853::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let worst = dense_output_worst(&mut st);
        // 7th-order interpolant: within a small multiple of the tolerance.
        assert!(worst < 10.0 * 1e-8, "{worst}");
        // Without the extra stages the Hermite fallback is much worse on these long steps.
        let mut st = Dop853::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        st.set_dense_output(false);
        let worst_h = dense_output_worst(&mut st);
        assert!(worst_h > 10.0 * worst, "{worst_h} vs {worst}");
    }

    #[test]
    fn stats_and_counts() {
        let mut sys = HarmonicOscillator::new(1.0);
        let mut st = Dop853::new(2, StepperOptions::with_tol(1e-8, 1e-8));
        let init = sys.y0();
        let (_, s) = run_to(&mut st, &mut sys, &init, 10.0);
        // 2 in reset + 11 per attempt + 1 (FSAL) + 3 (dense) per accepted step.
        assert_eq!(s.rhs_evals, 2 + 11 * (s.steps + s.rejected) + 4 * s.steps);
        assert_eq!(s.rhs_evals, sys.evals);
        assert!(s.steps > 3 && s.steps < 200, "{s:?}");
    }

    #[test]
    fn failures_reported() {
        check_failures(|| Dop853::new(1, StepperOptions::with_tol(1e-8, 1e-8)));
    }
}
