"""Shared helpers of the peer agreement tests (test_*_peer.py): tether's own summary of a
preset from the CLI, and the comparison of a peer's summary with it."""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import scipy_peer  # noqa: E402

PRESETS = ["paper-thrust", "paper-tension-only", "paper-fast"]


def tether_summary(preset):
    """`tether simulate --preset PRESET --json` (tether's default solver: exprk43, rtol 1e-5)."""
    out = subprocess.run([scipy_peer.tether_bin(), "simulate", "--preset", preset, "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def have_tether():
    return os.path.exists(scipy_peer.tether_bin())


def close(a, b, rel, abs_floor=0.0):
    return abs(a - b) <= rel * max(abs(a), abs(b)) + abs_floor


def assert_agrees(name, ref, peer, rel):
    """Same outcome; retrieval, slack and end times and total impulse within `rel`."""
    assert peer["outcome"] == ref["outcome"], (name, peer["outcome"], ref["outcome"])
    for key in ["retrieval_time_s", "slack_time_s", "end_time_s"]:
        a, b = ref.get(key), peer.get(key)
        assert (a is None) == (b is None), (name, key, a, b)
        if a is not None:
            assert close(a, b, rel), f"{name} {key}: tether {a} vs peer {b} ({(b - a) / a:.2e})"
    a, b = ref["total_impulse_n_s"], peer["total_impulse_n_s"]
    # Tension-only has no impulse at all: both exactly 0 (floor 1e-9 N s).
    assert close(a, b, rel, abs_floor=1e-9), f"{name} impulse: tether {a} vs peer {b}"
