//! `tether paper`: reproduces Banerjee & Kane, *Tethered Satellite Retrieval with Thruster
//! Augmented Control* (AIAA 82-1421) from the model. It runs the paper's three cases (presets
//! `paper-thrust`, `paper-tension-only`, `paper-fast`) and the stationkeeping check, draws PNG
//! figures analogous to the paper's Figs. 1–9 (thrust-augmented solid, tension-only dashed),
//! and writes `README.md` with the paper's headline numbers beside ours (relative errors and the
//! issue's tolerances), the parameter set with its plausible ranges, and a one-at-a-time
//! sensitivity table (each unknown parameter at both ends of its range). Everything is
//! deterministic: the same binary writes the same bytes; there are no timestamps. `--check`
//! regenerates into a temporary folder and compares with the committed files.
//!
//! Fonts: plotters draws text with `ab_glyph` from a DejaVu Sans subset embedded in the binary
//! (`assets/DejaVuSans-subset.ttf`, Bitstream Vera licence in `assets/DejaVuSans-LICENSE.txt`),
//! so no system font or fontconfig is needed.

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use plotters::style::FontStyle;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tether_core::{simulate, Outcome, Params, RowKind, RunOptions, Summary, Trajectory};

/// The embedded font (DejaVu Sans, subset to Latin-1, Greek and a few symbols).
pub(crate) static FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");
/// Font family name registered with plotters.
pub(crate) const FAMILY: &str = "sans-serif";

/// `tether paper` arguments.
#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Folder for the figures and README.md.
    #[arg(long, value_name = "DIR", default_value = "results/paper")]
    pub out: PathBuf,
    /// Regenerate into a temporary folder and compare with the files in --out instead of
    /// writing; fails listing every file that differs.
    #[arg(long)]
    pub check: bool,
}

/// The paper's numbers (Sec. II) and the tolerances on them.
mod paper_values {
    /// Slack time with tension control alone [h].
    pub const SLACK_TIME_H: f64 = 6.65;
    /// Deployed length at slack [km] (two figures: tolerance 10 %).
    pub const SLACK_LENGTH_KM: f64 = 5.2;
    /// Retrieval 100 km → 9 m with thrust, ε = 1.27 [h] ("approximately 10 h").
    pub const RETRIEVAL_H: f64 = 10.0;
    /// Total thrust impulse, ε = 1.27 [N·s].
    pub const IMPULSE_NS: f64 = 35_300.0;
    /// Total thrust impulse, ε = 2.00 [N·s].
    pub const IMPULSE_FAST_NS: f64 = 45_444.0;
    /// Terminal reel-in rate once the axial thruster is on [m/s].
    pub const REEL_RATE_MPS: f64 = 1.0;
    /// End-of-stationkeeping in-plane angle [rad].
    pub const SK_ALPHA_RAD: f64 = -0.05;
    /// End-of-stationkeeping out-of-plane angle [rad].
    pub const SK_BETA_RAD: f64 = 0.004;
    /// The stationkeeping angles are quoted to one figure ("about -0.05 and 0.004 rad"): the
    /// tolerance is their rounding interval, half a unit of the last digit, as a fraction.
    pub const TOL_SK_ALPHA: f64 = 0.005 / 0.05;
    /// As [`TOL_SK_ALPHA`] for β.
    pub const TOL_SK_BETA: f64 = 0.0005 / 0.004;
    /// Tolerance on every number but the slack length.
    pub const TOL: f64 = 0.05;
    /// Tolerance on the slack length.
    pub const TOL_SLACK_LENGTH: f64 = 0.10;
}
use paper_values as pv;

/// Trajectory sample interval of the figure runs [s].
const SAMPLE_S: f64 = 30.0;

/// Runs `tether paper`.
pub fn run(args: PaperArgs) -> Result<()> {
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the embedded font cannot be parsed"))?;
    if args.check {
        let tmp = std::env::temp_dir().join(format!("tether-paper-check-{}", std::process::id()));
        let result = generate(&tmp).and_then(|files| compare(&tmp, &args.out, &files));
        let _ = std::fs::remove_dir_all(&tmp);
        let n = result?;
        crate::outln!(
            "{}: all {n} files match a fresh regeneration",
            args.out.display()
        );
        Ok(())
    } else {
        let files = generate(&args.out)?;
        for f in &files {
            crate::outln!("wrote {}", args.out.join(f).display());
        }
        Ok(())
    }
}

/// Compares every generated file in `fresh` with the one in `committed`.
fn compare(fresh: &Path, committed: &Path, files: &[String]) -> Result<usize> {
    let mut bad = Vec::new();
    for f in files {
        let a = std::fs::read(fresh.join(f)).with_context(|| format!("reading fresh {f}"))?;
        match std::fs::read(committed.join(f)) {
            Ok(b) if a == b => {}
            Ok(_) => bad.push(format!("{f} differs")),
            Err(e) => bad.push(format!("{f}: {e}")),
        }
    }
    if !bad.is_empty() {
        bail!(
            "{} does not match a fresh `tether paper` ({}); regenerate with `tether paper --out {}`",
            committed.display(),
            bad.join(", "),
            committed.display()
        );
    }
    Ok(files.len())
}

