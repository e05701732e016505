//! Rust-crate peer of `tether`: the same right-hand side (`tether_core::Model::evaluate`,
//! through a thin wrapper) integrated by the `differential-equations` crate's DOP853 with its
//! event location (Brent–Dekker on the dense output), driven the way a user of that crate
//! would: one `IVP::ode(..).event(..).solve()` per segment, the segment ending at the first
//! event (completion, slack, wrap-up or one of the three latches), then a restart with the
//! latch on. The crate has one event function per solve, so it is the minimum of tether's
//! seven event functions (each crosses from > 0 to ≤ 0, so the minimum does at the first
//! crossing of any of them).
//!
//! The state is integrated in tether's scaled variables (angle rates / ω) so that the same
//! scalar atol means the same thing (the crate's norm is the max norm, tether's the RMS norm:
//! see `compare.sh` for the tolerance that gives equal accuracy).
//!
//! `tether-rust-peer --preset paper-thrust [--rtol 1e-6] [--atol 1e-8] [--reps 5]`
//! prints one JSON line.
use differential_equations::prelude::*;
use std::cell::{Cell, RefCell};
use std::time::Instant;
use tether_core::{AxialLatch, Latches, Model, Outputs, Params, Preset};

/// The model with fixed latches, as the crate's `ODE` and `Event`.
struct Seg<'a, const D: usize> {
    model: &'a Model,
    latches: Latches,
    scale: [f64; D],
    slack_seen: bool,
    evals: Cell<u64>,
    /// Last evaluation (t, y) -> outputs, so the event function at a step end reuses the
    /// stage there (as the SciPy peer and tether do).
    last: RefCell<Option<(f64, [f64; D], Outputs, [f64; D])>>,
}

impl<const D: usize> Seg<'_, D> {
    fn eval(&self, t: f64, y: &[f64; D]) -> (Outputs, [f64; D]) {
        if let Some((tl, yl, o, d)) = &*self.last.borrow() {
            if *tl == t && yl == y {
                return (*o, *d);
            }
        }
        let mut yp = [0.0; D];
        for i in 0..D {
            yp[i] = y[i] * self.scale[i];
        }
        let mut dy = [0.0; D];
        let mut out = Outputs::default();
        self.model
            .evaluate(t, &yp, &self.latches, &mut dy, &mut out, None);
        for i in 0..D {
            dy[i] /= self.scale[i];
        }
        self.evals.set(self.evals.get() + 1);
        *self.last.borrow_mut() = Some((t, *y, out, dy));
        (out, dy)
    }

    /// tether's seven event functions (simulate/events.rs `event_values`) at internal state y.
    fn events(&self, t: f64, y: &[f64; D]) -> [f64; 7] {
        let (out, _) = self.eval(t, y);
        let p = &self.model.params;
        let nu = self.model.nu;
        let tension = self.model.control_tension(&out);
        let alpha = y[nu + 1];
        let beta = y[nu + 2];
        [
            if p.drum.locked {
                1.0
            } else {
                y[0] - p.events.completion_length_m
            },
            if p.events.stop_at_slack || !self.slack_seen {
                tension
            } else {
                1.0
            },
            p.events.wrapup_limit_rad - alpha.abs(),
            p.events.wrapup_limit_rad - beta.abs(),
            if p.thrusters.inplane && !self.latches.inplane {
                alpha - p.thrusters.inplane_threshold_rad
            } else {
                1.0
            },
            if p.thrusters.outofplane && !self.latches.outofplane {
                p.thrusters.outofplane_threshold_rad - beta.abs()
            } else {
                1.0
            },
            if p.thrusters.axial && self.latches.axial.is_none() {
                tension - p.thrusters.axial_tension_threshold_n
            } else {
                1.0
            },
        ]
    }
}

impl<const D: usize> ODE<f64, [f64; D]> for Seg<'_, D> {
    fn diff(&self, t: f64, y: &[f64; D], dydt: &mut [f64; D]) {
        *dydt = self.eval(t, y).1;
    }
}

