//! Human-readable and JSON renderings of a retrieval summary.

use tether_core::Summary;

fn opt(v: Option<f64>, unit: &str, scale: f64, digits: usize) -> String {
    match v {
        Some(x) => format!("{:.*} {unit}", digits, x / scale),
        None => "-".to_string(),
    }
}

/// The summary as an aligned table.
pub fn summary_table(s: &Summary) -> String {
    let rows: Vec<(&str, String)> = vec![
        ("outcome", s.outcome.as_str().to_string()),
        (
            "end time",
            format!("{:.1} s ({:.3} h)", s.end_time_s, s.end_time_s / 3600.0),
        ),
        ("retrieval time", opt(s.retrieval_time_s, "h", 3600.0, 4)),
        ("slack time", opt(s.slack_time_s, "h", 3600.0, 4)),
        ("length at slack", opt(s.slack_length_m, "km", 1000.0, 3)),
        ("final length", format!("{:.3} m", s.final_length_m)),
        ("total impulse", format!("{:.1} N*s", s.total_impulse_n_s)),
        ("  in-plane", format!("{:.1} N*s", s.impulse_inplane_n_s)),
        (
            "  out-of-plane",
            format!("{:.1} N*s", s.impulse_outofplane_n_s),
        ),
        ("  axial", format!("{:.1} N*s", s.impulse_axial_n_s)),
        (
            "in-plane on at",
            opt(s.first_fire_inplane_s, "h", 3600.0, 4),
        ),
        (
            "out-of-plane on at",
            opt(s.first_fire_outofplane_s, "h", 3600.0, 4),
        ),
        ("axial on at", opt(s.first_fire_axial_s, "h", 3600.0, 4)),
        (
            "length at axial on",
            opt(s.axial_on_length_m, "km", 1000.0, 3),
        ),
        ("min tension", format!("{:.3} N", s.min_tension_n)),
        ("max tension", format!("{:.3} N", s.max_tension_n)),
        ("max |alpha|", format!("{:.4} rad", s.max_abs_alpha_rad)),
        ("max |beta|", format!("{:.4} rad", s.max_abs_beta_rad)),
        ("max length", format!("{:.3} km", s.max_length_m / 1000.0)),
        (
            "min sat. altitude",
            format!("{:.3} km", s.min_satellite_altitude_m / 1000.0),
        ),
        (
            "tether end",
            match s.first_tether_end_s {
                Some(t) => format!(
                    "{} stop(s), first at {:.4} h; {:.3} J lost in the brake",
                    s.tether_end_count,
                    t / 3600.0,
                    s.brake_energy_lost_j
                ),
                None => "-".to_string(),
            },
        ),
        (
            "steps",
            format!("{} accepted, {} rejected", s.steps, s.rejected_steps),
        ),
        ("rhs evaluations", s.rhs_evals.to_string()),
    ];
    let mut out = String::new();
    for (k, v) in rows {
        out.push_str(&format!("{k:<20} {v}\n"));
    }
    if let Some(e) = &s.error {
        out.push_str(&format!("{:<20} {e}\n", "error"));
    }
    out
}
