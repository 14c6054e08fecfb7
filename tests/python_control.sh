#!/usr/bin/env bash
# `gen lti freqresp` against python-control's frequency response, whole process, side by side in
# one run (docs/PERFORMANCE.md). Installs python-control with SLICOT (slycot) from PyPI into
# target/control-venv on first use. Timings: run it on an idle machine; not part of the test command.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/control-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet control slycot numpy scipy
fi
cargo build --release --quiet --bin gen
"$venv/bin/python" tests/python_control_compare.py target/release/gen target/control-compare "${1:-5}"
