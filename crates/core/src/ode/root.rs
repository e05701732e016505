//! Scalar root finder on a bracket: the Illinois variant of regula falsi, safeguarded so the
//! bracket always shrinks to the requested width. Used by the event driver to locate zero
//! crossings of event functions on the dense output.

/// Finds a zero crossing of `f` in the bracket between `a` (the "near" side, `f(a) = fa`) and
/// `b` (the "far" side, `f(b) = fb`), where `fa` and `fb` have opposite signs or `fb == 0`.
///
/// Returns a point on the FAR side of the crossing: `f` at the returned point has the sign of
/// `fb` or is zero, and the crossing lies within `t_tol` of it, between it and `a`. (For events
/// this means the event is already "past" at the returned time.) Works for `a < b` and `a > b`.
///
/// Method: Illinois false position (when the same endpoint survives twice in a row its function
/// value is halved), with the iterate kept at least `t_tol/4` inside the bracket and a
/// bisection step whenever the bracket failed to halve over three iterations. Terminates when
/// `|b - a| <= t_tol`, on an exact zero, or after 200 evaluations. If `fa == 0`, returns `a`;
/// if `fb == 0` returns `b`; if the signs do not differ, returns `b` unchanged.
pub fn illinois<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    t_tol: f64,
) -> f64 {
    if fb == 0.0 {
        return b;
    }
    if fa == 0.0 {
        return a;
    }
    if fa.signum() == fb.signum() || !fa.is_finite() || !fb.is_finite() {
        return b;
    }
    let tol = t_tol.max(0.0);
    // 0: none yet, -1: near side replaced last, +1: far side replaced last.
    let mut last_side = 0i32;
    let mut width_ref = (b - a).abs();
    let mut since_halving = 0;
    for _ in 0..200 {
        let w = (b - a).abs();
        if w <= tol {
            return b;
        }
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let mut c = if since_halving >= 3 {
            since_halving = 0;
            0.5 * (a + b)
        } else {
            b - fb * (b - a) / (fb - fa)
        };
        let margin = (0.25 * tol).min(0.25 * w);
        if !c.is_finite() {
            c = 0.5 * (a + b);
        }
        c = c.clamp(lo + margin, hi - margin);
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if !fc.is_finite() {
            // Cannot use the value: bisect towards the near side on the far side's behalf.
            b = c;
            continue;
        }
        if fc.signum() == fb.signum() {
            b = c;
            fb = fc;
            if last_side == 1 {
                fa *= 0.5;
            }
            last_side = 1;
        } else {
            a = c;
            fa = fc;
            if last_side == -1 {
                fb *= 0.5;
            }
            last_side = -1;
        }
        let w_new = (b - a).abs();
        if w_new <= 0.5 * width_ref {
            width_ref = w_new;
            since_halving = 0;
        } else {
            since_halving += 1;
        }
    }
    b
}

/// The vertex of the parabola through the three points `(t[j], g[j])` (times distinct, in
/// any order), as (time, value), if it opens upwards; None otherwise (or if not finite).
pub fn parabola_vertex(t: [f64; 3], g: [f64; 3]) -> Option<(f64, f64)> {
    let d01 = (g[1] - g[0]) / (t[1] - t[0]);
    let d12 = (g[2] - g[1]) / (t[2] - t[1]);
    let c = (d12 - d01) / (t[2] - t[0]);
    if c.is_nan() || c <= 0.0 {
        return None;
    }
    let tv = 0.5 * (t[0] + t[1]) - 0.5 * d01 / c;
    let gv = g[0] + d01 * (tv - t[0]) + c * (tv - t[0]) * (tv - t[1]);
    Some((tv, gv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_sqrt2_far_side_within_tol() {
        // Root of x^2 - 2 at sqrt(2); near side a = 0 (f < 0), far side b = 2 (f > 0).
        let mut evals = 0;
        let r = illinois(
            |x| {
                evals += 1;
                x * x - 2.0
            },
            0.0,
            -2.0,
            2.0,
            2.0,
            1e-12,
        );
        let exact = 2f64.sqrt();
        assert!(r >= exact && r - exact <= 1e-12, "{r}");
        // Illinois converges superlinearly; 40 evaluations is a generous bound (bisection
        // alone would need log2(2/1e-12) ~ 41).
        assert!(evals < 40, "{evals}");
    }

    #[test]
    fn reversed_bracket_and_falling_function() {
        // cos(x) falls through zero at pi/2; bracket given as a = 3 (f < 0), b = 1 (f > 0).
        let r = illinois(f64::cos, 3.0, 3f64.cos(), 1.0, 1f64.cos(), 1e-10);
        let exact = std::f64::consts::FRAC_PI_2;
        assert!(r <= exact && exact - r <= 1e-10, "{r}");
        assert!(r.cos() >= 0.0);
    }

    #[test]
    fn root_near_an_endpoint_and_flat_function() {
        // (x - 1e-11)^9 has a flat high-order zero near the left end, the worst case for
        // false position; the safeguards must still reach the tolerance.
        let g = |x: f64| (x - 1e-11).powi(9);
        let r = illinois(g, 0.0, g(0.0), 1.0, g(1.0), 1e-9);
        assert!(r >= 1e-11 && r - 1e-11 <= 1e-9, "{r}");
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(illinois(|x| x, 0.0, 0.0, 1.0, 1.0, 1e-9), 0.0);
        assert_eq!(illinois(|x| x, -1.0, -1.0, 0.0, 0.0, 1e-9), 0.0);
        // Same signs: no bracket, b returned unchanged.
        assert_eq!(illinois(|x| x, 1.0, 1.0, 2.0, 2.0, 1e-9), 2.0);
    }

    #[test]
    fn parabola_vertex_of_an_exact_quadratic() {
        // g = 2 (t - 1.5)^2 - 0.5 sampled at 0, 1, 4 (unequal spacing): vertex (1.5, -0.5).
        let g = |t: f64| 2.0 * (t - 1.5) * (t - 1.5) - 0.5;
        let (tv, gv) = parabola_vertex([0.0, 1.0, 4.0], [g(0.0), g(1.0), g(4.0)]).unwrap();
        assert!(
            (tv - 1.5).abs() < 1e-14 && (gv + 0.5).abs() < 1e-14,
            "{tv} {gv}"
        );
        assert_eq!(parabola_vertex([0.0, 1.0, 2.0], [0.0, 1.0, 0.0]), None);
    }
}
