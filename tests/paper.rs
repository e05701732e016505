//! Reproduction of Banerjee & Kane (AIAA 82-1421), Sec. II, guarded against regressions: the
//! outcomes of the three paper presets (slack with tension control alone, completion without
//! slack in both thrust cases), their headline numbers against the paper within stated
//! tolerances where we match them, against our own reproduced values (results/paper/README.md,
//! written by `tether paper`) within tight regression bands, the paper's qualitative thruster
//! behaviour, and the end-of-stationkeeping angles. Runs in about a second in release mode.
//!
//! Tolerance policy. The default solver is converged to better than 10⁻⁵ relative in every one
//! of these numbers (docs/model.md §7), so the regression bands below are not numerical noise
//! allowances: they are set just under the size of a *branch change* — slack falls on a tension
//! dip that comes once per libration cycle, and a latch threshold just met or just missed moves
//! the impulse by a per cent or more (e.g. raising the altitude from 233 to 235 km moves the
//! out-of-plane latch by 20 min and the impulse by +1.1 %). A change of the model, a preset or
//! the numerics that moves a number by more than its band must regenerate results/paper/
//! (`tether paper`) and update the value here deliberately.

use tether_core::{simulate, Outcome, Params, RowKind, RunOptions, Summary, Trajectory};

/// The paper's numbers (Sec. II) and the tolerances we hold them to.
mod paper {
    /// "The dashed curve crosses the horizontal axis at t = 6.65 h" [s].
    pub const SLACK_TIME_S: f64 = 6.65 * 3600.0;
    /// "The tether becomes slack at a length of 5.2 km" [m].
    pub const SLACK_LENGTH_M: f64 = 5.2e3;
    /// "Completed in approximately 10 h" [s].
    pub const RETRIEVAL_S: f64 = 10.0 * 3600.0;
    /// "The total thrust impulse required ... is 35,300 N-s" [N·s].
    pub const IMPULSE_NS: f64 = 35_300.0;
    /// "The total thrust impulse required for this case is 45,444 N-s" [N·s].
    pub const IMPULSE_FAST_NS: f64 = 45_444.0;
    /// Every number within 5 %, the slack length (given to two figures) within 10 %.
    pub const TOL: f64 = 0.05;
    pub const TOL_SLACK_LENGTH: f64 = 0.10;
}

/// Our reproduced values (results/paper/README.md, `tether paper` with the presets of this
/// commit: 233 km, 4.5 kg/km, ν = 2, Dopri5 rtol 10⁻⁶, terminal reel-speed servo k_v = 0.01 s⁻¹).
mod ours {
    pub const SLACK_TIME_S: f64 = 23_933.75;
    pub const SLACK_LENGTH_M: f64 = 5_484.12;
    pub const RETRIEVAL_S: f64 = 37_908.53;
    pub const IMPULSE_NS: f64 = 36_444.03;
    pub const RETRIEVAL_FAST_S: f64 = 24_730.95;
    pub const IMPULSE_FAST_NS: f64 = 45_943.49;
}

fn run(p: &Params) -> Summary {
    let (s, _) = simulate(p, &RunOptions::default()).expect("preset validates");
    assert_ne!(s.outcome, Outcome::Failed, "{:?}", s.error);
    s
}

fn run_traj(p: &Params, dt: f64) -> (Summary, Trajectory) {
    let (s, t) = simulate(
        p,
        &RunOptions {
            sample_interval_s: Some(dt),
            wall_limit_s: None,
            cancel: None,
        },
    )
    .expect("preset validates");
    (s, t.expect("trajectory requested"))
}

/// |x/reference − 1| ≤ tol, with a message naming the quantity.
fn within(what: &str, x: f64, reference: f64, tol: f64) {
    let r = x / reference - 1.0;
    assert!(
        r.abs() <= tol,
        "{what}: {x} vs {reference} ({:+.3} %, tolerance {} %)",
        100.0 * r,
        100.0 * tol
    );
}

#[test]
fn tension_control_alone_goes_slack_near_the_papers_time_and_length() {
    let s = run(&Params::paper_tension_only());
    assert_eq!(s.outcome, Outcome::Slack);
    let t = s.slack_time_s.unwrap();
    let l = s.slack_length_m.unwrap();
    within("slack time vs paper", t, paper::SLACK_TIME_S, paper::TOL);
    within(
        "slack length vs paper",
        l,
        paper::SLACK_LENGTH_M,
        paper::TOL_SLACK_LENGTH,
    );
    // Regression: 0.2 % in time is 48 s, far under the 50-min spacing of the tension dips on
    // which slack can fall; 1 % in length likewise.
    within("slack time vs ours", t, ours::SLACK_TIME_S, 2e-3);
    within("slack length vs ours", l, ours::SLACK_LENGTH_M, 1e-2);
    // Fig. 3: with tension control alone the out-of-plane angle builds up catastrophically.
    assert!(
        s.max_abs_beta_rad > 0.7,
        "max |beta| {}",
        s.max_abs_beta_rad
    );
}

