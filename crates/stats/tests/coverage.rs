//! Simulated coverage of the mean intervals: the Student-t interval and the paired-difference
//! interval on normal and lognormal data at n = 16 and 64, 20 000 replications each with fixed
//! seeds, and the BCa interval on the skewed case for comparison.
//!
//! With 20 000 replications the Monte Carlo sd of a coverage near 0.95 is 0.0015, so the normal
//! cases' acceptance band [0.94, 0.96] fails a 1-point shortfall (0.94 is 6.5 sd below 0.95
//! while a correct interval falls below it with probability < 1e-9). For lognormal data
//! (σ = 1, skewness 6.2) the t interval undercovers at small n — the known behaviour this test
//! documents: it must land in the stated band, below nominal.

use tether_stats::means::{bca_mean, paired_difference, student_t};
use tether_stats::rng::SplitMix64;

const REPS: usize = 20_000;

fn coverage(n: usize, seed: u64, draw: impl Fn(&mut SplitMix64) -> f64, truth: f64) -> f64 {
    let mut g = SplitMix64::new(seed);
    let mut x = vec![0.0; n];
    let mut hits = 0;
    for _ in 0..REPS {
        for v in x.iter_mut() {
            *v = draw(&mut g);
        }
        let e = student_t(&x, 0.95).unwrap();
        if e.lower <= truth && truth <= e.upper {
            hits += 1;
        }
    }
    hits as f64 / REPS as f64
}

#[test]
fn t_interval_covers_normal_data_at_nominal() {
    for (n, seed) in [(16, 1), (64, 2)] {
        let c = coverage(n, seed, |g| 3.0 + 2.0 * g.normal(), 3.0);
        assert!((0.94..=0.96).contains(&c), "n {n}: coverage {c}");
    }
}

#[test]
fn t_interval_undercovers_lognormal_data_at_small_n() {
    // Mean of lognormal(0, 1) is e^{1/2}. Expectation (literature and this simulation): about
    // 0.88–0.90 at n = 16, 0.91–0.93 at n = 64 — below nominal; the band below pins it.
    let truth = 0.5_f64.exp();
    let c16 = coverage(16, 3, |g| g.normal().exp(), truth);
    let c64 = coverage(64, 4, |g| g.normal().exp(), truth);
    assert!((0.86..=0.92).contains(&c16), "n 16: {c16}");
    assert!((0.89..=0.94).contains(&c64), "n 64: {c64}");
    assert!(c16 < c64 && c64 < 0.95);
}

#[test]
fn paired_interval_covers_correlated_normal_pairs() {
    // Pairs with a shared component (correlation 0.8): a = z + e₁, b = z + e₂ + 0.3.
    for (n, seed) in [(16usize, 5u64), (64, 6)] {
        let mut g = SplitMix64::new(seed);
        let mut hits = 0;
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..REPS {
            for i in 0..n {
                let z = 2.0 * g.normal();
                a[i] = z + g.normal();
                b[i] = z + g.normal() + 0.3;
            }
            let d = paired_difference(&a, &b, 0.95).unwrap().difference;
            if d.lower <= -0.3 && -0.3 <= d.upper {
                hits += 1;
            }
        }
        let c = hits as f64 / REPS as f64;
        assert!((0.94..=0.96).contains(&c), "n {n}: coverage {c}");
    }
}

#[test]
fn paired_interval_on_lognormal_pairs_and_bca_comparison() {
    // Paired lognormal outputs: a = e^{z+e₁}, b = e^{z+e₂}·1.2, true mean difference
    // e^{(1+0.25)/2}(1 − 1.2) with Var z = 1, Var e = 0.25. The differences are heavy-tailed but
    // nearly symmetric, and the t interval stays close to nominal (measured 0.941). BCa
    // (2000 resamples; 2000 replications, sd 0.009) is markedly worse at n = 16 (measured
    // 0.82): a bootstrap interval has no small-sample t factor and uses the (n − 1)/n variance,
    // so it is too narrow at small n — docs/statistics.md therefore recommends t below n ≈ 30.
    let n = 16;
    let truth = (0.625_f64).exp() * (1.0 - 1.2);
    let mut g = SplitMix64::new(7);
    let (mut t_hits, mut bca_hits) = (0, 0);
    let reps_bca = 2000;
    let mut a = vec![0.0; n];
    let mut b = vec![0.0; n];
    for r in 0..REPS {
        for i in 0..n {
            let z = g.normal();
            a[i] = (z + 0.5 * g.normal()).exp();
            b[i] = (z + 0.5 * g.normal()).exp() * 1.2;
        }
        let t = paired_difference(&a, &b, 0.95).unwrap().difference;
        if t.lower <= truth && truth <= t.upper {
            t_hits += 1;
        }
        if r < reps_bca {
            let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
            let e = bca_mean(&d, 0.95, 2000, r as u64).unwrap();
            if e.lower <= truth && truth <= e.upper {
                bca_hits += 1;
            }
        }
    }
    let ct = t_hits as f64 / REPS as f64;
    let cb = bca_hits as f64 / reps_bca as f64;
    eprintln!("paired lognormal n=16: t coverage {ct}, BCa coverage {cb}");
    assert!((0.93..=0.955).contains(&ct), "t {ct}");
    assert!((0.78..=0.87).contains(&cb), "bca {cb}");
    assert!(cb < ct);
}

#[test]
fn bca_coverage_on_lognormal_means() {
    // BCa on lognormal(0, 1) means at n = 64 (2000 replications, sd 0.006; 2000 resamples
    // each). BCa is second-order accurate in theory, but for σ = 1 lognormal data at n = 64
    // it measures the same as t here (both 0.914): skewness this strong needs n in the
    // hundreds for either. The test pins that both undercover by a few points, not more.
    let truth = 0.5_f64.exp();
    let mut g = SplitMix64::new(8);
    let mut x = vec![0.0; 64];
    let (mut hits_b, mut hits_t) = (0, 0);
    let reps = 2000;
    for r in 0..reps {
        for v in x.iter_mut() {
            *v = g.normal().exp();
        }
        let b = bca_mean(&x, 0.95, 2000, 1000 + r as u64).unwrap();
        let t = student_t(&x, 0.95).unwrap();
        hits_b += usize::from(b.lower <= truth && truth <= b.upper);
        hits_t += usize::from(t.lower <= truth && truth <= t.upper);
    }
    let (cb, ct) = (hits_b as f64 / reps as f64, hits_t as f64 / reps as f64);
    eprintln!("lognormal n=64: BCa {cb}, t {ct}");
    assert!((0.89..=0.94).contains(&cb), "bca {cb}");
    assert!((0.89..=0.94).contains(&ct), "t {ct}");
}
