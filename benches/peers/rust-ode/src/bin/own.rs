//! Runs tether's own driver (`tether_core::simulate`) on a preset, with optional solver
//! overrides, and prints one JSON line: the summary fields the comparison uses plus the best
//! wall time over `--reps` runs (in-process, so no process start-up is counted).
//!
//! `own --preset paper-thrust [--method dopri5|dop853|ark436] [--rtol X] [--atol X]
//!  [--modes N] [--reps K] [--print-params]`
use std::time::Instant;
use tether_core::{simulate, Params, Preset, RunOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .map(|i| args[i + 1].clone())
    };
    let preset = get("--preset").unwrap_or_else(|| "paper-thrust".into());
    let mut p: Params = (Preset::by_name(&preset).expect("unknown preset").build)();
    if let Some(m) = get("--method") {
        p.solver.method = serde_json::from_str(&format!("\"{m}\"")).expect("method");
    }
    if let Some(v) = get("--rtol") {
        p.solver.rtol = v.parse().unwrap();
    }
    if let Some(v) = get("--atol") {
        p.solver.atol = v.parse().unwrap();
    }
    if let Some(v) = get("--modes") {
        p.tether.modes = v.parse().unwrap();
    }
    if args.iter().any(|a| a == "--print-params") {
        // The resolved parameter tree as JSON (same keys as `tether config` TOML).
        println!("{}", serde_json::to_string_pretty(&p).unwrap());
        return;
    }
    let reps: usize = get("--reps").map_or(5, |v| v.parse().unwrap());
    let mut best = f64::INFINITY;
    let mut summary = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let (s, _) = simulate(&p, &RunOptions::default()).expect("params");
        best = best.min(t0.elapsed().as_secs_f64());
        summary = Some(s);
    }
    let s = summary.unwrap();
    let method = serde_json::to_value(p.solver.method).unwrap();
    println!(
        "{}",
        serde_json::json!({
            "impl": "tether",
            "preset": preset,
            "method": method,
            "rtol": p.solver.rtol,
            "atol": p.solver.atol,
            "modes": p.tether.modes,
            "outcome": s.outcome.as_str(),
            "retrieval_time_s": s.retrieval_time_s,
            "slack_time_s": s.slack_time_s,
            "end_time_s": s.end_time_s,
            "total_impulse_n_s": s.total_impulse_n_s,
            "first_fire_axial_s": s.first_fire_axial_s,
            "first_fire_inplane_s": s.first_fire_inplane_s,
            "first_fire_outofplane_s": s.first_fire_outofplane_s,
            "min_tension_n": s.min_tension_n,
            "max_abs_alpha_rad": s.max_abs_alpha_rad,
            "max_abs_beta_rad": s.max_abs_beta_rad,
            "final_length_m": s.final_length_m,
            "steps": s.steps,
            "rejected_steps": s.rejected_steps,
            "rhs_evals": s.rhs_evals,
            "wall_s": best,
        })
    );
}
