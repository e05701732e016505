"""Agreement test: the diffsol peer (diffsol/ — tether-core's own right-hand side driven by the
diffsol crate's BDF and ESDIRK3(4) at rtol 1e-7, with diffsol's root finding for the events)
agrees with `tether simulate` (its default exprk43, rtol 1e-5) on the paper presets: same outcome,
and retrieval/slack time and total impulse within REL. This checks the solver and the event and
restart logic of the peer, not the model (which is tether's own).

Opt-in: the peer is a separate release build of diffsol and its dependencies (several minutes
on two cores), so the test is skipped unless the binary exists — at $DIFFSOL_PEER_BIN or
target/peer/release/tether-diffsol-peer (benches/peers/setup.sh builds it). Under a second.
"""
import json
import os
import subprocess

import pytest

from peer_check import PRESETS, assert_agrees, have_tether, scipy_peer, tether_summary

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PEER = os.environ.get("DIFFSOL_PEER_BIN", os.path.join(ROOT, "target", "peer", "release", "tether-diffsol-peer"))
# Errors against tether DOP853 at rtol 1e-12 at this setting are below 5e-5 (compare_peers.py);
# tether's default itself is within 1e-5 of that reference.
REL = 1e-4


def diffsol(*args):
    out = subprocess.run([PEER, *args], capture_output=True, text=True)
    return out.returncode, out.stdout, out.stderr


@pytest.fixture(scope="module", params=PRESETS)
def preset(request):
    if not os.path.exists(PEER):
        pytest.skip(f"no diffsol peer at {PEER} (benches/peers/setup.sh builds it)")
    if not have_tether():
        pytest.skip(f"no tether binary at {scipy_peer.tether_bin()} (cargo build --release -p tether-runner)")
    return request.param, tether_summary(request.param)


@pytest.mark.parametrize("method", ["bdf", "esdirk34"])
def test_diffsol_agrees_with_tether(preset, method):
    name, ref = preset
    code, out, err = diffsol("--preset", name, "--method", method, "--rtol", "1e-7", "--atol", "1e-9", "--reps", "1")
    assert code == 0, err
    peer = json.loads(out)
    assert peer["error"] is None and peer["steps"] > 0 and peer["rhs_evals"] > peer["steps"]
    assert_agrees(f"{name} diffsol {method}", ref, peer, REL)


def test_diffsol_peer_refuses_bad_arguments():
    if not os.path.exists(PEER):
        pytest.skip(f"no diffsol peer at {PEER}")
    for args in (["--method", "rk4"], ["--rtol", "x"], ["--preset", "nope"], ["--rtol"]):
        code, out, err = diffsol(*args)
        assert code == 2 and out == "" and "tether-diffsol-peer:" in err, (args, code, err)
