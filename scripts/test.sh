#!/usr/bin/env bash
# The project's one test command (README, .ci/run): installs what the tests need and runs every
# test — the Rust unit, physics, paper and CLI tests, the Python dataset-reader and SciPy-peer
# tests against the real libraries, the study report in headless Chromium, a smoke run of the
# benches so they cannot rot, and (as root) study job arrays on a real single-node Slurm cluster.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo clippy (every target, warnings are errors)"
cargo clippy --profile ci --workspace --all-targets -- -D warnings

echo "== cargo test (profile ci: optimised, no LTO; --all-targets also runs every criterion bench once in test mode, so the benches cannot rot)"
cargo test --profile ci --workspace --all-targets

echo "== Python test environment"
venv=target/pyenv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt

echo "== headless Chromium for the report's browser test (tests/python/test_report.py)"
if ! command -v chromium >/dev/null 2>&1; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo -n"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends chromium chromium-driver
fi

echo "== pytest"
cargo build --profile ci -p tether-runner
export TETHER_BIN="$PWD/target/ci/tether"
"$venv/bin/python" -m pytest -q tests/python $(ls benches/peers/test_*.py 2>/dev/null || true)

echo "== Slurm: job arrays into one dataset directory on a single-node cluster (needs root)"
if [ "$(id -u)" = 0 ]; then
  TETHER_BIN="$TETHER_BIN" scripts/slurm/test.sh
else
  echo "skipped: not root (scripts/slurm/test.sh installs and starts slurm-wlm and munge)"
fi

echo "== all tests passed"