#[test]
fn slow_thrust_case_completes_without_slack() {
    let p = Params::paper_thrust();
    let s = run(&p);
    assert_eq!(s.outcome, Outcome::Completed);
    assert!(s.slack_time_s.is_none());
    assert!(s.min_tension_n > 0.0, "min tension {}", s.min_tension_n);
    assert!((s.final_length_m - p.events.completion_length_m).abs() < 1e-3);
    let t = s.retrieval_time_s.unwrap();
    // Impulse matches the paper within 5 %; the retrieval time does not (+5.3 %: the
    // length-tracking lag of the torque law, see
    // results/paper/README.md), so it is held only to 10 % of the paper here.
    within(
        "impulse vs paper",
        s.total_impulse_n_s,
        paper::IMPULSE_NS,
        paper::TOL,
    );
    within(
        "retrieval time vs paper (known miss)",
        t,
        paper::RETRIEVAL_S,
        0.10,
    );
    // Regression bands: time 0.2 % (76 s), impulse 0.5 % (a branch change moves it by ≥ 1 %).
    within("retrieval time vs ours", t, ours::RETRIEVAL_S, 2e-3);
    within(
        "impulse vs ours",
        s.total_impulse_n_s,
        ours::IMPULSE_NS,
        5e-3,
    );
    // Fig. 4: the in-plane thruster fires only near the end (after 90 % of the retrieval),
    // and Fig. 3: the out-of-plane thruster keeps |beta| near its 0.35 rad threshold.
    let t_in = s.first_fire_inplane_s.unwrap();
    assert!(t_in > 0.9 * t, "in-plane thruster on at {t_in} s of {t} s");
    assert!(s.first_fire_outofplane_s.unwrap() < 0.5 * t);
    assert!(
        s.max_abs_beta_rad < 0.45,
        "max |beta| {}",
        s.max_abs_beta_rad
    );
    // The axial thruster carries the terminal phase (2 N from the switch to the end).
    let t_ax = s.first_fire_axial_s.unwrap();
    assert!((s.impulse_axial_n_s - 2.0 * (t - t_ax)).abs() < 1.0);
}

#[test]
fn fast_thrust_case_completes_without_slack() {
    let s = run(&Params::paper_fast());
    assert_eq!(s.outcome, Outcome::Completed);
    assert!(s.slack_time_s.is_none());
    assert!(s.min_tension_n > 0.0, "min tension {}", s.min_tension_n);
    within(
        "fast impulse vs paper",
        s.total_impulse_n_s,
        paper::IMPULSE_FAST_NS,
        paper::TOL,
    );
    within(
        "fast impulse vs ours",
        s.total_impulse_n_s,
        ours::IMPULSE_FAST_NS,
        5e-3,
    );
    within(
        "fast retrieval time vs ours",
        s.retrieval_time_s.unwrap(),
        ours::RETRIEVAL_FAST_S,
        2e-3,
    );
    // Fig. 6: both side thrusters are fired nearly simultaneously (ours: 6 min apart, out of
    // a 7 h retrieval; hold to one hour).
    let (a, b) = (
        s.first_fire_inplane_s.unwrap(),
        s.first_fire_outofplane_s.unwrap(),
    );
    assert!((a - b).abs() < 3600.0, "in-plane {a} s, out-of-plane {b} s");
}

#[test]
fn stationkeeping_angles_match_the_paper() {
    // "Normal steady-state values at the end of stationkeeping, namely -0.05 and 0.004 rad":
    // the time mean of alpha (libration about the drag equilibrium) and the amplitude of beta
    // over 12 h, held to the paper's rounding interval (±0.005 and ±0.0005 rad).
    let (s, t) = run_traj(&Params::stationkeeping(), 60.0);
    assert_eq!(s.outcome, Outcome::Timeout);
    let (a, b) = (
        t.column("alpha_rad").unwrap(),
        t.column("beta_rad").unwrap(),
    );
    let (mut sum, mut n, mut bmax) = (0.0, 0, 0.0f64);
    for (k, kind) in t.kind.iter().enumerate() {
        if matches!(kind, RowKind::Sample | RowKind::Start) {
            sum += a[k];
            n += 1;
            bmax = bmax.max(b[k].abs());
        }
    }
    let mean = sum / n as f64;
    assert!((mean + 0.05).abs() <= 0.005, "mean alpha {mean}");
    assert!((bmax - 0.004).abs() <= 0.0005, "beta amplitude {bmax}");
}

#[test]
fn reported_extremes_are_trajectory_extremes_and_the_tether_end_is_never_reached() {
    // The summary's extremes come from the step ends, the events and interior points of each
    // step; a trajectory sampled every 0.25 s (about 25 samples per step) is the reference.
    for p in [Params::paper_thrust(), Params::paper_fast()] {
        let (s, t) = run_traj(&p, 0.25);
        assert_eq!(s.outcome, Outcome::Completed);
        let col = |n: &str| t.column(n).expect("column").to_vec();
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let sampled_min = min(&col("tension_exit_n"));
        within("min tension", s.min_tension_n, sampled_min, 1e-3);
        // The located dip is at least as deep as the deepest 0.25 s sample (step ends and
        // midpoints alone were 1.3e-4 and 3.9e-4 above it: the dip after the axial switch
        // straddles a step end).
        assert!(
            s.min_tension_n <= sampled_min * (1.0 + 1e-6),
            "min tension {} above the sampled {sampled_min}",
            s.min_tension_n
        );
        let tmax = col("tension_exit_n")
            .iter()
            .zip(col("tension_sat_n"))
            .fold(f64::NEG_INFINITY, |m, (a, b)| m.max(a.max(b)));
        within("max tension", s.max_tension_n, tmax, 1e-3);
        within(
            "max |alpha|",
            s.max_abs_alpha_rad,
            max_abs(&col("alpha_rad")),
            1e-3,
        );
        within(
            "max |beta|",
            s.max_abs_beta_rad,
            max_abs(&col("beta_rad")),
            1e-3,
        );
        within(
            "min satellite altitude",
            s.min_satellite_altitude_m,
            min(&col("satellite_altitude_m")),
            1e-6,
        );
        // The nominal cases reel in from t = 0 and never reach the end of the tether.
        assert_eq!(s.tether_end_count, 0);
        assert_eq!(s.max_length_m, p.tether.length_m);
        assert!(col("length_m").iter().all(|l| *l <= p.tether.length_m));
    }
}
