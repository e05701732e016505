//! Criterion benches of `tether-core`:
//!
//! * `rhs/nu{1,3,5}/drag_{on,off}`: one evaluation of the equations of motion
//!   (`Model::evaluate`, outputs included) at the paper-thrust initial state (100 km deployed,
//!   tether crossing 5 atmosphere bands; side thrusters latched on so every branch runs);
//! * `rhs_mid/nu3/drag_on`: the same at a mid-retrieval state (5 km deployed, one band);
//! * `retrieval/PRESET`: one full retrieval of each paper preset with its default solver;
//! * `retrieval_exprk43_rtol1e-4/PRESET`: the same with the exponential integrator at
//!   rtol 1e-4, atol 1e-6;
//! * `batch64/paper-thrust`: 64 dispersed paper-thrust cases run one after the other
//!   (initial angles, density scale and satellite mass drawn with a local SplitMix64; the
//!   study runner's own batch bench is in `benches/study.rs`);
//! * `ode/dopri5_oscillator`: the stepper's own cost per step on a trivial 2-state system from
//!   `tether_core::ode::test_problems` (what the integrator adds on top of the RHS).
//!
//! CI smoke run (each bench once, a few seconds):
//! `cargo bench -p tether-core --bench dynamics -- --test`
// criterion_group! generates an undocumented pub fn.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use std::time::Duration;
use tether_core::ode::test_problems::HarmonicOscillator;
use tether_core::ode::{Dopri5, Stepper, StepperOptions};
use tether_core::{run_model, Latches, Model, Outputs, Params, Preset, RunOptions};

fn paper(nu: usize, drag: bool) -> Params {
    let mut p = Params::paper_thrust();
    p.tether.modes = nu;
    if !drag {
        p.environment.density_scale = 0.0;
    }
    p
}

fn bench_rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    g.measurement_time(Duration::from_secs(2));
    g.warm_up_time(Duration::from_millis(500));
    let latches = Latches {
        inplane: true,
        outofplane: true,
        axial: None,
        ..Latches::default()
    };
    for nu in [1usize, 3, 5] {
        for drag in [true, false] {
            let model = Model::new(&paper(nu, drag));
            let y = model.initial_state();
            let mut dy = vec![0.0; model.dim()];
            let mut out = Outputs::default();
            let name = format!("nu{nu}/drag_{}", if drag { "on" } else { "off" });
            g.bench_function(name, |b| {
                b.iter(|| {
                    model.evaluate(
                        black_box(1000.0),
                        black_box(&y),
                        &latches,
                        &mut dy,
                        &mut out,
                        None,
                    );
                    black_box(dy[0])
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("rhs_mid");
    g.measurement_time(Duration::from_secs(2));
    g.warm_up_time(Duration::from_millis(500));
    let mut p = paper(3, true);
    p.initial.length_m = 5000.0;
    let model = Model::new(&p);
    let y = model.initial_state();
    let mut dy = vec![0.0; model.dim()];
    let mut out = Outputs::default();
    g.bench_function("nu3/drag_on", |b| {
        b.iter(|| {
            model.evaluate(
                black_box(25000.0),
                black_box(&y),
                &latches,
                &mut dy,
                &mut out,
                None,
            );
            black_box(dy[0])
        })
    });
    g.finish();
}

fn bench_retrieval(c: &mut Criterion) {
    let mut g = c.benchmark_group("retrieval");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(3));
    for name in ["paper-thrust", "paper-tension-only", "paper-fast"] {
        let p = (Preset::by_name(name).expect("preset").build)();
        let model = Model::new(&p);
        g.bench_function(name, |b| {
            b.iter(|| black_box(run_model(&model, &RunOptions::default()).0.end_time_s))
        });
    }
    g.finish();
    // The exponential method at rtol 1e-4 (atol 1e-6), where it is within 1e-6 in retrieval
    // and slack time (docs/model.md section 7), side by side with the default above.
    let mut g = c.benchmark_group("retrieval_exprk43_rtol1e-4");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(3));
    for name in ["paper-thrust", "paper-tension-only", "paper-fast"] {
        let mut p = (Preset::by_name(name).expect("preset").build)();
        p.solver.method = tether_core::ode::Method::ExpRk43;
        p.solver.rtol = 1e-4;
        p.solver.atol = 1e-6;
        let model = Model::new(&p);
        g.bench_function(name, |b| {
            b.iter(|| black_box(run_model(&model, &RunOptions::default()).0.end_time_s))
        });
    }
    g.finish();
}

/// SplitMix64: a tiny, well-known generator so the bench needs no RNG crate.
struct SplitMix(u64);
impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// 64 dispersed paper-thrust cases (deterministic).
pub fn batch_params(n: usize) -> Vec<Params> {
    let mut rng = SplitMix(5);
    (0..n)
        .map(|_| {
            let mut p = Params::paper_thrust();
            p.initial.alpha_rad = rng.uniform(-0.14, -0.06);
            p.initial.beta_rad = rng.uniform(0.06, 0.14);
            p.environment.density_scale = rng.uniform(0.5, 2.0);
            p.satellite.mass_kg = rng.uniform(450.0, 520.0);
            p
        })
        .collect()
}

fn bench_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch64");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    let cases = batch_params(64);
    g.bench_function("paper-thrust", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for p in &cases {
                let (s, _) = tether_core::simulate(p, &RunOptions::default()).expect("params");
                sum += s.end_time_s;
            }
            black_box(sum)
        })
    });
    g.finish();
}

fn bench_ode(c: &mut Criterion) {
    let mut g = c.benchmark_group("ode");
    g.measurement_time(Duration::from_secs(2));
    g.bench_function("dopri5_oscillator", |b| {
        b.iter_batched(
            || HarmonicOscillator::new(1.0),
            |mut sys| {
                let mut st = Dopri5::new(2, StepperOptions::with_tol(1e-8, 1e-8));
                let y0 = sys.y0();
                st.reset(&mut sys, 0.0, &y0);
                while Stepper::<HarmonicOscillator>::t(&st) < 10.0 {
                    st.step(&mut sys, 10.0).expect("step");
                }
                black_box(Stepper::<HarmonicOscillator>::y(&st)[0])
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench_rhs, bench_retrieval, bench_batch, bench_ode);
criterion_main!(benches);
