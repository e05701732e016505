//! diffsol peer of `tether`: **tether-core's own right-hand side** (`ScaledSystem`, i.e.
//! `Model::evaluate` in the engine's scaled variables) driven by the `diffsol` crate's implicit
//! methods — BDF (variable order 1–5, dense LU through nalgebra) and the SDIRK family (ESDIRK3(4),
//! TR-BDF2) — with diffsol's own root finding for the events. It is *not* an independent
//! implementation of the model: it measures what another solver does with the same equations.
//!
//! Driven the way a user of the crate would: one `OdeBuilder` problem per segment, stepped with
//! `step()` until `RootFound` (completion, slack, wrap-up or one of the three latches, all seven
//! of tether's event functions as diffsol roots), the state at the root taken from diffsol's
//! interpolant, then a new problem from there with the latch on — as tether's driver restarts.
//! The Jacobian is not available analytically, so the Jacobian–vector product diffsol asks for is
//! a forward difference around a cached base evaluation (one extra evaluation per product);
//! every evaluation, for stages, Jacobian columns and root functions alike, is counted.
//!
//! `tether-diffsol-peer --preset paper-thrust [--method bdf|esdirk34|tr_bdf2] [--rtol 1e-6]
//!  [--atol 1e-8] [--reps 3]` prints one JSON line (bad arguments: a message, exit code 2).
use diffsol::{
    NalgebraLU, NalgebraMat, OdeBuilder, OdeEquationsImplicit, OdeSolverMethod, OdeSolverStopReason,
};
use std::cell::RefCell;
use std::process::ExitCode;
use std::time::Instant;
use tether_core::ode::OdeSystem;
use tether_core::simulate::ScaledSystem;
use tether_core::{AxialLatch, Model, Params, Preset};

type M = NalgebraMat<f64>;
type Ls = NalgebraLU<f64>;

/// Number of tether event functions (completion, slack, wrap α, wrap β, three latches).
const N_EVENTS: usize = 7;

/// The engine's system with a one-slot memory of the last evaluation, so that the root
/// functions at a step end and the base point of a Jacobian column reuse it.
struct Rhs<'a> {
    model: &'a Model,
    sys: ScaledSystem<'a>,
    last_t: f64,
    last_y: Vec<f64>,
    last_dy: Vec<f64>,
    scratch: Vec<f64>,
}

impl<'a> Rhs<'a> {
    fn new(model: &'a Model) -> Self {
        let n = model.dim();
        Rhs {
            model,
            sys: ScaledSystem::new(model),
            last_t: f64::NAN,
            last_y: vec![f64::NAN; n],
            last_dy: vec![0.0; n],
            scratch: vec![0.0; n],
        }
    }

    /// dy/dt at (t, y), evaluated unless it is the last point seen (bit for bit).
    fn eval(&mut self, t: f64, y: &[f64]) {
        let same = t.to_bits() == self.last_t.to_bits()
            && y.iter()
                .zip(&self.last_y)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            self.sys.rhs(t, y, &mut self.last_dy);
            self.last_t = t;
            self.last_y.copy_from_slice(y);
        }
    }

    /// Forward-difference J·v around (t, y).
    fn jac_mul(&mut self, t: f64, y: &[f64], v: &[f64], jv: &mut [f64]) {
        let vnorm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if vnorm == 0.0 {
            jv.fill(0.0);
            return;
        }
        self.eval(t, y);
        let base = self.last_dy.clone();
        let ynorm = y.iter().map(|x| x * x).sum::<f64>().sqrt();
        let eps = f64::EPSILON.sqrt() * (1.0 + ynorm) / vnorm;
        let yp: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + eps * b).collect();
        let mut fp = std::mem::take(&mut self.scratch);
        self.sys.rhs(t, &yp, &mut fp);
        for ((o, a), b) in jv.iter_mut().zip(&fp).zip(&base) {
            *o = (a - b) / eps;
        }
        self.scratch = fp;
    }

    /// tether's event functions (simulate/events.rs): each crosses from > 0 to ≤ 0 at its event. The
    /// slack function is switched off after a first slack when the run goes on past it.
    fn events(&mut self, t: f64, y: &[f64], slack_on: bool, g: &mut [f64]) {
        self.eval(t, y);
        let model = self.model;
        let p = &model.params;
        let nu = model.nu;
        let lat = self.sys.latches;
        let tension = model.control_tension(&self.sys.out);
        let (alpha, beta) = (y[nu + 1], y[nu + 2]);
        let off = 1.0;
        g[0] = if p.drum.locked {
            off
        } else {
            y[0] - p.events.completion_length_m
        };
        g[1] = if slack_on { tension } else { off };
        g[2] = p.events.wrapup_limit_rad - alpha.abs();
        g[3] = p.events.wrapup_limit_rad - beta.abs();
        g[4] = if p.thrusters.inplane && !lat.inplane {
            alpha - p.thrusters.inplane_threshold_rad
        } else {
            off
        };
        g[5] = if p.thrusters.outofplane && !lat.outofplane {
            p.thrusters.outofplane_threshold_rad - beta.abs()
        } else {
            off
        };
        g[6] = if p.thrusters.axial && lat.axial.is_none() {
            tension - p.thrusters.axial_tension_threshold_n
        } else {
            off
        };
    }
}

