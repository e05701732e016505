//! The runs behind the reproduction: one case with its trajectory or summary, the four figure
//! cases, and the headline numbers of a (possibly varied) parameter set.

use anyhow::{anyhow, Context, Result};
use tether_core::{simulate, Outcome, Params, RowKind, RunOptions, Summary, Trajectory};

/// One run with a trajectory.
pub(super) fn run_traj(p: &Params, dt: f64) -> Result<(Summary, Trajectory)> {
    let (s, t) = simulate(
        p,
        &RunOptions {
            sample_interval_s: Some(dt),
            wall_limit_s: None,
            cancel: None,
        },
    )
    .context("a paper case does not validate")?;
    let t = t.ok_or_else(|| anyhow!("no trajectory returned"))?;
    Ok((s, t))
}

/// One run without a trajectory.
pub(super) fn run_summary(p: &Params) -> Result<Summary> {
    let (s, _) =
        simulate(p, &RunOptions::default()).context("a varied paper case does not validate")?;
    Ok(s)
}

/// The four runs of the figures.
pub(super) struct Cases<'a> {
    pub(super) thrust: &'a (Summary, Trajectory),
    pub(super) tension: &'a (Summary, Trajectory),
    pub(super) fast: &'a (Summary, Trajectory),
    pub(super) sk: &'a (Summary, Trajectory),
}

// ---------------------------------------------------------------------------------------------
// Headline numbers

/// The headline numbers of one parameter set (NaN where the run did not produce the event).
#[derive(Debug, Clone)]
pub(super) struct Headline {
    /// Outcomes of the tension-only, thrust and fast runs.
    pub(super) outcomes: [Outcome; 3],
    pub(super) slack_time_h: f64,
    pub(super) slack_length_km: f64,
    pub(super) retrieval_h: f64,
    pub(super) impulse_n_s: f64,
    pub(super) impulse_fast_n_s: f64,
    pub(super) retrieval_fast_h: f64,
    /// Mean reel-in speed from the axial-thruster switch to completion, slow and fast [m/s].
    pub(super) reel_rate_m_per_s: f64,
    pub(super) reel_rate_fast_m_per_s: f64,
    /// Stationkeeping: time-mean α and max |β| over the run [rad].
    pub(super) sk_alpha_rad: f64,
    pub(super) sk_beta_rad: f64,
}

/// Mean reel-in speed of the terminal phase [m/s].
pub(super) fn terminal_rate(s: &Summary, completion_m: f64) -> f64 {
    match (
        s.retrieval_time_s,
        s.first_fire_axial_s,
        s.axial_on_length_m,
    ) {
        (Some(t), Some(t0), Some(l0)) if t > t0 => (l0 - completion_m) / (t - t0),
        _ => f64::NAN,
    }
}

/// Time-mean α and max |β| of the uniformly sampled rows of a stationkeeping run.
pub(super) fn stationkeeping_angles(t: &Trajectory) -> (f64, f64) {
    let (a, b) = (
        t.column("alpha_rad").unwrap_or(&[]),
        t.column("beta_rad").unwrap_or(&[]),
    );
    let (mut sum, mut n, mut bmax) = (0.0, 0usize, 0.0f64);
    for (k, kind) in t.kind.iter().enumerate() {
        if matches!(kind, RowKind::Sample | RowKind::Start) {
            sum += a[k];
            n += 1;
            bmax = bmax.max(b[k].abs());
        }
    }
    (sum / n.max(1) as f64, bmax)
}

/// Runs the three paper cases and stationkeeping with `vary` applied to each preset.
pub(super) fn headline(vary: &(dyn Fn(&mut Params) + Sync)) -> Result<Headline> {
    let mk = |f: fn() -> Params| {
        let mut p = f();
        vary(&mut p);
        p
    };
    let t = run_summary(&mk(Params::paper_tension_only))?;
    let pt = mk(Params::paper_thrust);
    let s = run_summary(&pt)?;
    let pf = mk(Params::paper_fast);
    let f = run_summary(&pf)?;
    let (_, sk) = run_traj(&mk(Params::stationkeeping), 60.0)?;
    let (sk_alpha_rad, sk_beta_rad) = stationkeeping_angles(&sk);
    let h = |x: Option<f64>| x.map_or(f64::NAN, |v| v / 3600.0);
    Ok(Headline {
        outcomes: [t.outcome, s.outcome, f.outcome],
        slack_time_h: h(t.slack_time_s),
        slack_length_km: t.slack_length_m.map_or(f64::NAN, |v| v / 1e3),
        retrieval_h: h(s.retrieval_time_s),
        impulse_n_s: if s.outcome == Outcome::Completed {
            s.total_impulse_n_s
        } else {
            f64::NAN
        },
        impulse_fast_n_s: if f.outcome == Outcome::Completed {
            f.total_impulse_n_s
        } else {
            f64::NAN
        },
        retrieval_fast_h: h(f.retrieval_time_s),
        reel_rate_m_per_s: terminal_rate(&s, pt.events.completion_length_m),
        reel_rate_fast_m_per_s: terminal_rate(&f, pf.events.completion_length_m),
        sk_alpha_rad,
        sk_beta_rad,
    })
}