impl<const D: usize> Event<f64, [f64; D]> for Seg<'_, D> {
    fn config(&self) -> EventConfig {
        EventConfig::new(CrossingDirection::Negative, Some(1))
    }
    fn event(&self, t: f64, y: &[f64; D]) -> f64 {
        self.events(t, y).iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// What the comparison reports.
struct Result {
    outcome: &'static str,
    retrieval: Option<f64>,
    slack: Option<f64>,
    end: f64,
    impulse: f64,
    steps: u64,
    evals: u64,
}

fn run<const D: usize>(model: &Model, rtol: f64, atol: f64) -> Result {
    let p = &model.params;
    let nu = model.nu;
    assert_eq!(D, model.dim());
    let mut scale = [1.0; D];
    scale[2 * nu + 4] = model.omega;
    scale[2 * nu + 5] = model.omega;
    let y0p = model.initial_state();
    let mut y = [0.0; D];
    for i in 0..D {
        y[i] = y0p[i] / scale[i];
    }
    let mut t = 0.0;
    let mut latches = Latches::default();
    let mut res = Result {
        outcome: "timeout",
        retrieval: None,
        slack: None,
        end: 0.0,
        impulse: 0.0,
        steps: 0,
        evals: 0,
    };
    let t_end = p.events.time_limit_s;
    // Latches met at t = 0 (as tether).
    loop {
        let seg = Seg {
            model,
            latches,
            scale,
            slack_seen: false,
            evals: Cell::new(0),
            last: RefCell::new(None),
        };
        let g = seg.events(t, &y);
        res.evals += seg.evals.get();
        let before = latches;
        if g[4] <= 0.0 {
            latches.inplane = true;
        }
        if g[5] <= 0.0 {
            latches.outofplane = true;
        }
        if g[6] <= 0.0 {
            latches.axial = Some(AxialLatch { since_s: t, length_m: y[0] });
        }
        if latches == before {
            break;
        }
    }
    while t < t_end {
        let seg = Seg {
            model,
            latches,
            scale,
            slack_seen: false,
            evals: Cell::new(0),
            last: RefCell::new(None),
        };
        let method = ExplicitRungeKutta::dop853()
            .rtol(rtol)
            .atol(atol)
            .h_max(p.solver.max_step_s)
            .max_steps(p.solver.max_steps as usize);
        let sol = IVP::ode(&seg, t, t_end, y)
            .event(&seg)
            .method(method)
            .solve();
        res.evals += seg.evals.get();
        let sol = match sol {
            Ok(s) => s,
            Err(_) => {
                res.outcome = "failed";
                break;
            }
        };
        res.steps += sol.steps.accepted as u64;
        t = *sol.t.last().expect("points");
        y = *sol.y.last().expect("points");
        if !matches!(sol.status, Status::Interrupted) {
            break; // reached t_end
        }
        if std::env::var("PEER_DEBUG").is_ok() {
            eprintln!("event at t = {t}: g = {:?}", seg.events(t, &y));
        }
        // Which event: the smallest function value at the located point.
        let g = seg.events(t, &y);
        let k = (0..7)
            .min_by(|&a, &b| g[a].total_cmp(&g[b]))
            .expect("seven events");
        match k {
            0 => {
                res.outcome = "completed";
                res.retrieval = Some(t);
                break;
            }
            1 => {
                res.slack = Some(t);
                res.outcome = "slack";
                break;
            }
            2 | 3 => {
                res.outcome = "wrapup";
                break;
            }
            4 => latches.inplane = true,
            5 => latches.outofplane = true,
            _ => {
                latches.axial = Some(AxialLatch {
                    since_s: t,
                    length_m: y[0] * scale[0],
                })
            }
        }
    }
    res.end = t;
    res.impulse = (y[2 * nu + 6] + y[2 * nu + 7] + y[2 * nu + 8]) * 1.0;
    res
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .map(|i| args[i + 1].clone())
    };
    let preset = get("--preset").unwrap_or_else(|| "paper-thrust".into());
    let mut p: Params = (Preset::by_name(&preset).expect("unknown preset").build)();
    if let Some(v) = get("--modes") {
        p.tether.modes = v.parse().unwrap();
    }
    let rtol: f64 = get("--rtol").map_or(1e-6, |v| v.parse().unwrap());
    let atol: f64 = get("--atol").map_or(1e-8, |v| v.parse().unwrap());
    let reps: usize = get("--reps").map_or(5, |v| v.parse().unwrap());
    p.validate().expect("params");
    let mut best = f64::INFINITY;
    let mut r = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let model = Model::new(&p);
        let res = match model.dim() {
            11 => run::<11>(&model, rtol, atol),
            13 => run::<13>(&model, rtol, atol),
            15 => run::<15>(&model, rtol, atol),
            17 => run::<17>(&model, rtol, atol),
            19 => run::<19>(&model, rtol, atol),
            d => panic!("peer built for nu = 1..5, got dimension {d}"),
        };
        best = best.min(t0.elapsed().as_secs_f64());
        r = Some(res);
    }
    let r = r.unwrap();
    println!(
        "{}",
        serde_json::json!({
            "impl": "rust-diffeq-dop853",
            "preset": preset,
            "method": "dop853",
            "rtol": rtol,
            "atol": atol,
            "modes": p.tether.modes,
            "outcome": r.outcome,
            "retrieval_time_s": r.retrieval,
            "slack_time_s": r.slack,
            "end_time_s": r.end,
            "total_impulse_n_s": r.impulse,
            "steps": r.steps,
            "rhs_evals": r.evals,
            "wall_s": best,
        })
    );
}