/// Runs everything and writes the figures and README.md into `out`; returns the file names.
fn generate(out: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let runs: Vec<(Summary, Trajectory)> = [
        Params::paper_thrust,
        Params::paper_tension_only,
        Params::paper_fast,
        Params::stationkeeping,
    ]
    .par_iter()
    .map(|build| run_traj(&build(), SAMPLE_S))
    .collect::<Result<_>>()?;
    let cases = Cases {
        thrust: &runs[0],
        tension: &runs[1],
        fast: &runs[2],
        sk: &runs[3],
    };
    let mut files = figures(out, &cases)?;

    let nominal = headline(&|_| {})?;
    let sens: Vec<(usize, f64, Headline)> = UNKNOWNS
        .iter()
        .enumerate()
        .flat_map(|(i, u)| [(i, u.lo), (i, u.hi)])
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(i, v)| {
            let u = &UNKNOWNS[i];
            headline(&|p: &mut Params| (u.set)(p, v)).map(|h| (i, v, h))
        })
        .collect::<Result<_>>()?;
    let choices: Vec<Headline> = CHOICES
        .par_iter()
        .map(|c| headline(&c.apply))
        .collect::<Result<_>>()?;
    let readme = readme(&cases, &nominal, &sens, &choices);
    std::fs::write(out.join("README.md"), readme)
        .with_context(|| format!("writing {}", out.join("README.md").display()))?;
    files.push("README.md".into());
    Ok(files)
}

/// One run with a trajectory.
fn run_traj(p: &Params, dt: f64) -> Result<(Summary, Trajectory)> {
    let (s, t) = simulate(
        p,
        &RunOptions {
            sample_interval_s: Some(dt),
            wall_limit_s: None,
        },
    )
    .context("a paper case does not validate")?;
    let t = t.ok_or_else(|| anyhow!("no trajectory returned"))?;
    Ok((s, t))
}

/// One run without a trajectory.
fn run_summary(p: &Params) -> Result<Summary> {
    let (s, _) =
        simulate(p, &RunOptions::default()).context("a varied paper case does not validate")?;
    Ok(s)
}

/// The four runs of the figures.
struct Cases<'a> {
    thrust: &'a (Summary, Trajectory),
    tension: &'a (Summary, Trajectory),
    fast: &'a (Summary, Trajectory),
    sk: &'a (Summary, Trajectory),
}

// ---------------------------------------------------------------------------------------------
// Headline numbers

/// The headline numbers of one parameter set (NaN where the run did not produce the event).
#[derive(Debug, Clone)]
struct Headline {
    /// Outcomes of the tension-only, thrust and fast runs.
    outcomes: [Outcome; 3],
    slack_time_h: f64,
    slack_length_km: f64,
    retrieval_h: f64,
    impulse_n_s: f64,
    impulse_fast_n_s: f64,
    retrieval_fast_h: f64,
    /// Mean reel-in speed from the axial-thruster switch to completion, slow and fast [m/s].
    reel_rate_m_per_s: f64,
    reel_rate_fast_m_per_s: f64,
    /// Stationkeeping: time-mean α and max |β| over the run [rad].
    sk_alpha_rad: f64,
    sk_beta_rad: f64,
}

