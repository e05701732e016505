//! Sobol indices on test functions with analytic indices: Ishigami (a = 7, b = 0.1; Ishigami &
//! Homma 1990; Saltelli et al. 2008 §4.9) and the Sobol g-function with
//! a = [0, 1, 4.5, 9, 99, 99] (Saltelli & Sobol' 1995), from plain Monte Carlo base matrices
//! (SplitMix64) through `saltelli_layout` and `sobol_indices`.
//!
//! Acceptance: every analytic index lies within 3.3 bootstrap sd of its estimate (the 99.9 %
//! normal interval; with 24 indices a correct estimator fails this with probability ≈ 2 %, and
//! the seeds are fixed, so the test is deterministic), and the bootstrap sd is small enough
//! (< 0.03) that a wrong estimator cannot hide behind a wide interval.

use std::f64::consts::PI;
use tether_stats::rng::SplitMix64;
use tether_stats::sensitivity::{saltelli_layout, sobol_indices};

fn run(
    n: usize,
    k: usize,
    seed: u64,
    f: impl Fn(&[f64]) -> f64,
) -> Vec<tether_stats::sensitivity::SobolIndex> {
    let mut g = SplitMix64::new(seed);
    let base: Vec<f64> = (0..n * 2 * k).map(|_| g.uniform()).collect();
    let rows = saltelli_layout(&base, n, k).unwrap();
    let y: Vec<f64> = rows.chunks(k).map(&f).collect();
    sobol_indices(&y, k, 0.999, 500, seed + 1).unwrap()
}

fn check(name: &str, got: &[tether_stats::sensitivity::SobolIndex], s1: &[f64], st: &[f64]) {
    for (i, idx) in got.iter().enumerate() {
        eprintln!(
            "{name} x{i}: S1 {:.4} ± {:.4} (true {:.4}), ST {:.4} ± {:.4} (true {:.4})",
            idx.first_order.estimate,
            idx.first_order_sd,
            s1[i],
            idx.total.estimate,
            idx.total_sd,
            st[i]
        );
        for (e, sd, truth) in [
            (idx.first_order, idx.first_order_sd, s1[i]),
            (idx.total, idx.total_sd, st[i]),
        ] {
            assert!(sd < 0.03, "{name} x{i}: sd {sd}");
            assert!(
                e.lower <= truth && truth <= e.upper,
                "{name} x{i}: {e:?} vs {truth}"
            );
        }
    }
}

#[test]
fn ishigami_indices_are_recovered() {
    let (a, b) = (7.0, 0.1);
    // V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2; V₁ = ½(1 + bπ⁴/5)²; V₂ = a²/8; V₁₃ = 8b²π⁸/225.
    let pi4 = PI.powi(4);
    let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi4 * pi4 / 18.0 + 0.5;
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * pi4 * pi4 / 225.0;
    let s1 = [v1 / v, v2 / v, 0.0];
    let st = [(v1 + v13) / v, v2 / v, v13 / v];
    // Published values (Saltelli et al. 2008): S1 = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424,
    // 0.2437.
    assert!((s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4);
    let got = run(1 << 13, 3, 11, |x| {
        let (x1, x2, x3) = (
            PI * (2.0 * x[0] - 1.0),
            PI * (2.0 * x[1] - 1.0),
            PI * (2.0 * x[2] - 1.0),
        );
        x1.sin() + a * x2.sin().powi(2) + b * x3.powi(4) * x1.sin()
    });
    check("ishigami", &got, &s1, &st);
}

#[test]
fn g_function_indices_are_recovered() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0];
    // Vᵢ = 1/(3(1 + aᵢ)²); V = Π(1 + Vᵢ) − 1; S1ᵢ = Vᵢ/V; STᵢ = Vᵢ Π_{j≠i}(1 + Vⱼ)/V.
    let vi: Vec<f64> = a
        .iter()
        .map(|ai| 1.0 / (3.0 * (1.0 + ai) * (1.0 + ai)))
        .collect();
    let prod: f64 = vi.iter().map(|v| 1.0 + v).product();
    let v = prod - 1.0;
    let s1: Vec<f64> = vi.iter().map(|x| x / v).collect();
    let st: Vec<f64> = vi.iter().map(|x| x * prod / (1.0 + x) / v).collect();
    let got = run(1 << 14, 6, 21, |x| {
        x.iter()
            .zip(&a)
            .map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
            .product()
    });
    check("g-function", &got, &s1, &st);
}
