//! Physics verification of the dynamics crate against results known independently of the model:
//! libration periods of the gravity-gradient pendulum, the first longitudinal mode of the
//! fixed–free bar with tip mass, the Jacobi integral of the orbiting frame, the quasi-steady
//! in-plane angle of a slow retrieval, and convergence in ν and tolerance of the paper cases.

use tether_core::ode::{AnyStepper, Method, Stepper, StepperOptions, Tolerances};
use tether_core::params::{GravityModel, InitialModes, Params};
use tether_core::simulate::ScaledSystem;
use tether_core::{simulate, Model, Outcome, RunOptions, Trajectory};

/// Drum locked, drag and thrust off, the gravity-gradient model: a conservative system.
fn conservative(alpha0: f64, beta0: f64, t_end: f64) -> Params {
    let mut p = Params::paper_tension_only();
    p.drum.locked = true;
    p.environment.density_scale = 0.0;
    p.initial.alpha_rad = alpha0;
    p.initial.beta_rad = beta0;
    p.events.time_limit_s = t_end;
    p.events.stop_at_slack = false;
    p.solver.rtol = 1e-10;
    p.solver.atol = 1e-12;
    p
}

fn omega(p: &Params) -> f64 {
    // Circular orbit rate from μ and R, computed here independently of the model.
    let r = p.orbit.earth_radius_m + p.orbit.altitude_m;
    (p.orbit.mu_m3_per_s2 / r.powi(3)).sqrt()
}

fn run(p: &Params, dt: f64) -> Trajectory {
    let (s, traj) = simulate(
        p,
        &RunOptions {
            sample_interval_s: Some(dt),
            wall_limit_s: None,
            cancel: None,
        },
    )
    .unwrap();
    assert_ne!(s.outcome, Outcome::Failed, "{:?}", s.error);
    traj.unwrap()
}

/// Mean period from the upward zero crossings of `x − mean(x)` (linear interpolation between
/// samples).
fn period(t: &[f64], x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut crossings = Vec::new();
    for k in 1..x.len() {
        let (a, b) = (x[k - 1] - mean, x[k] - mean);
        if a < 0.0 && b >= 0.0 {
            crossings.push(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a));
        }
    }
    assert!(
        crossings.len() >= 3,
        "too few crossings: {}",
        crossings.len()
    );
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

#[test]
fn in_plane_libration_period_is_2pi_over_sqrt3_omega() {
    // Small-amplitude in-plane libration of a gravity-gradient pendulum: ω_α = √3 ω for any
    // mass distribution along a straight tether (both the restoring torque and the inertia scale
    // with I₂). Textbook result (e.g. Beletsky, Motion of an Artificial Satellite about its
    // Centre of Mass).
    let p = conservative(0.01, 0.0, 6.0 * 3600.0);
    let tr = run(&p, 5.0);
    let expected = 2.0 * std::f64::consts::PI / (3f64.sqrt() * omega(&p));
    let got = period(tr.column("t_s").unwrap(), tr.column("alpha_rad").unwrap());
    eprintln!("libration period {got} s, expected {expected} s");
    assert!(
        (got / expected - 1.0).abs() < 5e-3,
        "period {got} s, expected {expected} s"
    );
}

#[test]
fn out_of_plane_libration_period_is_pi_over_omega() {
    // Small-amplitude out-of-plane libration: ω_β = 2ω (same source).
    let p = conservative(0.0, 0.01, 6.0 * 3600.0);
    let tr = run(&p, 5.0);
    let expected = 2.0 * std::f64::consts::PI / (2.0 * omega(&p));
    let got = period(tr.column("t_s").unwrap(), tr.column("beta_rad").unwrap());
    eprintln!("libration period {got} s, expected {expected} s");
    assert!(
        (got / expected - 1.0).abs() < 5e-3,
        "period {got} s, expected {expected} s"
    );
}

/// Root of γ tan γ = μ in (0, π/2) by Newton from π/4, written here independently of the
/// model's bisection.
fn first_gamma(mu: f64) -> f64 {
    let mut g: f64 = 0.8;
    for _ in 0..100 {
        let f = g * g.tan() - mu;
        let df = g.tan() + g / g.cos().powi(2);
        g -= f / df;
    }
    g
}

#[test]
fn first_longitudinal_mode_frequency() {
    // Fixed–free bar of density ρ, stiffness EA, length L with tip mass m: first frequency
    // (γ₁/L)√(EA/ρ) with γ₁ tan γ₁ = ρL/m (e.g. Meirovitch, Fundamentals of Vibrations, §8.3).
    // Drum locked, undamped, started unstretched so mode 1 rings about its static stretch.
    for nu in [1usize, 3] {
        let mut p = conservative(0.0, 0.0, 1500.0);
        p.tether.modes = nu;
        p.tether.damping_pa_s = 0.0;
        p.initial.modes = InitialModes::Zero;
        let tr = run(&p, 0.5);
        let area = std::f64::consts::PI * p.tether.diameter_m.powi(2) / 4.0;
        let ea = p.tether.elastic_modulus_pa * area;
        let rho = p.tether.linear_density_kg_per_m;
        let l = p.tether.length_m;
        let g1 = first_gamma(rho * l / p.satellite.mass_kg);
        let expected = 2.0 * std::f64::consts::PI / (g1 / l * (ea / rho).sqrt());
        let got = period(tr.column("t_s").unwrap(), tr.column("q1_m").unwrap());
        eprintln!("nu {nu}: mode-1 period {got} s, expected {expected} s");
        assert!(
            (got / expected - 1.0).abs() < 5e-3,
            "nu {nu}: period {got} s, expected {expected} s"
        );
    }
}

