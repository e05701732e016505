//! Physics verification of the dynamics crate against results known independently of the model:
//! libration periods of the gravity-gradient pendulum, the first longitudinal mode of the
//! fixed–free bar with tip mass, the Jacobi integral of the orbiting frame, the quasi-steady
//! in-plane angle of a slow retrieval, and convergence in ν and tolerance of the paper cases.

use tether_core::ode::{AnyStepper, Stepper, StepperOptions, Tolerances};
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
