"""Cross-implementation test: the SciPy peer (scipy_peer.py, LSODA) and `tether` agree on the
paper presets' retrieval time, slack time and total impulse within 0.1 %.

Both read the same parameters (`tether config --preset NAME`); tether's numbers come from
`tether simulate --preset NAME --json`. Run (needs numpy, scipy, pytest and a release build):

    cargo build --release -p tether-runner
    python3 -m pytest -q benches/peers/test_scipy_peer.py

`TETHER_BIN` overrides the binary (default target/release/tether). About 30 s.
"""
import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import scipy_peer  # noqa: E402

PRESETS = ["paper-thrust", "paper-tension-only", "paper-fast"]
REL = 1e-3


def tether(*args):
    return subprocess.run(
        [scipy_peer.tether_bin(), *args], check=True, capture_output=True, text=True
    ).stdout


@pytest.fixture(scope="module", params=PRESETS)
def pair(request):
    name = request.param
    if not os.path.exists(scipy_peer.tether_bin()):
        pytest.skip(f"no tether binary at {scipy_peer.tether_bin()} (cargo build --release -p tether-runner)")
    P = scipy_peer.load_params(name, None, None)
    ref = json.loads(tether("simulate", "--preset", name, "--json"))
    peer = scipy_peer.simulate(P, method="LSODA", rtol=1e-6, atol=1e-8)
    return name, ref, peer


def close(a, b, rel=REL, abs_floor=0.0):
    return abs(a - b) <= rel * max(abs(a), abs(b)) + abs_floor


def test_same_outcome_and_times(pair):
    name, ref, peer = pair
    assert peer["outcome"] == ref["outcome"], (name, peer["outcome"], ref["outcome"])
    for key in ["retrieval_time_s", "slack_time_s", "end_time_s"]:
        a, b = ref.get(key), peer.get(key)
        assert (a is None) == (b is None), (name, key, a, b)
        if a is not None:
            assert close(a, b), f"{name} {key}: tether {a} vs scipy {b} ({(b - a) / a:.2e})"


def test_same_impulse(pair):
    name, ref, peer = pair
    a, b = ref["total_impulse_n_s"], peer["total_impulse_n_s"]
    # Tension-only has no impulse at all: both exactly 0.
    assert close(a, b, abs_floor=1e-9), f"{name} impulse: tether {a} vs scipy {b}"