#[test]
fn jacobi_integral_is_conserved_over_ten_orbits() {
    // With the drum locked and drag, thrust and tether damping off the system is conservative
    // in the steadily rotating orbital frame: H = T₂ − T₀ + V is constant (docs/model.md §5).
    for gravity in [GravityModel::Gradient] {
        let mut p = conservative(-0.2, 0.15, 0.0);
        p.environment.gravity = gravity;
        p.tether.damping_pa_s = 0.0;
        p.initial.alpha_rate_rad_per_s = 2e-4;
        p.initial.modes = InitialModes::Zero; // also exercise the longitudinal modes
        let model = Model::new(&p);
        let n = model.dim();
        let mut sys = ScaledSystem::new(&model);
        let opts = StepperOptions {
            tol: Tolerances {
                rtol: 1e-13,
                atol: 1e-13,
            },
            h_init: None,
            h_max: 200.0,
            h_min: 0.0,
            max_steps: 10_000_000,
        };
        let mut st = AnyStepper::new(tether_core::ode::Method::Dop853, n, opts);
        let y0 = model.initial_state();
        let mut yi = vec![0.0; n];
        sys.to_internal(&y0, &mut yi);
        st.reset(&mut sys, 0.0, &yi);
        let h0 = model.jacobi_integral(&y0);
        let t_end = 10.0 * 2.0 * std::f64::consts::PI / model.omega;
        let mut yp = vec![0.0; n];
        let mut worst: f64 = 0.0;
        while Stepper::<ScaledSystem>::t(&st) < t_end {
            st.step(&mut sys, t_end).unwrap();
            sys.to_physical(Stepper::<ScaledSystem>::y(&st), &mut yp);
            worst = worst.max(((model.jacobi_integral(&yp) - h0) / h0).abs());
        }
        eprintln!("Jacobi: worst relative drift {worst:e}, H0 = {h0} J");
        assert!(worst < 1e-8, "relative Jacobi drift {worst:e} (H0 = {h0})");
        // The test can fail: with damping on, H decays.
        assert!(h0.abs() > 0.0);
    }
}

#[test]
fn jacobi_integral_detects_damping() {
    // The conserved quantity is not conserved when the Kelvin–Voigt damping is on and the modes
    // ring: guards against a Jacobi function that is constant for the wrong reason.
    let mut p = conservative(-0.2, 0.15, 0.0);
    p.tether.damping_pa_s = 4.8e11;
    p.initial.modes = InitialModes::Zero;
    let model = Model::new(&p);
    let n = model.dim();
    let mut sys = ScaledSystem::new(&model);
    let mut st = AnyStepper::new(
        tether_core::ode::Method::Dop853,
        n,
        StepperOptions::with_tol(1e-11, 1e-12),
    );
    let y0 = model.initial_state();
    let mut yi = vec![0.0; n];
    sys.to_internal(&y0, &mut yi);
    st.reset(&mut sys, 0.0, &yi);
    while Stepper::<ScaledSystem>::t(&st) < 2000.0 {
        st.step(&mut sys, 2000.0).unwrap();
    }
    let mut yp = vec![0.0; n];
    sys.to_physical(Stepper::<ScaledSystem>::y(&st), &mut yp);
    let h0 = model.jacobi_integral(&y0);
    let h1 = model.jacobi_integral(&yp);
    assert!(h1 < h0 && ((h1 - h0) / h0).abs() > 1e-6, "H0 {h0} H1 {h1}");
}

#[test]
fn quasi_steady_in_plane_angle_of_a_slow_retrieval() {
    // Slow retrieval of a light tether, drag and thrust off: the Coriolis term 2(I₃/I₂)ω balances
    // the gravity-gradient torque, sin 2α ≈ (4/3)(L̇/L)/ω (docs/model.md §3, Eq. 18 with
    // α̈ = β = 0 and I₃/I₂ = L̇/L for a point mass). Check with L̇/L as the run measured it,
    // averaged over whole libration periods to remove the residual libration.
    let mut p = Params::paper_tension_only();
    p.environment.density_scale = 0.0;
    p.tether.linear_density_kg_per_m = 1e-5;
    p.control.retrieval_rate_per_s = 3e-5;
    p.initial.beta_rad = 0.0;
    p.initial.beta_rate_rad_per_s = 0.0;
    let w = omega(&p);
    // Start near the predicted angle to keep the residual libration small.
    p.initial.alpha_rad = 0.5 * (-(4.0 / 3.0) * p.control.retrieval_rate_per_s / w).asin();
    p.control.gain_alpha = 0.0;
    p.control.gain_alpha_rate = 0.0;
    p.control.gain_beta = 0.0;
    p.control.gain_beta_rate = 0.0;
    p.events.time_limit_s = 40_000.0;
    let tr = run(&p, 10.0);
    let t = tr.column("t_s").unwrap();
    let l = tr.column("length_m").unwrap();
    let ld = tr.column("length_rate_m_per_s").unwrap();
    let a = tr.column("alpha_rad").unwrap();
    let period = 2.0 * std::f64::consts::PI / (3f64.sqrt() * w);
    let t0 = 10_000.0;
    let t1 = t0 + 6.0 * period;
    let (mut lhs, mut rhs, mut count) = (0.0, 0.0, 0.0);
    for k in 0..t.len() {
        if t[k] >= t0 && t[k] < t1 {
            lhs += (2.0 * a[k]).sin();
            rhs += (4.0 / 3.0) * (ld[k] / l[k]) / w;
            count += 1.0;
        }
    }
    let (lhs, rhs) = (lhs / count, rhs / count);
    eprintln!("quasi-steady: mean sin 2a = {lhs}, (4/3)(Ld/L)/w = {rhs}");
    assert!(rhs < -0.02, "retrieval should be measurable: {rhs}");
    assert!(
        (lhs / rhs - 1.0).abs() < 0.03,
        "mean sin 2α = {lhs}, (4/3)(L̇/L)/ω = {rhs}"
    );
}

