"""Agreement test: the CVODE peer (sundials/sundials_peer.py — the numba port of the SciPy
peer's model, independent of tether-core, integrated by SUNDIALS CVODE BDF through
scikit-sundae at rtol 1e-7 with CVODE's root finding for the events) agrees with
`tether simulate` (its default exprk43, rtol 1e-5) on the paper presets: same outcome, and
retrieval/slack time and total impulse within REL. numba and scikit-sundae are pip wheels. About 15 s (numba
compilation, cached on disk after the first run).
"""
import os
import sys

import pytest

from peer_check import PRESETS, assert_agrees, have_tether, scipy_peer, tether_summary

pytest.importorskip("numba", reason="numba not installed (pip install numba)")
pytest.importorskip("sksundae", reason="scikit-sundae not installed (pip install scikit-sundae)")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "sundials"))
import sundials_peer  # noqa: E402

# Errors against tether DOP853 at rtol 1e-12 at this setting are below 5e-5 (compare_peers.py);
# tether's default itself is within 1e-5 of that reference.
REL = 1e-4


@pytest.fixture(scope="module", params=PRESETS)
def preset(request):
    if not have_tether():
        pytest.skip(f"no tether binary at {scipy_peer.tether_bin()} (cargo build --release -p tether-runner)")
    return request.param, scipy_peer.load_params(request.param, None, None), tether_summary(request.param)


def test_cvode_bdf_agrees_with_tether(preset):
    name, P, ref = preset
    peer = sundials_peer.simulate(P, "BDF", rtol=1e-7, atol=1e-9)
    assert peer["steps"] > 0 and peer["rhs_evals"] > peer["steps"]
    assert_agrees(f"{name} CVODE BDF", ref, peer, REL)
