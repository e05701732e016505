#!/usr/bin/env bash
# Installs and builds the compiled peers of benches/compare_peers.py (idempotent):
#   * target/peers-venv: numpy, scipy, numba, scikit-sundae (pip wheels) and numbalsoda, which
#     pip builds from source with gfortran (installed with apt-get if missing and running as root);
#   * target/peer/release/own and tether-rust-peer (benches/peers/rust-ode) and
#     tether-diffsol-peer (benches/peers/diffsol), release builds outside the workspace;
#   * target/release/tether.
# Progress on stderr. Usage: benches/peers/setup.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/peers-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check numpy scipy numba scikit-sundae pytest >&2
if ! "$venv/bin/python" -c "import numbalsoda" 2>/dev/null; then
    if ! command -v gfortran >/dev/null; then
        if [ "$(id -u)" = 0 ]; then
            apt-get install -y -qq gfortran >&2 || { apt-get update -qq >&2 && apt-get install -y -qq gfortran >&2; }
        else
            echo "setup.sh: numbalsoda needs gfortran (Debian package gfortran) to build" >&2
            exit 2
        fi
    fi
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check numbalsoda >&2
fi
cargo build --release -q -p tether-runner >&2
for crate in rust-ode diffsol; do
    (cd "benches/peers/$crate" && CARGO_TARGET_DIR=../../../target/peer cargo build --release -q) >&2
done
