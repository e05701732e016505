//! The model as an ODE system in scaled variables ([`ScaledSystem`]): the angle rates are
//! divided by the orbit rate ω so that one absolute tolerance fits every component; the
//! constant linear modal block for the IMEX and exponential methods; and a small cache of the
//! last evaluations, so that the event path's evaluation at a step end reuses the stepper's own
//! stage there.

use crate::model::{Latches, Model, Outputs};
use crate::ode::kernels::{pack_submatrix, packed_matvec};
use crate::ode::{OdeSystem, SplitSystem};
use crate::state::StateLayout;

/// The model as an ODE system in scaled variables (so one absolute tolerance fits all
/// components): physical = scale ⊙ internal; angle rates are scaled by ω.
pub struct ScaledSystem<'a> {
    pub(super) model: &'a Model,
    /// Current latches.
    pub latches: Latches,
    scale: Vec<f64>,
    /// Physical state of the last evaluation (or cache hit).
    pub(super) yp: Vec<f64>,
    dyp: Vec<f64>,
    /// Outputs of the last evaluation.
    pub out: Outputs,
    /// Evaluations so far.
    pub evals: u64,
    a_lin: Vec<f64>,
    /// A's non-zero block packed for [`packed_matvec`]: its columns are those of q and q̇
    /// (`lin_cols`), its rows those of q and (u₁, q̇) (`lin_rows`, padded to `lin_stride`).
    lin_packed: Vec<f64>,
    lin_rows: Vec<usize>,
    lin_cols: Vec<usize>,
    lin_stride: usize,
    /// A y on `lin_rows` (scratch of `nonlinear`).
    lin_acc: Vec<f64>,
    /// The last [`CACHE_SLOTS`] evaluations (time, latches, internal state, outputs), so that
    /// the driver's event and output evaluation at a step end reuses the stepper's own stage
    /// there (Dopri5's FSAL stage, DOP853's end-point stage) instead of repeating it.
    cache: [CacheSlot; CACHE_SLOTS],
    cache_next: usize,
}

/// Number of remembered evaluations: DOP853 evaluates 3 dense-output stages after its
/// end-point stage, and the driver evaluates the step midpoint before the step end.
const CACHE_SLOTS: usize = 5;

#[derive(Clone)]
struct CacheSlot {
    t: f64,
    latches: Latches,
    y: [f64; CACHE_DIM],
    out: Outputs,
    valid: bool,
}

/// Largest state dimension (that of `MAX_MODES` modes).
const CACHE_DIM: usize = StateLayout::new(crate::params::MAX_MODES).dim();

impl<'a> ScaledSystem<'a> {
    /// Wraps a model.
    pub fn new(model: &'a Model) -> Self {
        let n = model.dim();
        let sl = model.layout();
        let mut scale = vec![1.0; n];
        scale[sl.alpha_rate()] = model.omega;
        scale[sl.beta_rate()] = model.omega;
        let a_lin = linear_matrix(model, &scale);
        // Only the rows of q and of (u₁, q̇) are non-zero in A, and only the columns of q and
        // q̇ (not u₁).
        let lin_rows: Vec<usize> = sl.modal_coords().chain(sl.axial_rates()).collect();
        let lin_cols: Vec<usize> = sl.modal_coords().chain(sl.modal_rates()).collect();
        let lin_stride = lin_rows.len().next_multiple_of(4);
        let mut lin_packed = vec![0.0; lin_stride * lin_cols.len()];
        let rows = lin_rows.iter().copied();
        pack_submatrix(n, &a_lin, rows, &lin_cols, lin_stride, &mut lin_packed);
        ScaledSystem {
            model,
            latches: Latches::default(),
            scale,
            yp: vec![0.0; n],
            dyp: vec![0.0; n],
            out: Outputs::default(),
            evals: 0,
            a_lin,
            lin_packed,
            lin_rows,
            lin_cols,
            lin_stride,
            lin_acc: vec![0.0; lin_stride],
            cache: std::array::from_fn(|_| CacheSlot {
                t: f64::NAN,
                latches: Latches::default(),
                y: [0.0; CACHE_DIM],
                out: Outputs::default(),
                valid: false,
            }),
            cache_next: 0,
        }
    }

    /// Physical state from internal.
    pub fn to_physical(&self, y: &[f64], out: &mut [f64]) {
        for i in 0..y.len() {
            out[i] = y[i] * self.scale[i];
        }
    }

    /// Internal state from physical.
    pub fn to_internal(&self, y: &[f64], out: &mut [f64]) {
        for i in 0..y.len() {
            out[i] = y[i] / self.scale[i];
        }
    }

