#!/usr/bin/env bash
# One command for the side-by-side benchmark of issue 5: builds tether and the Rust-crate peer,
# installs NumPy/SciPy if missing, then runs benches/compare.py, which prints the Markdown table
# (committed in results/bench/README.md).
#   benches/compare.sh [--quick] [--skip-scipy] > results/bench/table.md
set -euo pipefail
cd "$(dirname "$0")/.."
if ! python3 -c "import numpy, scipy" 2>/dev/null; then
    python3 -m pip install --quiet numpy scipy >&2
fi
cargo build --release -q -p tether-runner >&2
(cd benches/peers/rust-ode && CARGO_TARGET_DIR=../../../target/peer cargo build --release -q) >&2
python3 benches/compare.py "$@"
# Compiled peers (numba + numbalsoda/CVODE, diffsol): built and installed by setup.sh.
benches/peers/setup.sh >&2
target/peers-venv/bin/python benches/compare_peers.py $( [[ " $* " == *" --quick "* ]] && echo --quick )