/// Which diffsol method.
#[derive(Clone, Copy)]
enum Method {
    Bdf,
    Esdirk34,
    TrBdf2,
}

impl Method {
    fn parse(s: &str) -> Option<Method> {
        match s {
            "bdf" => Some(Method::Bdf),
            "esdirk34" => Some(Method::Esdirk34),
            "tr_bdf2" => Some(Method::TrBdf2),
            _ => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk34",
            Method::TrBdf2 => "tr_bdf2",
        }
    }
}

/// How one segment (a diffsol solve between restarts) ended.
struct SegEnd {
    t: f64,
    y: Vec<f64>,
    /// Index of the event function that crossed, None at the time limit.
    event: Option<usize>,
    steps: u64,
}

/// Steps a solver to `t_end` or its first root; the state at a root comes from the interpolant.
fn step_to_event<'a, Eqn, S>(mut solver: S, t_end: f64) -> Result<SegEnd, String>
where
    Eqn: OdeEquationsImplicit<T = f64, V = diffsol::NalgebraVec<f64>> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    use diffsol::Vector;
    solver.set_stop_time(t_end).map_err(|e| e.to_string())?;
    loop {
        let reason = solver.step().map_err(|e| e.to_string())?;
        let steps = solver.get_statistics().number_of_steps as u64;
        match reason {
            OdeSolverStopReason::InternalTimestep => {}
            OdeSolverStopReason::RootFound(t, k) => {
                let y = solver.interpolate(t).map_err(|e| e.to_string())?;
                return Ok(SegEnd {
                    t,
                    y: y.clone_as_vec(),
                    event: Some(k),
                    steps,
                });
            }
            OdeSolverStopReason::TstopReached => {
                let st = solver.state();
                return Ok(SegEnd {
                    t: st.t,
                    y: st.y.clone_as_vec(),
                    event: None,
                    steps,
                });
            }
        }
    }
}

/// One segment: a diffsol problem from (t0, y0) with the latches now in `rhs`, stepped to
/// `t_end` or its first root.
fn segment(
    rhs: &RefCell<Rhs<'_>>,
    method: Method,
    (t0, y0): (f64, Vec<f64>),
    t_end: f64,
    slack_on: bool,
    (rtol, atol): (f64, f64),
) -> Result<SegEnd, String> {
    let n = y0.len();
    let max_steps = rhs.borrow().model.params.solver.max_steps as usize;
    let mut pb = OdeBuilder::<M>::new()
        .t0(t0)
        .rtol(rtol)
        .atol(vec![atol; n])
        .rhs_implicit(
            |x: &[f64], _p: &[f64], t: f64, dy: &mut [f64]| {
                let mut r = rhs.borrow_mut();
                r.eval(t, x);
                dy.copy_from_slice(&r.last_dy);
            },
            |x: &[f64], _p: &[f64], t: f64, v: &[f64], jv: &mut [f64]| {
                rhs.borrow_mut().jac_mul(t, x, v, jv)
            },
        )
        .init(
            move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0),
            n,
        )
        .root(
            |x: &[f64], _p: &[f64], t: f64, g: &mut [f64]| {
                rhs.borrow_mut().events(t, x, slack_on, g)
            },
            N_EVENTS,
        )
        .build()
        .map_err(|e| e.to_string())?;
    // diffsol's default budget is 5000 steps per solve; use tether's per-run budget.
    pb.ode_options.max_number_timesteps = max_steps;
    let e = |e: diffsol::DiffsolError| e.to_string();
    match method {
        Method::Bdf => step_to_event(pb.bdf::<Ls>().map_err(e)?, t_end),
        Method::Esdirk34 => step_to_event(pb.esdirk34::<Ls>().map_err(e)?, t_end),
        Method::TrBdf2 => step_to_event(pb.tr_bdf2::<Ls>().map_err(e)?, t_end),
    }
}

/// What the comparison reports.
#[derive(Default)]
struct Report {
    outcome: &'static str,
    retrieval: Option<f64>,
    slack: Option<f64>,
    end: f64,
    impulse: f64,
    steps: u64,
    evals: u64,
    error: Option<String>,
}

/// Latches already met at (t, y) are switched on before the first segment, as tether does.
fn initial_latches(rhs: &RefCell<Rhs<'_>>, t: f64, y: &[f64]) {
    let mut g = [0.0; N_EVENTS];
    loop {
        let mut r = rhs.borrow_mut();
        r.last_t = f64::NAN; // latches change the outputs: no reuse
        r.events(t, y, true, &mut g);
        let before = r.sys.latches;
        let lat = &mut r.sys.latches;
        if g[4] <= 0.0 {
            lat.inplane = true;
        }
        if g[5] <= 0.0 {
            lat.outofplane = true;
        }
        if g[6] <= 0.0 {
            lat.axial = Some(AxialLatch { since_s: t, length_m: y[0] });
        }
        if *lat == before {
            return;
        }
    }
}