    /// Evaluates the model at internal state `y`, leaving outputs in `self.out` and the physical
    /// state in `self.yp`.
    fn eval(&mut self, t: f64, y: &[f64]) {
        self.scale_in(y);
        self.model.evaluate(
            t,
            &self.yp,
            &self.latches,
            &mut self.dyp,
            &mut self.out,
            None,
        );
        self.evals += 1;
        let slot = &mut self.cache[self.cache_next];
        self.cache_next = (self.cache_next + 1) % CACHE_SLOTS;
        slot.t = t;
        slot.latches = self.latches;
        slot.y[..y.len()].copy_from_slice(y);
        slot.out = self.out;
        slot.valid = true;
    }

    /// `self.yp = scale ⊙ y`. Only the two angle rates have a scale other than 1 (and x·1 = x
    /// exactly), so only they are multiplied.
    #[inline(always)]
    fn scale_in(&mut self, y: &[f64]) {
        let sl = self.model.layout();
        self.yp.copy_from_slice(y);
        for i in [sl.alpha_rate(), sl.beta_rate()] {
            self.yp[i] = y[i] * self.scale[i];
        }
    }

    /// Outputs (in `self.out`) and physical state (in `self.yp`) at internal state `y`: from
    /// the cache when the same (t, y, latches) was evaluated recently (bit-for-bit the same
    /// result, as the model is a pure function of them), else by a fresh evaluation.
    pub(super) fn eval_outputs(&mut self, t: f64, y: &[f64]) {
        let n = y.len();
        let hit = self.cache.iter().position(|c| {
            c.valid
                && c.t.to_bits() == t.to_bits()
                && c.latches == self.latches
                && c.y[..n]
                    .iter()
                    .zip(y)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        });
        match hit {
            Some(k) => {
                self.out = self.cache[k].out;
                self.scale_in(y);
            }
            None => self.eval(t, y),
        }
    }
}

impl OdeSystem for ScaledSystem<'_> {
    fn dim(&self) -> usize {
        self.scale.len()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.eval(t, y);
        // As in `scale_in`: x / 1 = x exactly, so only the angle rates are divided.
        dydt.copy_from_slice(&self.dyp);
        let sl = self.model.layout();
        for i in [sl.alpha_rate(), sl.beta_rate()] {
            dydt[i] = self.dyp[i] / self.scale[i];
        }
    }

    /// The deployed length ℓ is weighed against its distance to the nearer of its two event
    /// levels, min(ℓ, L − ℓ), at the end of the step where that is larger: the tether-end event
    /// (g = L − ℓ) and the brake that acts there need ℓ's absolute error small against L − ℓ,
    /// which rtol·ℓ (≈ 1 m at rtol 1e-5, ℓ ≈ 100 km) is not (docs/model.md §7, "The length's
    /// error weight"). Every other component keeps Hairer's max(|y₀|, |y₁|).
    #[inline]
    fn tolerance_magnitude(&self, i: usize, y0: f64, y1: f64) -> f64 {
        if i == self.model.layout().length() {
            let full = self.model.params.tether.length_m;
            let near = |l: f64| l.abs().min((full - l).abs());
            near(y0).max(near(y1))
        } else {
            y0.abs().max(y1.abs())
        }
    }
}

impl SplitSystem for ScaledSystem<'_> {
    /// The linear modal block: q̇ = u_q and the elastic terms −M⁻¹(K q + C q̇) in the (u₁, q̈)
    /// rows (constant because the mass matrix, stiffness and damping are constant).
    fn linear_part(&self, a: &mut [f64]) {
        a.copy_from_slice(&self.a_lin);
    }
    fn nonlinear(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.rhs(t, y, out);
        let acc = &mut self.lin_acc;
        packed_matvec(self.lin_stride, &self.lin_packed, &self.lin_cols, y, acc);
        for (&r, v) in self.lin_rows.iter().zip(acc.iter()) {
            out[r] -= v;
        }
    }
}

/// The constant linear part A of the scaled system (row-major).
fn linear_matrix(model: &Model, scale: &[f64]) -> Vec<f64> {
    let n = model.dim();
    let nu = model.nu;
    let sl = model.layout();
    let mut a = vec![0.0; n * n];
    let cratio = model.params.tether.damping_pa_s / model.params.tether.elastic_modulus_pa;
    for i in 0..nu {
        a[sl.modal(i) * n + sl.modal_rate(i)] = 1.0;
    }
    let coefs = model.elastic_accel_coefs();
    for (row, coef) in sl.axial_rates().zip(coefs.iter()) {
        for j in 0..nu {
            let mut kq = 0.0;
            for (i, c) in coef.iter().enumerate() {
                kq += c * model.stiffness[i * nu + j];
            }
            a[row * n + sl.modal(j)] = -kq;
            a[row * n + sl.modal_rate(j)] = -kq * cratio;
        }
    }
    for r in 0..n {
        for c in 0..n {
            a[r * n + c] *= scale[c] / scale[r];
        }
    }
    a
}