/// Retrieval time (or slack time) and total impulse of a run.
fn headline(p: &Params) -> (f64, f64, Outcome) {
    let (s, _) = simulate(p, &RunOptions::default()).unwrap();
    let t = s.retrieval_time_s.or(s.slack_time_s).unwrap_or(f64::NAN);
    (t, s.total_impulse_n_s, s.outcome)
}

#[test]
fn default_modes_and_tolerance_are_converged() {
    // docs/model.md §7: the default ν and tolerance give retrieval time, slack time and total
    // impulse within 0.5% of ν = 8 at a 100× tighter tolerance.
    for build in [
        Params::paper_thrust,
        Params::paper_tension_only,
        Params::paper_fast,
    ] {
        let p = build();
        let mut fine = p.clone();
        fine.tether.modes = 8;
        fine.solver.rtol = p.solver.rtol / 100.0;
        fine.solver.atol = p.solver.atol / 100.0;
        let (t_d, j_d, o_d) = headline(&p);
        let (t_f, j_f, o_f) = headline(&fine);
        eprintln!("default ({t_d} s, {j_d} Ns) vs nu=8 tight ({t_f} s, {j_f} Ns)");
        assert_eq!(o_d, o_f);
        assert!((t_d / t_f - 1.0).abs() < 5e-3, "time {t_d} vs {t_f}");
        if j_f > 0.0 {
            assert!((j_d / j_f - 1.0).abs() < 5e-3, "impulse {j_d} vs {j_f}");
        }
    }
}

/// Relative total-impulse error of `method` at `rtol` (atol = rtol/100) against DOP853 at
/// rtol 1e-12 (the work-precision reference of docs/model.md §7).
fn impulse_error(p: &Params, method: Method, rtol: f64) -> f64 {
    let mut reference = p.clone();
    reference.solver.method = Method::Dop853;
    reference.solver.rtol = 1e-12;
    reference.solver.atol = 1e-14;
    let mut q = p.clone();
    q.solver.method = method;
    q.solver.rtol = rtol;
    q.solver.atol = rtol / 100.0;
    let (_, j_ref, o_ref) = headline(&reference);
    let (_, j, o) = headline(&q);
    assert_eq!(o, o_ref, "{method:?} at {rtol}");
    (j / j_ref - 1.0).abs()
}

#[test]
fn impulse_converges_through_fast_thrust_reversals() {
    // On paper-thrust the out-of-plane demand sweeps from −5 N to +5 N in a few seconds at
    // t ≈ 12,190 s (large reel rate), and on paper-fast the side thrusters saturate and
    // reverse repeatedly. The kinks of the clamped law and of |F| are located events, and
    // between two of them each thruster is held to one smooth piece of its law (docs/model.md
    // §4), so no step sees a kink and the impulse follows the tolerance at the method's order.
    // Measured against the same reference, with kinks inside steps: dopri5 paper-thrust
    // 2.2e-5 at rtol 1e-5 and 1.6e-6 at 1e-6 (the default); exprk43 paper-thrust 5.4e-4 and
    // paper-fast 2.8e-4 at rtol 1e-4. Located kinks but restarts from the dense output of a
    // step that had run across them: 3.6e-6, 1.6e-6, 5.4e-4, 1.6e-5. Now 8.9e-8, 4.3e-9,
    // 5.8e-6, 1.2e-5.
    let cases = [
        (Params::paper_thrust(), Method::Dopri5, 1e-5, 1e-6),
        (Params::paper_thrust(), Method::Dopri5, 1e-6, 1e-7),
        (Params::paper_thrust(), Method::ExpRk43, 1e-4, 5e-5),
        (Params::paper_fast(), Method::ExpRk43, 1e-4, 1e-4),
    ];
    for (p, method, rtol, bound) in cases {
        let e = impulse_error(&p, method, rtol);
        assert!(
            e < bound,
            "{method:?} rtol {rtol:e}: impulse error {e:.1e} (bound {bound:e})"
        );
    }
}

