//! Number formatting and small derived quantities for the README tables.

use super::cases::Headline;
use super::unknowns::UNKNOWNS;
use super::values as pv;
use tether_core::Trajectory;

pub(super) fn rel(ours: f64, paper: f64) -> f64 {
    ours / paper - 1.0
}

pub(super) fn fmt_pct(r: f64) -> String {
    if r.is_finite() {
        format!("{:+.2} %", 100.0 * r)
    } else {
        "-".into()
    }
}

pub(super) fn fmt_thousands(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let n = x.round() as i64;
    let s = n.unsigned_abs().to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    if n < 0 {
        format!("-{out}")
    } else {
        out
    }
}

pub(super) fn fmt_f(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else {
        "-".into()
    }
}

pub(super) fn met(r: f64, tol: f64) -> &'static str {
    if r.is_finite() && r.abs() <= tol {
        "yes"
    } else {
        "**no**"
    }
}

/// Time a side force spends at its limit, and the first time it does [s].
pub(super) fn saturation(tr: &Trajectory, col: &str, limit: f64) -> (f64, Option<f64>) {
    let (t, f) = (
        tr.column("t_s").unwrap_or(&[]),
        tr.column(col).unwrap_or(&[]),
    );
    let mut dur = 0.0;
    let mut first = None;
    for k in 1..t.len() {
        if f[k].abs() >= 0.999 * limit && f[k - 1].abs() >= 0.999 * limit {
            dur += t[k] - t[k - 1];
            first.get_or_insert(t[k - 1]);
        }
    }
    (dur, first)
}

pub(super) fn opt_h(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{:.2} h", v / 3600.0))
}

/// The sensitivity table cells of one headline, marking misses of the tolerance.
pub(super) fn sens_cells(h: &Headline) -> String {
    let cell = |x: f64, paper: f64, tol: f64, d: usize| {
        if !x.is_finite() {
            "-".to_string()
        } else if rel(x, paper).abs() <= tol {
            fmt_f(x, d)
        } else {
            format!("{}\\*", fmt_f(x, d))
        }
    };
    let imp = |x: f64, paper: f64| {
        if !x.is_finite() {
            "-".to_string()
        } else if rel(x, paper).abs() <= pv::TOL {
            fmt_thousands(x)
        } else {
            format!("{}\\*", fmt_thousands(x))
        }
    };
    let o = |k: usize| h.outcomes[k].as_str();
    format!(
        "{} | {} | {} | {} | {} | {} | {} | {} | {} / {} / {}",
        cell(h.slack_time_h, pv::SLACK_TIME_H, pv::TOL, 3),
        cell(
            h.slack_length_km,
            pv::SLACK_LENGTH_KM,
            pv::TOL_SLACK_LENGTH,
            2
        ),
        cell(h.retrieval_h, pv::RETRIEVAL_H, pv::TOL, 2),
        imp(h.impulse_n_s, pv::IMPULSE_N_S),
        imp(h.impulse_fast_n_s, pv::IMPULSE_FAST_N_S),
        cell(h.reel_rate_fast_m_per_s, pv::REEL_RATE_M_PER_S, pv::TOL, 2),
        cell(h.sk_alpha_rad, pv::SK_ALPHA_RAD, pv::TOL_SK_ALPHA, 3),
        cell(h.sk_beta_rad, pv::SK_BETA_RAD, pv::TOL_SK_BETA, 4),
        o(0),
        o(1),
        o(2),
    )
}

/// Closest approach to the paper over the nominal set and every sensitivity run.
pub(super) fn closest(
    nominal: &Headline,
    sens: &[(usize, f64, Headline)],
    get: fn(&Headline) -> f64,
    paper: f64,
) -> (f64, String) {
    let mut best = (get(nominal), "the nominal set".to_string());
    for (i, v, h) in sens {
        let x = get(h);
        if x.is_finite() && (!best.0.is_finite() || (x - paper).abs() < (best.0 - paper).abs()) {
            let u = &UNKNOWNS[*i];
            best = (
                x,
                format!("{} = {}{}", u.key, fmt_g(v * u.factor), sp(u.unit)),
            );
        }
    }
    best
}

/// A unit with a leading space, or nothing for a dimensionless value.
pub(super) fn sp(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// At most 4 significant figures, trailing zeros trimmed.
pub(super) fn fmt_g(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let d = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