/// One retrieval: segments between events, restarting at each latch.
fn run(model: &Model, method: Method, tol: (f64, f64)) -> Report {
    let p = &model.params;
    let nu = model.nu;
    let rhs = RefCell::new(Rhs::new(model));
    let mut y = vec![0.0; model.dim()];
    rhs.borrow().sys.to_internal(&model.initial_state(), &mut y);
    let mut t = 0.0;
    let mut rep = Report {
        outcome: "timeout",
        ..Default::default()
    };
    initial_latches(&rhs, t, &y);
    let t_end = p.events.time_limit_s;
    let mut slack_on = true;
    while t < t_end {
        let seg = match segment(&rhs, method, (t, y.clone()), t_end, slack_on, tol) {
            Ok(s) => s,
            Err(msg) => {
                rep.outcome = "failed";
                rep.error = Some(msg);
                break;
            }
        };
        rep.steps += seg.steps;
        t = seg.t;
        y = seg.y;
        let mut r = rhs.borrow_mut();
        r.last_t = f64::NAN;
        match seg.event {
            None => break,
            Some(0) => {
                rep.outcome = "completed";
                rep.retrieval = Some(t);
                break;
            }
            Some(1) => {
                rep.slack = rep.slack.or(Some(t));
                if p.events.stop_at_slack {
                    rep.outcome = "slack";
                    break;
                }
                slack_on = false;
            }
            Some(2) | Some(3) => {
                rep.outcome = "wrapup";
                break;
            }
            Some(4) => r.sys.latches.inplane = true,
            Some(5) => r.sys.latches.outofplane = true,
            Some(_) => r.sys.latches.axial = Some(AxialLatch { since_s: t, length_m: y[0] }),
        }
    }
    rep.end = t;
    rep.impulse = y[2 * nu + 6] + y[2 * nu + 7] + y[2 * nu + 8];
    rep.evals = rhs.borrow().sys.evals;
    rep
}

/// Command-line options.
struct Args {
    preset: String,
    method: Method,
    rtol: f64,
    atol: f64,
    reps: usize,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        preset: "paper-thrust".into(),
        method: Method::Bdf,
        rtol: 1e-6,
        atol: 1e-8,
        reps: 3,
    };
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let mut it = argv.chunks(2);
    for pair in &mut it {
        let (k, v) = match pair {
            [k, v] => (k.as_str(), v.as_str()),
            [k] => return Err(format!("option {k} needs a value")),
            _ => unreachable!("chunks of two"),
        };
        let num = |what: &str| {
            v.parse::<f64>()
                .map_err(|_| format!("{k}: expected {what}, got {v:?}"))
        };
        match k {
            "--preset" => a.preset = v.to_string(),
            "--method" => {
                a.method = Method::parse(v).ok_or(format!(
                    "--method: expected bdf, esdirk34 or tr_bdf2, got {v:?}"
                ))?
            }
            "--rtol" => a.rtol = num("a positive number")?,
            "--atol" => a.atol = num("a positive number")?,
            "--reps" => {
                a.reps = v
                    .parse()
                    .map_err(|_| format!("--reps: expected a positive integer, got {v:?}"))?
            }
            _ => {
                return Err(format!(
                    "unknown option {k} (expected --preset, --method, --rtol, --atol, --reps)"
                ))
            }
        }
    }
    if !(a.rtol > 0.0 && a.atol > 0.0 && a.reps > 0) {
        return Err("--rtol, --atol and --reps must be positive".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    let a = match parse_args() {
        Ok(a) => a,
        Err(msg) => {
            eprintln!("tether-diffsol-peer: {msg}");
            return ExitCode::from(2);
        }
    };
    let Some(preset) = Preset::by_name(&a.preset) else {
        eprintln!(
            "tether-diffsol-peer: --preset: unknown preset {:?}",
            a.preset
        );
        return ExitCode::from(2);
    };
    let p: Params = (preset.build)();
    if let Err(e) = p.validate() {
        eprintln!("tether-diffsol-peer: preset {}: {e}", a.preset);
        return ExitCode::from(2);
    }
    let mut best = f64::INFINITY;
    let mut rep = Report::default();
    for _ in 0..a.reps {
        let t0 = Instant::now();
        let model = Model::new(&p);
        rep = run(&model, a.method, (a.rtol, a.atol));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!(
        "{}",
        serde_json::json!({
            "impl": format!("diffsol-{}", a.method.name()),
            "preset": a.preset,
            "method": a.method.name(),
            "rtol": a.rtol,
            "atol": a.atol,
            "modes": p.tether.modes,
            "outcome": rep.outcome,
            "retrieval_time_s": rep.retrieval,
            "slack_time_s": rep.slack,
            "end_time_s": rep.end,
            "total_impulse_n_s": rep.impulse,
            "steps": rep.steps,
            "rhs_evals": rep.evals,
            "wall_s": best,
            "error": rep.error,
        })
    );
    ExitCode::SUCCESS
}