#[test]
fn thrusters_latched_at_the_start_with_zero_demand_take_the_side_it_moves_to() {
    // The in-plane thruster (the only side thruster here) latches at t = 0, where α̇ = 0
    // makes its demand exactly 0: on the kink of |F|, where the two pieces give impulse rates
    // +d and −d. The piece must be the one the demand moves into, or the impulse would run
    // backwards until the next restart (measured with the other piece: it falls by 9 N·s
    // over the first 12 s).
    let mut p = Params::paper_thrust();
    p.thrusters.inplane_threshold_rad = -0.05;
    p.thrusters.outofplane = false;
    p.solver.rtol = 1e-8;
    p.solver.atol = 1e-10;
    let (s, traj) = simulate(
        &p,
        &RunOptions {
            sample_interval_s: Some(2.0),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(s.first_fire_inplane_s, Some(0.0));
    let traj = traj.unwrap();
    let j = traj.column("impulse_total_n_s").unwrap();
    let worst = j
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    assert!(
        worst >= -1e-9,
        "the impulse decreased by {:.3e} N s",
        -worst
    );
    assert!(s.total_impulse_n_s > 0.0, "{}", s.total_impulse_n_s);
}

#[test]
fn inverse_square_gravity_agrees_with_gradient_to_first_order() {
    // The first-order gradient (Eq. 11) and exact central gravity differ by O(ℓ/R) ≈ 1.5% in the
    // forces at 100 km: the libration period at a locked drum must agree to about that, not
    // exactly (and not wildly).
    let mut p = conservative(0.01, 0.0, 6.0 * 3600.0);
    let tr_g = run(&p, 5.0);
    p.environment.gravity = GravityModel::InverseSquare;
    let tr_e = run(&p, 5.0);
    let pg = period(
        tr_g.column("t_s").unwrap(),
        tr_g.column("alpha_rad").unwrap(),
    );
    let pe = period(
        tr_e.column("t_s").unwrap(),
        tr_e.column("alpha_rad").unwrap(),
    );
    let rel = (pe / pg - 1.0).abs();
    eprintln!("gradient {pg} s, inverse-square {pe} s");
    assert!(
        rel < 0.03 && rel > 1e-5,
        "gradient {pg} s vs inverse-square {pe} s"
    );
}

// ---- The tether end, the altitude floor and the breaking load ----

/// The paper's thrust case started at α₀ = 0.3 rad: the angle feedback of the torque law pays
/// tether out at once, so the whole 100 km is out within minutes.
fn pays_out() -> Params {
    let mut p = Params::paper_thrust();
    p.initial.alpha_rad = 0.3;
    p
}

fn run_summary(p: &Params, dt: Option<f64>) -> (tether_core::Summary, Option<Trajectory>) {
    let (s, t) = simulate(
        p,
        &RunOptions {
            sample_interval_s: dt,
            wall_limit_s: None,
            cancel: None,
        },
    )
    .unwrap();
    assert_ne!(s.outcome, Outcome::Failed, "{:?}", s.error);
    (s, t)
}

#[test]
fn drum_stop_conserves_modal_momenta_and_loses_half_m_eff_u1_squared() {
    // An impulse on the reel coordinate alone (M Δu = P e₀) leaves the generalized momenta of
    // the modes unchanged and removes ½ m_eff u₁² of kinetic energy, m_eff = 1/(M⁻¹)₀₀. The
    // energies and momenta are computed from the mass matrix M itself, the stop from M⁻¹.
    let p = Params::paper_thrust();
    let model = Model::new(&p);
    let mut y = model.initial_state();
    let iu = model.i_reel_rate();
    y[iu] = 2.5;
    for i in 0..model.nu {
        y[model.i_modal_rates() + i] = 0.3 * (i as f64 + 1.0);
    }
    y[0] = p.tether.length_m + 1e-6;
    let (e0, p0) = (model.axial_kinetic_energy_j(&y), model.axial_momenta(&y));
    let stop = model.apply_drum_stop(&mut y);
    let (e1, p1) = (model.axial_kinetic_energy_j(&y), model.axial_momenta(&y));
    assert_eq!(y[iu], 0.0);
    assert_eq!(y[0], p.tether.length_m);
    let lost = 0.5 * stop.effective_mass_kg * 2.5 * 2.5;
    assert!(
        ((e0 - e1) - lost).abs() < 1e-9 * e0,
        "lost {} vs ½ m_eff u₁² = {lost}",
        e0 - e1
    );
    assert!((stop.energy_lost_j - lost).abs() < 1e-9 * lost);
    for i in 1..p0.len() {
        assert!(
            (p0[i] - p1[i]).abs() < 1e-9 * p0[0].abs(),
            "modal momentum {i}: {} -> {}",
            p0[i],
            p1[i]
        );
    }
    // The free modes carry part of the tether and satellite on: m_eff lies between the reel
    // alone (J/r²) and the whole mass on the reel coordinate (m + ρL + J/r²).
    let reel = p.drum.inertia_kg_m2 / p.drum.radius_m.powi(2);
    let total = reel + p.satellite.mass_kg + p.tether.linear_density_kg_per_m * p.tether.length_m;
    assert!(
        stop.effective_mass_kg > reel && stop.effective_mass_kg < total,
        "m_eff {} outside ({reel}, {total})",
        stop.effective_mass_kg
    );
}

#[test]
fn brake_holds_the_length_at_the_tether_end_with_bounded_tension() {
    let p = pays_out();
    let (s, traj) = run_summary(&p, Some(1.0));
    let traj = traj.unwrap();
    assert_eq!(s.outcome, Outcome::Completed);
    assert!(
        s.tether_end_count >= 1,
        "the case must reach the tether end"
    );
    assert!(s.brake_energy_lost_j > 0.0);
    let len = traj.column("length_m").unwrap();
    let worst = len.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst <= p.tether.length_m,
        "a dense-output sample at {worst} m"
    );
    assert!(s.max_length_m <= p.tether.length_m);
    assert_eq!(s.max_length_m, p.tether.length_m);
    // The impact load is carried by the modes: a few times the static tension, far from the
    // breaking load (static gravity-gradient tension ≈ 3ω²ℓ(m + ρℓ/2) ≈ 280 N).
    let w = omega(&p);
    let l = p.tether.length_m;
    let rho = p.tether.linear_density_kg_per_m;
    let t_static = 3.0 * w * w * l * (p.satellite.mass_kg + 0.5 * rho * l);
    assert!(
        s.max_tension_n > t_static && s.max_tension_n < 5.0 * t_static,
        "max tension {} vs static {t_static}",
        s.max_tension_n
    );
    // No chatter: each stop is followed by a hold and a release on reel-in, and the next stop
    // needs the length to leave L and come back (tens of seconds at least).
    let t = traj.column("t_s").unwrap();
    let stops: Vec<f64> = traj
        .kind
        .iter()
        .zip(t)
        .filter(|(k, _)| **k == tether_core::RowKind::TetherEnd)
        .map(|(_, t)| *t)
        .collect();
    assert_eq!(stops.len() as u64, s.tether_end_count);
    assert!(
        stops.windows(2).all(|w| w[1] - w[0] > 10.0),
        "stops too close: {stops:?}"
    );
    // While the brake holds, the reel rate is zero.
    let kind = &traj.kind;
    let rate = traj.column("length_rate_m_per_s").unwrap();
    for (k, r) in kind.iter().zip(rate) {
        if *k == tether_core::RowKind::TetherEnd {
            assert_eq!(*r, 0.0);
        }
    }
}

#[test]
fn satellite_altitude_is_exact_for_any_angle() {
    let p = Params::paper_thrust();
    let model = Model::new(&p);
    let mut y = model.initial_state();
    let (ia, ib) = (model.i_alpha(), model.i_beta());
    // Straight down: orbit altitude minus the stretched length y(L) = ℓ + Σ qᵢ sin γᵢ.
    y[ia] = 0.0;
    y[ib] = 0.0;
    let stretched = model.satellite_distance_m(&y);
    assert!(stretched > y[0], "static stretch is positive");
    let h = model.satellite_altitude_m(&y);
    assert!(
        (h - (p.orbit.altitude_m - stretched)).abs() < 1e-6,
        "{h} vs {}",
        p.orbit.altitude_m - stretched
    );
    // Tilted by 60° in plane: law of cosines in the orbit plane, R² + y² − 2Ry cos 60°.
    y[ia] = std::f64::consts::FRAC_PI_3;
    let r = p.orbit.earth_radius_m + p.orbit.altitude_m;
    let expect = (r * r + stretched * stretched - r * stretched).sqrt() - p.orbit.earth_radius_m;
    assert!((model.satellite_altitude_m(&y) - expect).abs() < 1e-6);
    // β alone enters the same way (the out-of-plane tilt of b₃ from a₃).
    y[ia] = 0.0;
    y[ib] = std::f64::consts::FRAC_PI_3;
    assert!((model.satellite_altitude_m(&y) - expect).abs() < 1e-6);
    // The right-hand side's own altitude output (table trigonometry, its y(L)) is the same
    // function of the state, to rounding.
    let mut dy = vec![0.0; y.len()];
    let mut out = tether_core::Outputs::default();
    for (a, b, q1) in [(0.3, -0.2, 0.0), (-1.1, 0.7, 4.0), (2.9, 1.4, -3.0)] {
        y[ia] = a;
        y[ib] = b;
        y[model.layout().modal(0)] = q1;
        let latches = tether_core::Latches::default();
        model.evaluate(0.0, &y, &latches, &mut dy, &mut out, None);
        let h = model.satellite_altitude_m(&y);
        assert!(
            (out.satellite_altitude_m - h).abs() < 1e-7,
            "{} vs {h}",
            out.satellite_altitude_m
        );
    }
}

/// The event time of `p` at the default tolerance against a 10⁴× tighter one.
fn located_time(p: &Params, time: impl Fn(&tether_core::Summary) -> f64) -> (f64, f64) {
    let (s, _) = run_summary(p, None);
    let mut tight = p.clone();
    tight.solver.event_tol_s = p.solver.event_tol_s * 1e-4;
    let (st, _) = run_summary(&tight, None);
    (time(&s), time(&st))
}

#[test]
fn new_events_are_located_to_the_event_tolerance() {
    let tol = Params::paper_thrust().solver.event_tol_s;
    // Tether end, run stopped there.
    let mut p = pays_out();
    p.events.at_tether_end = tether_core::TetherEndAction::Stop;
    let (s, _) = run_summary(&p, None);
    assert_eq!(s.outcome, Outcome::TetherEnd);
    assert_eq!(s.final_length_m, p.tether.length_m);
    let (t, tt) = located_time(&p, |s| s.first_tether_end_s.unwrap());
    assert!((t - tt).abs() <= tol, "tether end {t} vs {tt}");
    // Altitude floor: 134 km (the untilted start is at 133.8 km) is crossed as the tilted
    // satellite swings down.
    let mut p = pays_out();
    p.events.min_satellite_altitude_m = 134.0e3;
    let (s, traj) = run_summary(&p, Some(60.0));
    assert_eq!(s.outcome, Outcome::AltitudeFloor);
    assert!(s.end_time_s > 0.0);
    let h = traj
        .unwrap()
        .column("satellite_altitude_m")
        .unwrap()
        .to_vec();
    let h_end = h[h.len() - 1];
    assert!(
        h_end <= 134.0e3 && h_end > 134.0e3 - 1e-2,
        "altitude at the located event {h_end}"
    );
    let (t, tt) = located_time(&p, |s| s.end_time_s);
    assert!((t - tt).abs() <= tol, "altitude floor {t} vs {tt}");
    // Breaking load below the brake's impact load.
    let mut p = pays_out();
    p.tether.breaking_load_n = 600.0;
    let (s, _) = run_summary(&p, None);
    assert_eq!(s.outcome, Outcome::TetherBroken);
    assert!(s.max_tension_n >= 600.0 && s.max_tension_n < 600.0 + 1e-2);
    let (t, tt) = located_time(&p, |s| s.end_time_s);
    assert!((t - tt).abs() <= tol, "breaking load {t} vs {tt}");
}

/// Case 1327 of studies/robustness.toml (its Sobol' point, seed 4211): the brake releases at
/// the tether end, the reel accelerates inward to about 10 m/s, and when the exit tension
/// falls through the axial thruster's 2 N threshold the terminal speed servo takes over
/// (docs/model.md §4) and brakes the reel toward 1 m/s: the exit tension steps at once from
/// 2 N to −0.9 N and goes on to −28 N.
fn law_switch_past_zero() -> Params {
    robustness_point([
        2.0e-4,
        1.2579152187448928,
        0.21853646424133333,
        0.2800533982226625,
        10125450458.14477,
        139656462345.73798,
    ])
}

/// paper-thrust at one point of a dispersed design (`studies/robustness.toml`'s, or the
/// nightly study's, which samples the same keys): retrieval rate [1/s], density scale,
/// α₀ [rad], β₀ [rad], tether damping [Pa·s] and elastic modulus [Pa] (the values of the
/// case's row).
fn robustness_point([rate, density, alpha, beta, damping, modulus]: [f64; 6]) -> Params {
    let mut p = Params::paper_thrust();
    p.control.retrieval_rate_per_s = rate;
    p.environment.density_scale = density;
    p.initial.alpha_rad = alpha;
    p.initial.beta_rad = beta;
    p.tether.damping_pa_s = damping;
    p.tether.elastic_modulus_pa = modulus;
    p
}

#[test]
fn a_latch_that_steps_the_tension_past_zero_is_a_slack_there() {
    // The slack function jumps from +2 N to −0.9 N at the latch, with no falling crossing along
    // a step for the locator to find; the restart check makes it a slack at the latch time.
    let p = law_switch_past_zero();
    let (s, _) = run_summary(&p, None);
    assert_eq!(
        s.outcome,
        Outcome::Slack,
        "min tension {} N",
        s.min_tension_n
    );
    let latch = s.first_fire_axial_s.expect("the axial thruster latches");
    assert_eq!(s.slack_time_s, Some(latch));
    assert_eq!(s.end_time_s, latch);
    assert!(
        s.min_tension_n < 0.0 && s.min_tension_n > -2.0,
        "{}",
        s.min_tension_n
    );
    // Not stopping at slack: the slack is recorded at the same time and the run goes on, with
    // the dip below zero in its extremes.
    let mut on = p.clone();
    on.events.stop_at_slack = false;
    let (s, _) = run_summary(&on, None);
    assert_ne!(s.outcome, Outcome::Slack);
    assert_eq!(s.slack_time_s, Some(latch));
    assert!(
        s.end_time_s > latch && s.min_tension_n < -20.0,
        "{}",
        s.min_tension_n
    );
}

/// Robustness cases 255 and 277 (their Sobol' points): the exit tension falls from ~200 N to
/// zero within seconds after a brake release (255) or dips below zero and back inside one
/// 9.5 s step (277). exprk43's steps there are long enough that the locator's probes (start,
/// midpoint, end) all show a positive tension; the tracker's dip search (277) and the
/// locator's refinement next to a sampled minimum (255) find the slack, where the default
/// finds it: before both, exprk43 ended these runs `completed` with tensions of −1 N and
/// −40 N on the way.
fn fast_tension_dips() -> [(Params, f64, f64); 2] {
    let p255 = robustness_point([
        0.000127,
        1.7292346303700472,
        0.35429089723620566,
        0.2472172729903832,
        11799711902.85869,
        59211903719.69715,
    ]);
    let p277 = robustness_point([
        0.000127,
        7.522543778421823,
        0.3275718504795805,
        0.058012808789499104,
        118192814.98901546,
        125180880373.8095,
    ]);
    [(p255, 1e-5, 1e-7), (p277, 1e-6, 1e-8)]
}

#[test]
fn slack_inside_a_long_step_is_found_as_by_the_default() {
    for (p, rtol, atol) in fast_tension_dips() {
        let (reference, _) = run_summary(&p, None);
        assert_eq!(reference.outcome, Outcome::Slack);
        let mut long = p.clone();
        long.solver.method = Method::ExpRk43;
        long.solver.rtol = rtol;
        long.solver.atol = atol;
        let (s, _) = run_summary(&long, None);
        assert_eq!(
            s.outcome,
            Outcome::Slack,
            "min tension {} N",
            s.min_tension_n
        );
        // The two methods' trajectories differ by their own errors (exprk43 at this rtol:
        // about 0.02 s in the event times of these brake phases).
        let (t, t_ref) = (s.slack_time_s.unwrap(), reference.slack_time_s.unwrap());
        assert!((t - t_ref).abs() < 0.1, "slack at {t} s vs {t_ref} s");
    }
}

/// Robustness case 113 (its Sobol' point; a stiff tether, E = 1.49e11 Pa, whose faster mode
/// has an 18 s period): the brake holds the reel seven times in the first 1,400 s. Its load
/// rings with the modes the drum stop excited, and in the third hold it falls from +900 N
/// through zero to −230 N and back within 25 s. Before the steps were capped while the brake
/// holds (docs/model.md §4), exprk43 at rtol 1e-4 took one 90 s step over that swing (its
/// probes at 747, 792 and 838 s all showed a positive load), held the reel 70 s too long,
/// saw six holds and ended with a total impulse 1.9e-3 off the default's.
#[test]
fn every_brake_hold_is_seen_by_a_method_the_modes_do_not_limit() {
    let p = robustness_point([
        0.000127,
        4.418351522053126,
        0.20523817136418077,
        0.33021552849095315,
        91588439588.66783,
        149489425842.18457,
    ]);
    let (reference, _) = run_summary(&p, None);
    assert_eq!(reference.outcome, Outcome::Completed);
    assert_eq!(reference.tether_end_count, 7);
    let mut long = p.clone();
    long.solver.method = Method::ExpRk43;
    long.solver.rtol = 1e-4;
    long.solver.atol = 1e-6;
    let (s, _) = run_summary(&long, None);
    assert_eq!(s.outcome, Outcome::Completed);
    assert_eq!(s.tether_end_count, reference.tether_end_count);
    let rel = (s.total_impulse_n_s / reference.total_impulse_n_s - 1.0).abs();
    assert!(rel < 1e-4, "total impulse {rel:.1e} off the default's");
}

/// Five cases of the embedded nightly study (`studies/nightly.toml`, seed 20240601; case ids
/// 5088, 1244, 3243, 469, 885), as (ε [1/s], density scale, α₀ [rad], β₀ [rad], damping [Pa·s],
/// E [Pa]), read from its dataset. Each has an extreme or a latch between two probe points
/// of exprk43 at rtol 10⁻⁵: the tension dip after the axial switch (5088: 1.56 N, reported
/// 1.94 N before the dip search looked past a step's start; 1244: 1.67 N, reported 2.00 N),
/// load peaks while the brake holds (3243: 432.0 N, reported 425.4 N; 885: 420.9 N, reported
/// 419.2 N, where the parabola put the peak 0.06 s after the step it was in) and |β| grazing the
/// out-of-plane threshold by 2×10⁻⁵ rad for 10 s (469: the thruster fired 1,100 s late,
/// +26 % impulse, before the locator probed the vertex of a grazing parabola).
const NIGHTLY_EDGE_CASES: [(u32, [f64; 6]); 5] = [
    (
        5088,
        [
            1.2771316637865703e-4,
            0.7023715115222271,
            -0.046296665312398066,
            0.1213814140370695,
            70544813718.3819,
            62528226919.49215,
        ],
    ),
    (
        1244,
        [
            1.373864227728916e-4,
            1.998510016906681,
            -0.07628677020730282,
            0.11069326561247711,
            78315289557.77313,
            53181767260.735016,
        ],
    ),
    (
        3243,
        [
            1.315988849417696e-4,
            1.5129327729689597,
            -0.040317948824476854,
            0.1441549961175517,
            24392702296.400517,
            57874111295.999916,
        ],
    ),
    (
        469,
        [
            1.3541401794007858e-4,
            0.9918172846983075,
            -0.08085147946448012,
            0.10767879436877151,
            91912021552.02798,
            52098951064.23088,
        ],
    ),
    (
        885,
        [
            1.1855109969884857e-4,
            1.7113328963193424,
            -0.0701592866978928,
            0.16785938870783107,
            48129021947.510086,
            51069436912.45762,
        ],
    ),
];

#[test]
fn a_load_peak_just_before_a_step_end_is_found_from_the_next_step() {
    // Case 8 of `studies/threshold-sweep.toml` (seed 1982) run with `tether.modes = 4`, its
    // sampled values read from the dataset: the tension at the drum peaks at 284.852 N 35.0 s
    // into the run, 1.6 s before the end of a 16 s exprk43 step whose start, midpoint and end
    // (283.73, 284.29, 284.78 N) still rise; the next step falls from its start. Before the
    // search for a turn right after a step's start also looked a quarter of the earlier step
    // back (on the extrapolated dense output), the maximum was reported as 284.779 N.
    // Reference: dop853 at rtol 1e-11; tolerance 1e-4 relative, as above.
    let mut p = Params::paper_thrust();
    p.tether.modes = 4;
    p.thrusters.axial_tension_threshold_n = 1.0;
    p.thrusters.inplane_threshold_rad = -0.25;
    p.thrusters.outofplane_threshold_rad = 0.25;
    p.environment.density_scale = 0.8553206674238104;
    p.initial.alpha_rad = -0.049881795200750575;
    p.initial.beta_rad = 0.09090819798784691;
    p.tether.elastic_modulus_pa = 49688534862.96121;
    let default = simulate(&p, &RunOptions::default()).expect("valid case").0;
    let mut tight = p.clone();
    tight.solver.method = Method::Dop853;
    tight.solver.rtol = 1e-11;
    tight.solver.atol = 1e-13;
    let reference = simulate(&tight, &RunOptions::default())
        .expect("valid case")
        .0;
    let rel = (default.max_tension_n / reference.max_tension_n - 1.0).abs();
    assert!(
        rel < 1e-4,
        "max tension {} N against {} N",
        default.max_tension_n,
        reference.max_tension_n
    );
}

/// Six cases of `studies/robustness.toml` (seed 4211; case ids 174, 1455, 1606, 1732, 16,
/// 1047), as in
/// [`NIGHTLY_EDGE_CASES`], read from its dataset: extremes that the parabola through a step's
/// start, midpoint and end put short of the best so far, or that a step hid whole. 174: the
/// dip after the axial switch reaches 1.914 N, the parabola 2.001 N against the switch's
/// 2 N, reported 2.000 N; 1455: the second peak of the starting transient reaches 302.4 N,
/// the parabola 296.3 N against the first peak's 298.7 N, reported 298.7 N — before the
/// search ran wherever the parabola comes within the spread of the step's three values of
/// the best. 1606 and 1732 (E = 1.16 and 1.38×10¹¹ Pa): a starting-transient peak of
/// 263.26 N and 251.76 N inside a step longer than half the fastest mode's period, its three
/// values well below, reported 261.29 N and 250.09 N before such spans were scanned where
/// their modal tensions ring. 16 and 1047: restarts after which the modes ring, whose first
/// step must be estimated anew (docs/model.md §4, *The first step after a restart*); from
/// the step proposed before, 16 reported a 0.928 N dip after the axial switch as 1.282 N and
/// 1047 missed a bounce back to the tether's end after a release (impulse 5.3×10⁻⁴ off).
const ROBUSTNESS_EDGE_CASES: [(u32, [f64; 6]); 6] = [
    (
        174,
        [
            0.000127,
            4.219611042283941,
            -0.27672910669352857,
            0.10933626571204513,
            79281686997.27394,
            20064114725.682884,
        ],
    ),
    (
        1455,
        [
            0.0002,
            1.3247447245870718,
            -0.07546325565781442,
            0.23092156823258847,
            26273986411.979424,
            75217362872.79054,
        ],
    ),
    (
        1606,
        [
            0.0002,
            5.1440344788716175,
            -0.39773781669791786,
            0.23697461828123778,
            5862322932.807729,
            115693745065.94614,
        ],
    ),
    (
        1732,
        [
            0.0002,
            2.708727383229416,
            -0.4327685788972303,
            0.19480813283007592,
            61377824650.84456,
            137519687681.92456,
        ],
    ),
    (
        16,
        [
            0.000127,
            1.136568902374711,
            -0.2945667070103809,
            -0.36628979083616287,
            18789401842.514053,
            148385249038.69257,
        ],
    ),
    (
        1047,
        [
            0.0002,
            1.0554922937764788,
            0.19823563632089647,
            -0.11068615748081356,
            5218292278.00481,
            127084871598.05373,
        ],
    ),
];

#[test]
fn extremes_and_latches_between_probes_match_a_tight_reference() {
    // Reference: dop853 at rtol 1e-11, whose steps are short enough for every probe.
    // Tolerances: 1e-4 relative, the accuracy the default is chosen for (docs/model.md §7).
    for (id, point) in NIGHTLY_EDGE_CASES.into_iter().chain(ROBUSTNESS_EDGE_CASES) {
        let p = robustness_point(point);
        let with = |method, rtol: f64| {
            let mut q = p.clone();
            q.solver.method = method;
            q.solver.rtol = rtol;
            q.solver.atol = rtol / 100.0;
            simulate(&q, &RunOptions::default()).expect("valid case").0
        };
        let reference = with(Method::Dop853, 1e-11);
        let s = with(Method::ExpRk43, 1e-5);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let checks = [
            ("min tension", s.min_tension_n, reference.min_tension_n),
            ("max tension", s.max_tension_n, reference.max_tension_n),
            (
                "total impulse",
                s.total_impulse_n_s,
                reference.total_impulse_n_s,
            ),
            (
                "out-of-plane first fire",
                s.first_fire_outofplane_s.unwrap_or(f64::NAN),
                reference.first_fire_outofplane_s.unwrap_or(f64::NAN),
            ),
        ];
        for (what, got, want) in checks {
            // (A thruster that fires from t = 0 in both has no relative error.)
            assert!(
                got == want || rel(got, want) < 1e-4,
                "case {id}: {what} {got} against {want}"
            );
        }
    }
}
