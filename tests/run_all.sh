#!/usr/bin/env bash
# The whole test suite, as a newcomer and CI run it: sets up the Python interop peers in a
# virtualenv (.venv), then formatting, lints and every Rust test (unit, integration, golden,
# interop). Usage: bash tests/run_all.sh
set -euo pipefail
cd "$(dirname "$0")/.."

venv=.venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
export FQC_PYTHON="$PWD/$venv/bin/python"
export FQC_REQUIRE_INTEROP=1

cargo fmt --check
cargo clippy --all-targets --quiet -- -D warnings
cargo test
