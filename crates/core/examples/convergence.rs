//! Convergence in ν and tolerance, and which tension converges (docs/model.md §7). The first
//! table gives, for each paper preset, `dop853`, `dopri5` and `exprk43` (the default) at
//! ν = 1, 2, 3 and rtol 1e-5,
//! 1e-6, 1e-7 (atol = rtol/100, the default ratio), the RHS evaluations of the whole run and
//! the relative errors in the end-event time (retrieval or slack) and the total impulse against
//! ν = 8, `dop853`, rtol 1e-12, atol 1e-14. The second gives paper-thrust's retrieval time and
//! deployed length at the 2 N switch with the modal-strain tension at ν = 1…8, beside the
//! momentum-balance tension. Counts and errors only (no wall times), so the output is the same
//! on every machine and run: the docs embed it as a generated block.
//!
//! `cargo run --release -p tether-core --example convergence`
use tether_core::ode::Method;
use tether_core::params::TensionModel;
use tether_core::{simulate, Params, RunOptions, Summary};

/// A preset's constructor.
type Build = fn() -> Params;

const PRESETS: [(&str, Build); 3] = [
    ("paper-thrust", Params::paper_thrust),
    ("paper-tension-only", Params::paper_tension_only),
    ("paper-fast", Params::paper_fast),
];
const METHODS: [(Method, &str); 3] = [
    (Method::Dop853, "dop853"),
    (Method::Dopri5, "dopri5"),
    (Method::ExpRk43, "exprk43"),
];
const MODES: [usize; 3] = [1, 2, 3];
const RTOLS: [f64; 3] = [1e-5, 1e-6, 1e-7];
const MODAL_MODES: [usize; 6] = [1, 2, 3, 4, 6, 8];

/// Runs `base` with ν modes, `method` and rtol (atol = rtol/100).
fn solve(base: &Params, modes: usize, method: Method, rtol: f64) -> Summary {
    let mut p = base.clone();
    p.tether.modes = modes;
    p.solver.method = method;
    p.solver.rtol = rtol;
    p.solver.atol = rtol / 100.0;
    simulate(&p, &RunOptions::default())
        .expect("the paper presets are valid")
        .0
}

/// Relative errors of the end-event time (retrieval or slack) and of the total impulse against
/// `reference` (absolute where the reference is 0: the tension-only impulse).
fn errors(s: &Summary, reference: &Summary) -> (f64, f64) {
    let event = |s: &Summary| s.retrieval_time_s.or(s.slack_time_s).unwrap_or(f64::NAN);
    let rel = |a: f64, b: f64| (a - b).abs() / if b == 0.0 { 1.0 } else { b.abs() };
    (
        rel(event(s), event(reference)),
        rel(s.total_impulse_n_s, reference.total_impulse_n_s),
    )
}

/// Largest errors (time, impulse) and the range of RHS evaluations over a set of rows.
#[derive(Default)]
struct Worst {
    time: f64,
    impulse: f64,
    evals: (u64, u64),
}

impl Worst {
    fn add(&mut self, time: f64, impulse: f64, evals: u64) {
        self.time = self.time.max(time);
        self.impulse = self.impulse.max(impulse);
        self.evals = match self.evals {
            (0, 0) => (evals, evals),
            (lo, hi) => (lo.min(evals), hi.max(evals)),
        };
    }
}

fn method_name(m: Method) -> &'static str {
    METHODS
        .iter()
        .find(|(k, _)| *k == m)
        .map_or("?", |(_, n)| n)
}

/// The ν/tolerance table, then one line on the default setting and one on ν = 1.
fn convergence_table() {
    println!("| preset | method | nu | rtol | RHS evals | err time | err impulse |");
    println!("|---|---|---|---|---|---|---|");
    let default = Params::default();
    let (mut at_default, mut at_one) = (Worst::default(), Worst::default());
    for (preset, build) in PRESETS {
        let base = build();
        let reference = solve(&base, 8, Method::Dop853, 1e-12);
        for (method, name) in METHODS {
            for nu in MODES {
                for rtol in RTOLS {
                    let s = solve(&base, nu, method, rtol);
                    let (e_t, e_j) = errors(&s, &reference);
                    println!(
                        "| {preset} | {name} | {nu} | {rtol:.0e} | {} | {e_t:.1e} | {e_j:.1e} |",
                        s.rhs_evals
                    );
                    let s_default = method == default.solver.method
                        && nu == default.tether.modes
                        && rtol == default.solver.rtol;
                    if s_default {
                        at_default.add(e_t, e_j, s.rhs_evals);
                    }
                    if nu == 1 && rtol <= 1e-6 {
                        at_one.add(e_t, e_j, s.rhs_evals);
                    }
                }
            }
        }
    }
    println!(
        "\nThe default (ν = {}, {}, rtol {:.0e}) against ν = 8 at rtol 1e-12, largest over the three \
         presets: {:.1e} in the end-event time, {:.1e} in the total impulse, at {}–{} RHS \
         evaluations per retrieval. ν = 1 at rtol ≤ 1e-6: {:.1e} in time, {:.1e} in impulse.",
        default.tether.modes,
        method_name(default.solver.method),
        default.solver.rtol,
        at_default.time,
        at_default.impulse,
        at_default.evals.0,
        at_default.evals.1,
        at_one.time,
        at_one.impulse
    );
}

fn tension_table() {
    let base = Params::paper_thrust();
    let (mut times, mut lengths) = (Vec::new(), Vec::new());
    for nu in MODAL_MODES {
        let mut p = base.clone();
        p.events.tension_model = TensionModel::Modal;
        let s = solve(&p, nu, p.solver.method, p.solver.rtol);
        times.push(format!("{:.0}", s.retrieval_time_s.unwrap_or(f64::NAN)));
        lengths.push(format!("{:.0}", s.axial_on_length_m.unwrap_or(f64::NAN)));
    }
    let m = solve(
        &base,
        base.tether.modes,
        base.solver.method,
        base.solver.rtol,
    );
    let nus: Vec<String> = MODAL_MODES.iter().map(usize::to_string).collect();
    println!(
        "| ν | {} | momentum, ν = {} |",
        nus.join(" | "),
        base.tether.modes
    );
    println!("|---{}|---|", "|---".repeat(MODAL_MODES.len()));
    println!(
        "| retrieval time [s] | {} | {:.1} |",
        times.join(" | "),
        m.retrieval_time_s.unwrap_or(f64::NAN)
    );
    println!(
        "| length at 2 N switch [m] | {} | {:.0} |",
        lengths.join(" | "),
        m.axial_on_length_m.unwrap_or(f64::NAN)
    );
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        None => {
            convergence_table();
            println!();
            tension_table();
        }
        Some("--tension") => tension_table(),
        Some("--modes") => convergence_table(),
        Some(other) => {
            eprintln!("unknown argument {other}: expected nothing, --modes or --tension");
            std::process::exit(2);
        }
    }
}
