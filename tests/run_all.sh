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
# The report's headless-browser test (tests/report_browser.rs) needs Debian's chromium; as root
# (CI, a fresh machine) install it when it is missing.
if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
# The Fast DDS interop peer (tests/fastdds/, built and cached by tests/fastdds/build.sh when
# tests/ros_fastdds.rs runs) needs Debian's Fast DDS 2.9, fastddsgen and g++: as root install
# them when missing.
fastdds_pkgs=(libfastrtps-dev libfastcdr-dev fastddsgen g++)
fastdds_missing() {
  local p
  for p in "${fastdds_pkgs[@]}"; do
    dpkg-query -W -f '${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || return 0
  done
  return 1
}
if [ "$(id -u)" = 0 ] && fastdds_missing; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${fastdds_pkgs[@]}" >/dev/null
fi
# Interop tests must run (not skip) in CI and wherever we are root (the DDS test needs a
# private network namespace, which needs root).
if [ "${CI:-}" = true ] || [ "$(id -u)" = 0 ]; then
  export FQC_REQUIRE_INTEROP=1
fi

cargo fmt --check
cargo clippy --all-targets --quiet -- -D warnings
# The Humble message layouts are a build feature: keep them compiling and their layout test green.
cargo test --quiet --no-default-features --features humble --test ros_msg_layout
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet
cargo test
# The ROS package: `colcon build` of the root package, then its install layout (lib/filament_qc/,
# share/filament_qc/, the ament index marker). Last, so it reuses what the tests compiled.
bash tests/colcon_build.sh
