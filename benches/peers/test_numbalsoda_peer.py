"""Agreement test: the numbalsoda peer (numbalsoda-peer/numbalsoda_peer.py — the numba port of the
SciPy peer's model, an implementation independent of tether-core, integrated by numbalsoda's
LSODA and DOP853 at rtol 1e-7 with events on a 20 s grid refined to 1e-6 s) agrees with
`tether simulate` (its default exprk43, rtol 1e-5) on the paper presets: same outcome, and
retrieval/slack time and total impulse within REL.

Opt-in: numbalsoda has no wheel here and builds from source with gfortran (about 40 s plus the
apt package), so the test is skipped when it is not installed; benches/peers/setup.sh installs
it. About 20 s (numba compilation of the driver), then well under a second a run.
"""
import pytest

from peer_check import PRESETS, assert_agrees, have_tether, scipy_peer, tether_summary

pytest.importorskip("numba", reason="numba not installed (pip install numba)")
pytest.importorskip("numbalsoda", reason="numbalsoda not installed: it builds from source with "
                    "gfortran (Debian package); benches/peers/setup.sh installs both")
import os, sys  # noqa: E401,E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "numbalsoda-peer"))
import numbalsoda_peer  # noqa: E402

# Errors against tether DOP853 at rtol 1e-12 at these settings are below 5e-5 (compare_peers.py);
# tether's default itself is within 1e-5 of that reference.
REL = 1e-4


@pytest.fixture(scope="module", params=PRESETS)
def preset(request):
    if not have_tether():
        pytest.skip(f"no tether binary at {scipy_peer.tether_bin()} (cargo build --release -p tether-runner)")
    return request.param, scipy_peer.load_params(request.param, None, None), tether_summary(request.param)


@pytest.mark.parametrize("method", ["LSODA", "DOP853"])
def test_numbalsoda_agrees_with_tether(preset, method):
    name, P, ref = preset
    peer = numbalsoda_peer.simulate(P, method, rtol=1e-7, atol=1e-9)
    assert peer["rhs_evals"] > 0
    assert_agrees(f"{name} {method}", ref, peer, REL)
