#!/usr/bin/env bash
# plant-sim against JSBSim's rigid-body launcher script J2461, per step at 1 ms, side by side in
# one run (docs/PERFORMANCE.md). Installs JSBSim from PyPI into target/jsbsim-venv on first use.
# Timings: run it on an idle machine; it is not part of the test command.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/jsbsim-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet jsbsim
fi
cargo build --release --quiet --bin plant-sim
"$venv/bin/python" tests/jsbsim_compare.py target/release/plant-sim examples/launcher/kestrel2.toml "${1:-3}"