/// Mean reel-in speed of the terminal phase [m/s].
fn terminal_rate(s: &Summary, completion_m: f64) -> f64 {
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
fn stationkeeping_angles(t: &Trajectory) -> (f64, f64) {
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
fn headline(vary: &(dyn Fn(&mut Params) + Sync)) -> Result<Headline> {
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

// ---------------------------------------------------------------------------------------------
// Unknown parameters and their plausible ranges

/// A parameter the paper leaves out, with its plausible range.
struct Unknown {
    /// What it is.
    name: &'static str,
    /// Dotted key(s) it sets.
    key: &'static str,
    /// Display unit.
    unit: &'static str,
    /// SI value × factor = displayed value.
    factor: f64,
    /// Ends of the plausible range (SI).
    lo: f64,
    hi: f64,
    /// Current value (SI) from a parameter set.
    get: fn(&Params) -> f64,
    /// Sets the value (SI).
    set: fn(&mut Params, f64),
    /// Where the range comes from.
    source: &'static str,
}

fn tether_area(p: &Params) -> f64 {
    std::f64::consts::PI * p.tether.diameter_m.powi(2) / 4.0
}

/// The unknowns of `docs/model.md` §6, in that order.
const UNKNOWNS: &[Unknown] = &[
    Unknown {
        name: "Shuttle (drum) altitude",
        key: "orbit.altitude_m",
        unit: "km",
        factor: 1e-3,
        lo: 220e3,
        hi: 300e3,
        get: |p| p.orbit.altitude_m,
        set: |p, v| p.orbit.altitude_m = v,
        source: "TSS-1 was planned at 296 km and TSS-1R flew at 291x299 km; a 100-km downward \
                 deployment to a satellite at about 130 km (the TSS-2 plan) puts the Shuttle \
                 near 230 km; below 220 km the satellite dips under 120 km",
    },
    Unknown {
        name: "atmosphere density scale",
        key: "environment.density_scale",
        unit: "",
        factor: 1.0,
        lo: 0.5,
        hi: 2.0,
        get: |p| p.environment.density_scale,
        set: |p, v| p.environment.density_scale = v,
        source: "solar-cycle spread of thermospheric density at 130-230 km about a mean \
                 exponential model; the paper's SAO Skyhook model is not available",
    },
    Unknown {
        name: "tether linear density",
        key: "tether.linear_density_kg_per_m",
        unit: "kg/km",
        factor: 1e3,
        lo: 3.0e-3,
        hi: 8.2e-3,
        get: |p| p.tether.linear_density_kg_per_m,
        set: |p, v| p.tether.linear_density_kg_per_m = v,
        source: "2 mm Kevlar (1440 kg/m3): 4.5 kg/km solid, about 3 kg/km braided; the TSS-1 \
                 conducting tether (2.54 mm, copper core) about 8.2 kg/km",
    },
    Unknown {
        name: "tether diameter (drag only, EA held)",
        key: "tether.diameter_m",
        unit: "mm",
        factor: 1e3,
        lo: 1.5e-3,
        hi: 2.54e-3,
        get: |p| p.tether.diameter_m,
        set: |p, v| {
            let ea = p.tether.elastic_modulus_pa * tether_area(p);
            p.tether.diameter_m = v;
            p.tether.elastic_modulus_pa = ea / tether_area(p);
        },
        source: "a thinner strength-member-only Kevlar line (assumed lower end) to the flown \
                 TSS tether (2.4-2.54 mm)",
    },
    Unknown {
        name: "tether axial stiffness EA",
        key: "tether.elastic_modulus_pa",
        unit: "kN",
        factor: 1e-3,
        lo: 0.75e5,
        hi: 2.3e5,
        get: |p| p.tether.elastic_modulus_pa * tether_area(p),
        set: |p, v| p.tether.elastic_modulus_pa = v / tether_area(p),
        source: "Kevlar 29/49 fibre modulus 83/135 GPa times fill and braid efficiency: \
                 24-72 GPa on the 2 mm section",
    },
    Unknown {
        name: "tether damping F/E",
        key: "tether.damping_pa_s",
        unit: "s",
        factor: 1.0,
        lo: 0.2,
        hi: 5.0,
        get: |p| p.tether.damping_pa_s / p.tether.elastic_modulus_pa,
        set: |p, v| p.tether.damping_pa_s = v * p.tether.elastic_modulus_pa,
        source: "assumed: damping ratio of the first longitudinal mode 0.5-12 % \
                 (omega_1 = 0.05 rad/s)",
    },
    Unknown {
        name: "tether drag coefficient",
        key: "tether.drag_coefficient",
        unit: "",
        factor: 1.0,
        lo: 2.0,
        hi: 2.6,
        get: |p| p.tether.drag_coefficient,
        set: |p, v| p.tether.drag_coefficient = v,
        source: "free-molecular cylinder normal to the flow, diffuse reflection (Cook 1965)",
    },
    Unknown {
        name: "satellite drag coefficient",
        key: "satellite.drag_coefficient",
        unit: "",
        factor: 1.0,
        lo: 2.0,
        hi: 2.6,
        get: |p| p.satellite.drag_coefficient,
        set: |p, v| p.satellite.drag_coefficient = v,
        source: "free-molecular sphere, diffuse reflection (Cook 1965)",
    },
    Unknown {
        name: "satellite drag area",
        key: "satellite.drag_area_m2",
        unit: "m2",
        factor: 1.0,
        lo: 1.767,
        hi: 2.270,
        get: |p| p.satellite.drag_area_m2,
        set: |p, v| p.satellite.drag_area_m2 = v,
        source: "the TSS satellite is a 1.6 m sphere; +-0.1 m assumed",
    },
    Unknown {
        name: "drum inertia J/r^2",
        key: "drum.inertia_kg_m2",
        unit: "kg",
        factor: 1.0,
        lo: 0.0,
        hi: 200.0,
        get: |p| p.drum.inertia_kg_m2 / p.drum.radius_m.powi(2),
        set: |p, v| p.drum.inertia_kg_m2 = v * p.drum.radius_m.powi(2),
        source: "estimate: an empty reel of 0.3 m radius, 0-18 kg m2 (the wound tether's \
                 inertia is already in rho*L)",
    },
];

/// A modelling choice shown for context (not a physical unknown).
struct Choice {
    /// What changes.
    name: &'static str,
    /// Applies it.
    apply: fn(&mut Params),
}

const CHOICES: &[Choice] = &[
    Choice {
        name: "slack and 2 N switch read at the satellite",
        apply: |p| p.events.tension_station = tether_core::params::TensionStation::Satellite,
    },
    Choice {
        name: "slack and 2 N switch from the modal strain",
        apply: |p| p.events.tension_model = tether_core::params::TensionModel::Modal,
    },
    Choice {
        name: "inverse-square gravity",
        apply: |p| p.environment.gravity = tether_core::params::GravityModel::InverseSquare,
    },
    Choice {
        name: "modes start at zero (unstretched)",
        apply: |p| p.initial.modes = tether_core::params::InitialModes::Zero,
    },
    Choice {
        name: "nu = 4 longitudinal modes",
        apply: |p| p.tether.modes = 4,
    },
];

// ---------------------------------------------------------------------------------------------
// README

fn rel(ours: f64, paper: f64) -> f64 {
    ours / paper - 1.0
}

fn fmt_pct(r: f64) -> String {
    if r.is_finite() {
        format!("{:+.2} %", 100.0 * r)
    } else {
        "-".into()
    }
}

fn fmt_thousands(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let n = x.round() as i64;
    let s = n.unsigned_abs().to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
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

fn fmt_f(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else {
        "-".into()
    }
}

fn met(r: f64, tol: f64) -> &'static str {
    if r.is_finite() && r.abs() <= tol {
        "yes"
    } else {
        "**no**"
    }
}

/// Time a side force spends at its limit, and the first time it does [s].
fn saturation(tr: &Trajectory, col: &str, limit: f64) -> (f64, Option<f64>) {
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

fn opt_h(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{:.2} h", v / 3600.0))
}

/// The sensitivity table cells of one headline, marking misses of the tolerance.
fn sens_cells(h: &Headline) -> String {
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
        imp(h.impulse_n_s, pv::IMPULSE_NS),
        imp(h.impulse_fast_n_s, pv::IMPULSE_FAST_NS),
        cell(h.reel_rate_fast_m_per_s, pv::REEL_RATE_MPS, pv::TOL, 2),
        cell(h.sk_alpha_rad, pv::SK_ALPHA_RAD, pv::TOL_SK_ALPHA, 3),
        cell(h.sk_beta_rad, pv::SK_BETA_RAD, pv::TOL_SK_BETA, 4),
        o(0),
        o(1),
        o(2),
    )
}

/// Closest approach to the paper over the nominal set and every sensitivity run.
fn closest(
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
fn sp(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// At most 4 significant figures, trailing zeros trimmed.
fn fmt_g(x: f64) -> String {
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

fn readme(
    c: &Cases,
    nominal: &Headline,
    sens: &[(usize, f64, Headline)],
    choices: &[Headline],
) -> String {
    let mut r = String::new();
    let (th, tt, tf, tk) = (&c.thrust.0, &c.tension.0, &c.fast.0, &c.sk.0);
    let pt = Params::paper_thrust();
    let w = &mut r;
    let _ = writeln!(
        w,
        "# Reproduction of Banerjee & Kane (AIAA 82-1421)\n\n\
         Generated by `tether paper` (this folder: the figures and this file; `tether paper \
         --check` verifies that they match a fresh run). The model is described in \
         `docs/model.md`; the parameter set, with the sources of each value and range, in its \
         §6 \"Parameter set\". The paper's numbers are from its Sec. II. Tolerances are the \
         issue's: 5 % on every number, 10 % on the slack length (given to two figures); the \
         stationkeeping angles, quoted \"about -0.05 and 0.004 rad\", are held to their rounding \
         interval (±0.005 and ±0.0005 rad).\n"
    );

    // Headline table.
    let _ = writeln!(w, "## Headline numbers\n");
    let _ = writeln!(
        w,
        "| case | quantity | paper | ours | rel. error | within tolerance |\n|---|---|---|---|---|---|"
    );
    let row =
        |w: &mut String, case: &str, q: &str, paper: String, ours: String, r: f64, tol: f64| {
            let _ = writeln!(
                w,
                "| {case} | {q} | {paper} | {ours} | {} | {} |",
                fmt_pct(r),
                met(r, tol)
            );
        };
    let ts = tt.slack_time_s.map_or(f64::NAN, |v| v / 3600.0);
    let ls = tt.slack_length_m.map_or(f64::NAN, |v| v / 1e3);
    row(
        w,
        "tension control alone, eps = 1.27",
        "tether goes slack at",
        format!("{} h", pv::SLACK_TIME_H),
        format!("{} h ({})", fmt_f(ts, 3), tt.outcome.as_str()),
        rel(ts, pv::SLACK_TIME_H),
        pv::TOL,
    );
    row(
        w,
        "same",
        "deployed length at slack",
        format!("{} km", pv::SLACK_LENGTH_KM),
        format!("{} km", fmt_f(ls, 2)),
        rel(ls, pv::SLACK_LENGTH_KM),
        pv::TOL_SLACK_LENGTH,
    );
    let tr = th.retrieval_time_s.map_or(f64::NAN, |v| v / 3600.0);
    row(
        w,
        "tension + thrust, eps = 1.27",
        "retrieval 100 km to 9 m",
        format!("about {} h", pv::RETRIEVAL_H),
        format!("{} h ({})", fmt_f(tr, 2), th.outcome.as_str()),
        rel(tr, pv::RETRIEVAL_H),
        pv::TOL,
    );
    let _ = writeln!(
        w,
        "| same | never slack | min tension > 0 | min exit tension {} N, {} | - | {} |",
        fmt_f(th.min_tension_n, 2),
        th.outcome.as_str(),
        if th.outcome == Outcome::Completed && th.min_tension_n > 0.0 {
            "yes"
        } else {
            "**no**"
        }
    );
    row(
        w,
        "same",
        "total thrust impulse (incl. axial)",
        format!("{} N s", fmt_thousands(pv::IMPULSE_NS)),
        format!(
            "{} N s (in-plane {}, out-of-plane {}, axial {})",
            fmt_thousands(th.total_impulse_n_s),
            fmt_thousands(th.impulse_inplane_n_s),
            fmt_thousands(th.impulse_outofplane_n_s),
            fmt_thousands(th.impulse_axial_n_s)
        ),
        rel(th.total_impulse_n_s, pv::IMPULSE_NS),
        pv::TOL,
    );
    let lim = pt.thrusters.side_limit_n;
    let (d2, f2) = saturation(&c.thrust.1, "thrust_outofplane_n", lim);
    let (d1, f1) = saturation(&c.thrust.1, "thrust_inplane_n", lim);
    let _ = writeln!(
        w,
        "| same | side thrust limit {lim} N, saturates early | saturates early | out-of-plane on at \
         {}, at the limit for {:.0} min from {}; in-plane at the limit for {:.0} min from {} | - | {} |",
        opt_h(th.first_fire_outofplane_s),
        d2 / 60.0,
        opt_h(f2),
        d1 / 60.0,
        opt_h(f1),
        if d2 > 0.0 { "yes" } else { "**no**" }
    );
    row(
        w,
        "tension + thrust, eps = 2.00",
        "total thrust impulse",
        format!("{} N s", fmt_thousands(pv::IMPULSE_FAST_NS)),
        format!(
            "{} N s (in-plane {}, out-of-plane {}, axial {})",
            fmt_thousands(tf.total_impulse_n_s),
            fmt_thousands(tf.impulse_inplane_n_s),
            fmt_thousands(tf.impulse_outofplane_n_s),
            fmt_thousands(tf.impulse_axial_n_s)
        ),
        rel(tf.total_impulse_n_s, pv::IMPULSE_FAST_NS),
        pv::TOL,
    );
    // Largest reel-in speed after the axial switch.
    let rate_max = |tr: &Trajectory, t0: Option<f64>| {
        let t0 = t0.unwrap_or(f64::INFINITY);
        let t = tr.column("t_s").unwrap_or(&[]);
        tr.column("length_rate_m_per_s")
            .unwrap_or(&[])
            .iter()
            .zip(t)
            .filter(|(_, &tt)| tt >= t0)
            .fold(0.0f64, |m, (v, _)| m.max(-v))
    };
    row(
        w,
        "same",
        "terminal reel-in rate once the axial thruster is on",
        format!("{} m/s", pv::REEL_RATE_MPS),
        format!(
            "mean {} m/s from the switch at {} ({} m) to 9 m; largest {} m/s",
            fmt_f(nominal.reel_rate_fast_m_per_s, 2),
            opt_h(tf.first_fire_axial_s),
            fmt_f(tf.axial_on_length_m.unwrap_or(f64::NAN), 0),
            fmt_f(rate_max(&c.fast.1, tf.first_fire_axial_s), 2)
        ),
        rel(nominal.reel_rate_fast_m_per_s, pv::REEL_RATE_MPS),
        pv::TOL,
    );
    let gap = match (tf.first_fire_inplane_s, tf.first_fire_outofplane_s) {
        (Some(a), Some(b)) => (a - b).abs() / 60.0,
        _ => f64::NAN,
    };
    let _ = writeln!(
        w,
        "| same | in-plane thruster first fires when alpha first < -0.35 rad, nearly together with \
         the out-of-plane one | nearly simultaneous | in-plane on at {}, out-of-plane at {} \
         ({:.0} min apart, of a {} h retrieval) | - | {} |",
        opt_h(tf.first_fire_inplane_s),
        opt_h(tf.first_fire_outofplane_s),
        gap,
        fmt_f(nominal.retrieval_fast_h, 2),
        if gap.is_finite() && gap < 60.0 {
            "yes"
        } else {
            "**no**"
        }
    );
    let near_end = match (th.first_fire_inplane_s, th.retrieval_time_s) {
        (Some(a), Some(b)) => a / b,
        _ => f64::NAN,
    };
    let _ = writeln!(
        w,
        "| tension + thrust, eps = 1.27 | in-plane thruster fires only near the end | near the end \
         | on at {} of {} ({:.0} % of the retrieval) | - | {} |",
        opt_h(th.first_fire_inplane_s),
        opt_h(th.retrieval_time_s),
        100.0 * near_end,
        if near_end > 0.9 { "yes" } else { "**no**" }
    );
    let (ska, skb) = stationkeeping_angles(&c.sk.1);
    row(
        w,
        "stationkeeping at 100 km (drum locked)",
        "in-plane angle",
        format!("{} rad", pv::SK_ALPHA_RAD),
        format!(
            "{} rad (time mean over {:.0} h)",
            fmt_f(ska, 4),
            tk.end_time_s / 3600.0
        ),
        rel(ska, pv::SK_ALPHA_RAD),
        pv::TOL_SK_ALPHA,
    );
    row(
        w,
        "same",
        "out-of-plane angle",
        format!("{} rad", pv::SK_BETA_RAD),
        format!("{} rad (amplitude)", fmt_f(skb, 4)),
        rel(skb, pv::SK_BETA_RAD),
        pv::TOL_SK_BETA,
    );
    let _ = writeln!(
        w,
        "\nTotal impulse is the sum of the three thrusters' ∫|F| dt. Tension is the momentum-balance \
         tension at the drum exit (the one slack and the 2 N switch use; docs/model.md §5). The \
         stationkeeping run starts at alpha = beta = 0 and librates about the drag equilibrium, so \
         the time mean of alpha is the equilibrium angle and the largest |beta| the amplitude of \
         the out-of-plane response to the rotating atmosphere.\n"
    );

    // What is not matched.
    let _ = writeln!(w, "## What is matched and what is not\n");
    let misses: Vec<(&str, f64, f64, f64, fn(&Headline) -> f64, &str)> = vec![
        (
            "slack time [h]",
            nominal.slack_time_h,
            pv::SLACK_TIME_H,
            pv::TOL,
            |h| h.slack_time_h,
            "h",
        ),
        (
            "slack length [km]",
            nominal.slack_length_km,
            pv::SLACK_LENGTH_KM,
            pv::TOL_SLACK_LENGTH,
            |h| h.slack_length_km,
            "km",
        ),
        (
            "retrieval time [h]",
            nominal.retrieval_h,
            pv::RETRIEVAL_H,
            pv::TOL,
            |h| h.retrieval_h,
            "h",
        ),
        (
            "total impulse, eps = 1.27 [N s]",
            nominal.impulse_n_s,
            pv::IMPULSE_NS,
            pv::TOL,
            |h| h.impulse_n_s,
            "N s",
        ),
        (
            "total impulse, eps = 2.00 [N s]",
            nominal.impulse_fast_n_s,
            pv::IMPULSE_FAST_NS,
            pv::TOL,
            |h| h.impulse_fast_n_s,
            "N s",
        ),
        (
            "terminal reel-in rate, eps = 2.00 [m/s]",
            nominal.reel_rate_fast_m_per_s,
            pv::REEL_RATE_MPS,
            pv::TOL,
            |h| h.reel_rate_fast_m_per_s,
            "m/s",
        ),
    ];
    for (name, ours, paper, tol, get, unit) in misses {
        let r0 = rel(ours, paper);
        if r0.abs() <= tol {
            let _ = writeln!(w, "- {name}: matched ({}).", fmt_pct(r0));
        } else {
            let (best, at) = closest(nominal, sens, get, paper);
            let _ = writeln!(
                w,
                "- {name}: **not matched** ({}). Closest over every end of every plausible range: \
                 {} {unit} ({}) at {at}.",
                fmt_pct(r0),
                fmt_g(best),
                fmt_pct(rel(best, paper))
            );
        }
    }
    let _ = writeln!(
        w,
        "\nThe retrieval time and the terminal reel-in rate are set by the control laws, not by \
         the unknowns: with eps = 1.27e-4 1/s the commanded length reaches the 2 N switch length \
         (about 1.08 km for a 450 kg satellite) at {:.2} h, the length follows the command of \
         Eq. (28) about {:.0} s late (the law's closed loop is critically damped at 2 omega), \
         and the terminal phase, a reel-speed servo to 1 m/s with a 100 s time constant \
         (`control.final_rate_gain_per_s`), takes a few minutes to reach full speed, so the mean \
         speed of the terminal phase is {} m/s and it lasts {:.0} s. No parameter inside its \
         range moves the retrieval time by more than {:.2} h (see the sensitivity table). The \
         paper's 5.2 km at slack also suggests a tighter length tracking than ours (5.2 km is the \
         commanded length {:.0} s before 6.65 h; ours lags {:.0} s). See docs/model.md §4 for \
         the terminal-phase choice.\n",
        (pt.initial.length_m / th.axial_on_length_m.unwrap_or(f64::NAN)).ln()
            / pt.control.retrieval_rate_per_s
            / 3600.0,
        th.first_fire_axial_s.unwrap_or(f64::NAN)
            - (pt.initial.length_m / th.axial_on_length_m.unwrap_or(f64::NAN)).ln()
                / pt.control.retrieval_rate_per_s,
        fmt_f(nominal.reel_rate_m_per_s, 2),
        th.retrieval_time_s.unwrap_or(f64::NAN) - th.first_fire_axial_s.unwrap_or(f64::NAN),
        sens.iter()
            .map(|(_, _, h)| (h.retrieval_h - nominal.retrieval_h).abs())
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max),
        pv::SLACK_TIME_H * 3600.0
            - (pt.initial.length_m / (pv::SLACK_LENGTH_KM * 1e3)).ln()
                / pt.control.retrieval_rate_per_s,
        tt.slack_time_s.unwrap_or(f64::NAN)
            - (pt.initial.length_m / tt.slack_length_m.unwrap_or(f64::NAN)).ln()
                / pt.control.retrieval_rate_per_s,
    );

    // Parameter set.
    let _ = writeln!(w, "## Parameter set (the unknowns)\n");
    let _ = writeln!(
        w,
        "| parameter | key | value | plausible range | source of the range |\n|---|---|---|---|---|"
    );
    for u in UNKNOWNS {
        let _ = writeln!(
            w,
            "| {} | `{}` | {}{} | {} to {}{} | {} |",
            u.name,
            u.key,
            fmt_g((u.get)(&pt) * u.factor),
            sp(u.unit),
            fmt_g(u.lo * u.factor),
            fmt_g(u.hi * u.factor),
            sp(u.unit),
            u.source
        );
    }
    let _ = writeln!(
        w,
        "\nStated by the paper and not varied: satellite mass {} kg, tether and initial length \
         {} km, completion at {} m, eps = 1.27e-4 and 2.00e-4 1/s, alpha0 = {}, beta0 = {} rad, \
         zeta = {}, thresholds 0.35 rad, side-thrust limit {} N, axial thrust and switch {} N, \
         terminal rate {} m/s, polar orbit, first-order gravity gradient.\n",
        pt.satellite.mass_kg,
        pt.tether.length_m / 1e3,
        pt.events.completion_length_m,
        pt.initial.alpha_rad,
        pt.initial.beta_rad,
        pt.thrusters.zeta,
        pt.thrusters.side_limit_n,
        pt.thrusters.axial_thrust_n,
        pt.control.final_reel_rate_m_per_s,
    );

    // Sensitivity.
    let _ = writeln!(w, "## One-at-a-time sensitivity\n");
    let _ = writeln!(
        w,
        "Each unknown moved to one end of its plausible range, everything else nominal. \
         Columns: slack time and length with tension control alone; retrieval time and total \
         impulse with thrust (eps = 1.27); total impulse and mean terminal reel-in rate with \
         eps = 2.00; stationkeeping in-plane angle (time mean) and out-of-plane amplitude; outcomes of the \
         tension-only / thrust / fast runs. `*` marks a value outside the tolerance. A slack time far from the paper is a different \
         branch: slack falls on a tension dip that comes once per libration cycle.\n"
    );
    let _ = writeln!(
        w,
        "| parameter | value | t slack [h] | l slack [km] | t retr. [h] | J [N s] | J fast [N s] | \
         fast reel rate [m/s] | alpha sk [rad] | beta sk [rad] | outcomes |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(
        w,
        "| paper | | {} | {} | about {} | {} | {} | {} | {} | {} | slack / completed / completed |",
        pv::SLACK_TIME_H,
        pv::SLACK_LENGTH_KM,
        pv::RETRIEVAL_H,
        fmt_thousands(pv::IMPULSE_NS),
        fmt_thousands(pv::IMPULSE_FAST_NS),
        pv::REEL_RATE_MPS,
        pv::SK_ALPHA_RAD,
        pv::SK_BETA_RAD
    );
    let _ = writeln!(w, "| **nominal** | | {} |", sens_cells(nominal));
    for (i, v, h) in sens {
        let u = &UNKNOWNS[*i];
        let _ = writeln!(
            w,
            "| {} | {}{} | {} |",
            u.name,
            fmt_g(v * u.factor),
            sp(u.unit),
            sens_cells(h)
        );
    }
    let _ = writeln!(w, "\nModelling choices (not unknowns), for context:\n");
    let _ = writeln!(
        w,
        "| choice | | t slack [h] | l slack [km] | t retr. [h] | J [N s] | J fast [N s] | \
         fast reel rate [m/s] | alpha sk [rad] | beta sk [rad] | outcomes |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (ch, h) in CHOICES.iter().zip(choices) {
        let _ = writeln!(w, "| {} | | {} |", ch.name, sens_cells(h));
    }

    // Figures.
    let _ = writeln!(w, "\n## Figures\n");
    for (file, caption) in FIGURES {
        let _ = writeln!(w, "- `{file}`: {caption}");
    }
    r
}

// ---------------------------------------------------------------------------------------------
// Figures

/// File names and captions, in the paper's order.
const FIGURES: &[(&str, &str)] = &[
    ("fig1_tension.png", "Fig. 1, tether tension at the drum exit with (solid) and without (dashed) thruster augmentation."),
    ("fig2_length.png", "Fig. 2, deployed tether length."),
    ("fig3_out_of_plane.png", "Fig. 3, out-of-plane angle beta."),
    ("fig4_in_plane.png", "Fig. 4, in-plane angle alpha."),
    ("fig5_thrust.png", "Fig. 5, side thrust, eps = 1.27: out-of-plane (solid) and in-plane (dashed)."),
    ("fig6_fast_length_angles.png", "Fig. 6, fast retrieval (eps = 2.00): length, in-plane and out-of-plane angle."),
    ("fig7_fast_rate_tension.png", "Fig. 7, fast retrieval: reel-in rate and tether tension."),
    ("fig8_fast_inplane_thrust.png", "Fig. 8, fast retrieval: in-plane thrust."),
    ("fig9_fast_outofplane_thrust.png", "Fig. 9, fast retrieval: out-of-plane thrust."),
    ("fig10_stationkeeping.png", "Not in the paper: stationkeeping at 100 km with the drum locked, the angles' equilibrium and amplitude."),
];

/// One curve: x in hours.
struct Curve {
    label: String,
    x: Vec<f64>,
    y: Vec<f64>,
    dashed: bool,
    color: RGBColor,
}

/// One panel of a figure.
struct Panel {
    y_label: String,
    curves: Vec<Curve>,
}

const SOLID: RGBColor = RGBColor(0, 0, 0);
const DASHED: RGBColor = RGBColor(200, 30, 30);

fn col(tr: &Trajectory, name: &str) -> Vec<f64> {
    tr.column(name).map(|c| c.to_vec()).unwrap_or_default()
}

fn hours(tr: &Trajectory) -> Vec<f64> {
    col(tr, "t_s").iter().map(|t| t / 3600.0).collect()
}

fn curve(tr: &Trajectory, name: &str, scale: f64, label: &str, dashed: bool) -> Curve {
    Curve {
        label: label.into(),
        x: hours(tr),
        y: col(tr, name).iter().map(|v| v * scale).collect(),
        dashed,
        color: if dashed { DASHED } else { SOLID },
    }
}

fn figures(out: &Path, c: &Cases) -> Result<Vec<String>> {
    let (th, tt, tf, tk) = (&c.thrust.1, &c.tension.1, &c.fast.1, &c.sk.1);
    let with = "tension + thrust control";
    let alone = "tension control alone";
    let pair = |name: &str, scale: f64, ylabel: &str| Panel {
        y_label: ylabel.into(),
        curves: vec![
            curve(th, name, scale, with, false),
            curve(tt, name, scale, alone, true),
        ],
    };
    let one = |tr: &Trajectory, name: &str, scale: f64, ylabel: &str, label: &str| Panel {
        y_label: ylabel.into(),
        curves: vec![curve(tr, name, scale, label, false)],
    };
    let specs: Vec<(&str, &str, Vec<Panel>)> = vec![
        (
            FIGURES[0].0,
            "Fig. 1  Tether tension with and without thruster augmentation",
            vec![pair("tension_exit_n", 1.0, "tension at drum exit [N]")],
        ),
        (
            FIGURES[1].0,
            "Fig. 2  Deployed tether length",
            vec![pair("length_m", 1e-3, "deployed length [km]")],
        ),
        (
            FIGURES[2].0,
            "Fig. 3  Out-of-plane behaviour",
            vec![pair("beta_rad", 1.0, "out-of-plane angle β [rad]")],
        ),
        (
            FIGURES[3].0,
            "Fig. 4  In-plane behaviour",
            vec![pair("alpha_rad", 1.0, "in-plane angle α [rad]")],
        ),
        (
            FIGURES[4].0,
            "Fig. 5  Thrust time histories (ε = 1.27)",
            vec![Panel {
                y_label: "side thrust [N]".into(),
                curves: vec![
                    curve(th, "thrust_outofplane_n", 1.0, "out-of-plane F₂", false),
                    curve(th, "thrust_inplane_n", 1.0, "in-plane F₁", true),
                ],
            }],
        ),
        (
            FIGURES[5].0,
            "Fig. 6  Fast retrieval with thruster augmented tension control (ε = 2.00)",
            vec![
                one(tf, "length_m", 1e-3, "length [km]", "deployed length"),
                one(tf, "alpha_rad", 1.0, "α [rad]", "in-plane angle"),
                one(tf, "beta_rad", 1.0, "β [rad]", "out-of-plane angle"),
            ],
        ),
        (
            FIGURES[6].0,
            "Fig. 7  Tether tension and retrieval rate for fast retrieval",
            vec![
                one(
                    tf,
                    "length_rate_m_per_s",
                    -1.0,
                    "reel-in rate [m/s]",
                    "reel-in rate −u₁",
                ),
                one(
                    tf,
                    "tension_exit_n",
                    1.0,
                    "tension [N]",
                    "tension at drum exit",
                ),
            ],
        ),
        (
            FIGURES[7].0,
            "Fig. 8  In-plane thrust for fast retrieval",
            vec![one(
                tf,
                "thrust_inplane_n",
                1.0,
                "in-plane thrust F₁ [N]",
                "in-plane F₁",
            )],
        ),
        (
            FIGURES[8].0,
            "Fig. 9  Out-of-plane thrust for fast retrieval",
            vec![one(
                tf,
                "thrust_outofplane_n",
                1.0,
                "out-of-plane thrust F₂ [N]",
                "out-of-plane F₂",
            )],
        ),
        (
            FIGURES[9].0,
            "Stationkeeping at 100 km, drum locked, thrusters off",
            vec![
                one(tk, "alpha_rad", 1.0, "α [rad]", "in-plane angle"),
                one(tk, "beta_rad", 1.0, "β [rad]", "out-of-plane angle"),
            ],
        ),
    ];
    let mut files = Vec::new();
    for (file, title, panels) in &specs {
        draw(&out.join(file), title, panels).with_context(|| format!("drawing {file}"))?;
        files.push(file.to_string());
    }
    Ok(files)
}

/// Draws panels stacked vertically, sharing the time axis [h].
fn draw(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    let height = 150 + 330 * panels.len() as u32;
    let root = BitMapBackend::new(path, (960, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("plotting: {e}");
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (FAMILY, 24).into_font()).map_err(e)?;
    let areas = root.split_evenly((panels.len(), 1));
    let x_max = panels
        .iter()
        .flat_map(|p| p.curves.iter().flat_map(|c| c.x.iter().copied()))
        .fold(0.0f64, f64::max);
    let x_max = (x_max * 1.02).max(1e-3);
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (mut lo, mut hi) = panel
            .curves
            .iter()
            .flat_map(|c| c.y.iter().copied())
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        if lo > 0.0 && lo < 0.3 * hi {
            lo = 0.0;
        }
        if hi < 0.0 && hi > 0.3 * lo {
            hi = 0.0;
        }
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x_max, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time [h]")
            .y_desc(panel.y_label.as_str())
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for c in &panel.curves {
            let style = ShapeStyle::from(&c.color).stroke_width(2);
            let pts: Vec<(f64, f64)> = c.x.iter().copied().zip(c.y.iter().copied()).collect();
            let color = c.color;
            if c.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 10, 6, style))
                    .map_err(e)?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 8, y)], color.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(e)?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_separator() {
        assert_eq!(fmt_thousands(35_300.0), "35,300");
        assert_eq!(fmt_thousands(999.4), "999");
        assert_eq!(fmt_thousands(-1_234_567.0), "-1,234,567");
        assert_eq!(fmt_thousands(f64::NAN), "-");
    }

    #[test]
    fn unknown_ranges_bracket_the_nominal_set() {
        // docs/model.md §6: every nominal value lies inside its plausible range.
        let p = Params::paper_thrust();
        for u in UNKNOWNS {
            let v = (u.get)(&p);
            assert!(
                u.lo <= v * (1.0 + 1e-12) && v <= u.hi * (1.0 + 1e-12),
                "{}: {v} outside [{}, {}]",
                u.key,
                u.lo,
                u.hi
            );
            let mut q = p.clone();
            (u.set)(&mut q, v);
            assert!(
                ((u.get)(&q) / v - 1.0).abs() < 1e-12 || v == 0.0,
                "{}",
                u.key
            );
        }
    }

    #[test]
    fn embedded_font_registers() {
        assert!(plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    }
}
