"""tether-stats against SciPy and SALib on the same numbers.

Builds ``tether-stats-probe`` (``cargo build --profile ci -p tether-stats``; or uses
``$TETHER_STATS_PROBE``), sends it JSON requests and compares its answers with the reference
implementations: ``binomtest(...).proportion_ci('wilson' | 'exact')``, ``t.ppf``,
``ttest_1samp``/``ttest_rel``/``ttest_ind(equal_var=False)``, ``ks_2samp``, ``anderson_ksamp``,
``spearmanr``, ``bootstrap(method='BCa')`` (within Monte Carlo noise), ``binom`` for the exact
order-statistic coverage, and SALib's ``sobol.sample``/``sobol.analyze`` (layout identical,
indices within SALib's own bootstrap interval).
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import warnings

import numpy as np
import pytest
from scipy import stats

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def probe():
    path = os.environ.get("TETHER_STATS_PROBE")
    if not path:
        subprocess.run(
            ["cargo", "build", "--profile", "ci", "-p", "tether-stats"], cwd=ROOT, check=True
        )
        path = str(ROOT / "target" / "ci" / "tether-stats-probe")

    def call(*requests):
        out = subprocess.run(
            [path], input=json.dumps(list(requests)), capture_output=True, text=True, check=True
        )
        results = json.loads(out.stdout)
        for r in results:
            assert "ok" in r, r
        return [r["ok"] for r in results]

    call.path = path
    return call


def test_probe_refuses_bad_input_with_exit_code_2(probe):
    for bad in ("not json", '[{"op": "wilson", "k": 1}]', '[{"op": "nope"}]'):
        out = subprocess.run([probe.path], input=bad, capture_output=True, text=True)
        assert out.returncode == 2 and "expected a JSON array of requests" in out.stderr
        assert out.stdout == ""
    # Well-formed but invalid arguments are per-request errors naming the problem.
    out = subprocess.run(
        [probe.path], input='[{"op": "wilson", "k": 5, "n": 3, "confidence": 0.95}]',
        capture_output=True, text=True, check=True,
    )
    assert json.loads(out.stdout) == [{"error": "wilson: 5 events out of 3 trials"}]


def lists(*arrays):
    return [np.asarray(a, dtype=float).tolist() for a in arrays]


def test_wilson_and_clopper_pearson_match_binomtest(probe):
    cases = [(0, 1), (0, 14), (1, 14), (7, 20), (20, 20), (81, 263), (3, 300), (299, 300)]
    for conf in (0.9, 0.95, 0.99):
        reqs = []
        for k, n in cases:
            reqs.append({"op": "wilson", "k": k, "n": n, "confidence": conf})
            reqs.append({"op": "clopper_pearson", "k": k, "n": n, "confidence": conf})
        got = probe(*reqs)
        for i, (k, n) in enumerate(cases):
            w = stats.binomtest(k, n).proportion_ci(conf, method="wilson")
            e = stats.binomtest(k, n).proportion_ci(conf, method="exact")
            assert got[2 * i]["lower"] == pytest.approx(w.low, abs=1e-13)
            assert got[2 * i]["upper"] == pytest.approx(w.high, abs=1e-13)
            assert got[2 * i + 1]["lower"] == pytest.approx(e.low, abs=1e-10)
            assert got[2 * i + 1]["upper"] == pytest.approx(e.high, abs=1e-10)
            if k == 0:
                assert got[2 * i]["lower"] == 0.0 and got[2 * i + 1]["lower"] == 0.0
            if k == n:
                assert got[2 * i]["upper"] == 1.0 and got[2 * i + 1]["upper"] == 1.0


def test_one_sided_bounds_match_binomtest_greater_less(probe):
    # SciPy's one-sided intervals: alternative="less" gives [0, upper].
    got = probe(
        {"op": "upper_bound", "k": 0, "n": 14, "confidence": 0.975, "exact": False},
        {"op": "upper_bound", "k": 2, "n": 40, "confidence": 0.95, "exact": True},
        {"op": "upper_bound", "k": 2, "n": 40, "confidence": 0.95, "exact": False},
    )
    w = stats.binomtest(0, 14, alternative="less").proportion_ci(0.975, method="wilson")
    e = stats.binomtest(2, 40, alternative="less").proportion_ci(0.95, method="exact")
    w2 = stats.binomtest(2, 40, alternative="less").proportion_ci(0.95, method="wilson")
    assert got[0]["upper"] == pytest.approx(w.high, abs=1e-13)
    assert got[0]["upper"] == pytest.approx(0.2153, abs=5e-5)
    assert got[1]["upper"] == pytest.approx(e.high, abs=1e-10)
    assert got[2]["upper"] == pytest.approx(w2.high, abs=1e-13)


def test_tests_for_proportions_match_scipy(probe):
    table = {"both": 30, "only_a": 3, "only_b": 11, "neither": 6}
    got = probe(
        {"op": "score_test", "k1": 56, "n1": 70, "k2": 48, "n2": 80},
        {"op": "mcnemar", "table": table},
    )
    chi2, p, _, _ = stats.chi2_contingency([[56, 14], [48, 32]], correction=False)
    assert got[0]["statistic"] ** 2 == pytest.approx(chi2, rel=1e-12)
    assert got[0]["p_value"] == pytest.approx(p, rel=1e-10)
    assert got[1]["p_value"] == pytest.approx(stats.binomtest(3, 14, 0.5).pvalue, rel=1e-12)


def test_t_quantile_matches_t_ppf(probe):
    grid = [(p, df) for p in (0.6, 0.9, 0.975, 0.995, 0.9995) for df in (1, 2.5, 9, 15, 63, 1e4)]
    got = probe(*[{"op": "t_quantile", "p": p, "df": df} for p, df in grid])
    for (p, df), q in zip(grid, got):
        assert q == pytest.approx(stats.t.ppf(p, df), rel=1e-10), (p, df)


def test_mean_intervals_and_tests_match_scipy(probe):
    rng = np.random.default_rng(5)
    x = rng.lognormal(size=23)
    y = rng.normal(2.0, 3.0, size=31)
    a = rng.normal(size=16)
    b = a + rng.normal(0.2, 0.5, size=16)
    t1, w, pr = probe(
        {"op": "student_t", "x": x.tolist(), "confidence": 0.9},
        {"op": "welch", "x": x.tolist(), "y": y.tolist(), "confidence": 0.95},
        {"op": "paired", "a": a.tolist(), "b": b.tolist(), "confidence": 0.95},
    )
    ci = stats.ttest_1samp(x, 0).confidence_interval(0.9)
    assert (t1["lower"], t1["upper"]) == pytest.approx((ci.low, ci.high), rel=1e-11)
    ref = stats.ttest_ind(x, y, equal_var=False)
    ci = ref.confidence_interval(0.95)
    assert w["test"]["statistic"] == pytest.approx(ref.statistic, rel=1e-11)
    assert w["test"]["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)
    assert w["df"] == pytest.approx(ref.df, rel=1e-12)
    d = w["difference"]
    assert (d["lower"], d["upper"]) == pytest.approx((ci.low, ci.high), rel=1e-10)
    ref = stats.ttest_rel(a, b)
    ci = ref.confidence_interval(0.95)
    assert pr["test"]["statistic"] == pytest.approx(ref.statistic, rel=1e-11)
    assert pr["test"]["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)
    d = pr["difference"]
    assert (d["lower"], d["upper"]) == pytest.approx((ci.low, ci.high), rel=1e-10)


def test_bca_matches_scipy_bootstrap_within_monte_carlo_noise(probe):
    # Both are random with B = 20000 resamples; SciPy's ends over 6 seeds give their Monte
    # Carlo spread, and ours must fall within 4 spreads (plus 0.5 % of the width) of their mean.
    rng = np.random.default_rng(9)
    x = rng.lognormal(0.0, 1.0, size=40)
    (ours,) = probe(
        {"op": "bca_mean", "x": x.tolist(), "confidence": 0.95, "resamples": 20000, "seed": 1}
    )
    ends = np.array(
        [
            [
                r.confidence_interval.low,
                r.confidence_interval.high,
            ]
            for r in (
                stats.bootstrap((x,), np.mean, n_resamples=20000, method="BCa", rng=s)
                for s in range(6)
            )
        ]
    )
    mean, spread = ends.mean(axis=0), ends.std(axis=0, ddof=1)
    width = mean[1] - mean[0]
    for got, m, s in zip((ours["lower"], ours["upper"]), mean, spread):
        assert abs(got - m) <= 4 * s + 0.005 * width, (got, m, s)


def test_quantiles_and_exact_order_statistic_coverage(probe):
    rng = np.random.default_rng(2)
    reqs, keys = [], []
    for n in (5, 16, 35, 59, 72, 200):
        x = rng.normal(size=n)
        for p in (0.05, 0.5, 0.95):
            reqs.append({"op": "sample_quantile", "x": x.tolist(), "p": p})
            reqs.append({"op": "quantile_interval", "x": x.tolist(), "p": p, "confidence": 0.95})
            keys.append((x, p))
    got = probe(*reqs)
    for i, (x, p) in enumerate(keys):
        n = len(x)
        assert got[2 * i] == pytest.approx(np.quantile(x, p, method="linear"), rel=1e-14)
        q = got[2 * i + 1]
        widest = 1 - p**n - (1 - p) ** n
        if q["interval"] is None:
            assert widest < 0.95 and q["min_n"] > n
        else:
            iv = q["interval"]
            cover = stats.binom.cdf(iv["upper_rank"] - 1, n, p) - stats.binom.cdf(
                iv["lower_rank"] - 1, n, p
            )
            assert cover >= 0.95 and iv["coverage"] == pytest.approx(cover, abs=1e-12)
            xs = np.sort(x)
            assert iv["lower"] == xs[iv["lower_rank"] - 1] and iv["upper"] == xs[iv["upper_rank"] - 1]


def test_ks_2samp_matches_scipy(probe):
    rng = np.random.default_rng(3)
    pairs = [
        (rng.normal(size=20), rng.normal(0.5, size=20)),
        (rng.normal(size=37), rng.normal(0.2, 1.5, size=53)),
        (np.round(rng.normal(size=300), 1), np.round(rng.normal(0.1, size=250), 1)),  # ties
        (rng.exponential(size=1000), rng.exponential(1.1, size=800)),
    ]
    got = probe(*[{"op": "ks_2samp", "x": x.tolist(), "y": y.tolist()} for x, y in pairs])
    for (x, y), g in zip(pairs, got):
        ref = stats.ks_2samp(x, y, method="exact")
        assert g["method"] == "ks_2samp_exact"
        assert g["statistic"] == pytest.approx(ref.statistic, abs=1e-15)
        assert g["p_value"] == pytest.approx(ref.pvalue, rel=1e-7, abs=1e-14)
    # Above 10 000 per sample both switch to the asymptotic distribution; SciPy's kstwo(round(m))
    # and our Stephens-corrected Kolmogorov limit differ at O(1/√m): about 1 % of p here.
    x, y = rng.normal(size=12000), rng.normal(0.03, size=11000)
    (g,) = probe({"op": "ks_2samp", "x": x.tolist(), "y": y.tolist()})
    ref = stats.ks_2samp(x, y)
    assert g["method"] == "ks_2samp_asymptotic"
    assert g["statistic"] == pytest.approx(ref.statistic, abs=1e-15)
    assert g["p_value"] == pytest.approx(ref.pvalue, rel=2e-2)


def test_anderson_ksamp_matches_scipy(probe):
    rng = np.random.default_rng(4)
    sets = [
        [rng.normal(size=50), rng.normal(0.5, size=30)],
        [np.round(rng.normal(size=40), 1), np.round(rng.normal(size=45), 1),
         np.round(rng.normal(0.3, size=35), 1)],
        [rng.normal(size=60), rng.normal(size=70)],
    ]
    for samples in sets:
        for midrank in (True, False):
            (g,) = probe(
                {"op": "anderson_ksamp", "samples": lists(*samples), "midrank": midrank}
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ref = stats.anderson_ksamp(samples, midrank=midrank)
            assert g["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
            assert g["critical_values"] == pytest.approx(list(ref.critical_values), rel=1e-12)
            assert g["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)


def test_spearman_matches_spearmanr(probe):
    rng = np.random.default_rng(6)
    x = rng.normal(size=80)
    y = np.round(x + rng.normal(size=80), 1)  # ties in y
    (g,) = probe({"op": "spearman", "x": x.tolist(), "y": y.tolist(), "confidence": 0.95})
    ref = stats.spearmanr(x, y)
    c = g["coefficient"]
    assert c["estimate"] == pytest.approx(ref.statistic, rel=1e-13)
    assert g["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)
    # Fisher z with Bonett-Wright standard error, recomputed here.
    se = np.sqrt((1 + ref.statistic**2 / 2) / (80 - 3))
    z = np.arctanh(ref.statistic)
    assert c["lower"] == pytest.approx(np.tanh(z - 1.959963984540054 * se), rel=1e-12)


def _ishigami(x):
    a, b = 7.0, 0.1
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_layout_and_indices_match_salib(probe):
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    k, n = 3, 2**12
    unit = {"num_vars": k, "names": ["x1", "x2", "x3"], "bounds": [[0.0, 1.0]] * k}
    rows = sobol_sample.sample(unit, n, calc_second_order=False, seed=7)
    # Our layout from SALib's own A and B reproduces its rows exactly.
    base = np.hstack([rows[0 :: k + 2], rows[k + 1 :: k + 2]])
    (layout,) = probe({"op": "saltelli_layout", "base": base.ravel().tolist(), "n": n, "k": k})
    assert np.array_equal(np.asarray(layout).reshape(-1, k), rows)
    # Same rows, same outputs: indices within SALib's bootstrap interval.
    y = _ishigami(np.pi * (2 * rows - 1))
    ref = sobol_analyze.analyze(unit, y, calc_second_order=False, num_resamples=1000, seed=3)
    (got,) = probe(
        {"op": "sobol", "y": y.tolist(), "k": k, "confidence": 0.95, "resamples": 1000, "seed": 3}
    )
    for i, idx in enumerate(got):
        assert abs(idx["first_order"]["estimate"] - ref["S1"][i]) <= ref["S1_conf"][i]
        assert abs(idx["total"]["estimate"] - ref["ST"][i]) <= ref["ST_conf"][i]
        # The point estimators are the same formulas on the same standardised outputs.
        assert idx["first_order"]["estimate"] == pytest.approx(ref["S1"][i], abs=1e-12)
        assert idx["total"]["estimate"] == pytest.approx(ref["ST"][i], abs=1e-12)
        # The bootstrap half-widths agree within resampling noise (1000 resamples: ~5 %).
        half = idx["first_order"]["upper"] - idx["first_order"]["estimate"]
        assert half == pytest.approx(ref["S1_conf"][i], rel=0.15)
