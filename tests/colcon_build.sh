#!/usr/bin/env bash
# Builds the repository as the ROS 2 package filament_qc the way a ROS user does (colcon with
# colcon-ros-cargo and cargo-ament-build; no ROS installation needed) and checks where things
# were installed. Called by tests/run_all.sh; installs what it needs on a fresh machine.
#
# The layout is checked, not colcon's exit status: a package.xml that catkin_pkg rejects makes
# colcon fall back to a plain Cargo package, which builds fine but installs into bin/, where
# `ros2 run` does not look.
# Usage: bash tests/colcon_build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
started=$SECONDS

venv=.venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r tests/colcon-requirements.txt
if ! cargo ament-build --help >/dev/null 2>&1; then
  echo "colcon_build: installing cargo-ament-build"
  cargo install cargo-ament-build --version 0.1.11 --locked --quiet
fi

# catkin_pkg's validation, as colcon-ros applies it, for both packages: say why, not just "bin/".
"$venv/bin/python" - package.xml msg/package.xml <<'EOF'
import sys
from catkin_pkg.package import parse_package
for path in sys.argv[1:]:
    parse_package(path).validate()
EOF

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# colcon-cargo always passes `--target-dir <build-base>/filament_qc` (so CARGO_TARGET_DIR is
# overridden); pointing that folder at our target dir reuses the dependencies the tests built.
target=${CARGO_TARGET_DIR:-$root/target}
mkdir -p "$target" "$work/build"
ln -s "$target" "$work/build/filament_qc"
# Run from $work: colcon-ros-cargo writes .cargo/config.toml into the current folder. The base
# path is the repository root, which is a package, so colcon does not descend into .venv,
# target or msg/.
if ! (cd "$work" && PATH="$root/$venv/bin:$PATH" colcon --log-base log build --base-paths "$root" \
  --packages-select filament_qc --build-base build --install-base install \
  >"$work/colcon.log" 2>&1); then
  tail -n 40 "$work/colcon.log"
  echo "colcon_build: colcon build failed (log above)" >&2
  exit 1
fi

prefix=$work/install/filament_qc
failed=0
check() {
  if [ ! -e "$prefix/$1" ]; then
    echo "colcon_build: missing install/filament_qc/$1" >&2
    failed=1
  fi
}
check lib/filament_qc/filament-qc
check share/filament_qc/package.xml
check share/filament_qc/filament_qc.yaml
check share/filament_qc/filament_qc.launch.xml
check share/filament_qc/filament_qc.rviz
check share/filament_qc/filament_qc.foxglove.json
check share/ament_index/resource_index/packages/filament_qc
for f in filament_qc.yaml filament_qc.launch.xml filament_qc.rviz filament_qc.foxglove.json; do
  if [ -e "$prefix/share/filament_qc/$f" ] && ! cmp -s "launch-config/$f" "$prefix/share/filament_qc/$f"; then
    echo "colcon_build: install/filament_qc/share/filament_qc/$f differs from launch-config/$f" >&2
    failed=1
  fi
done
if [ "$failed" = 1 ]; then
  echo "colcon_build: installed files:" >&2
  (cd "$work/install" && find . -path ./filament_qc/share/filament_qc/rust -prune -o -type f -print | sort) >&2
  exit 1
fi
version=$("$prefix/lib/filament_qc/filament-qc" --version)
echo "colcon_build: ok ($version in install/filament_qc/lib/filament_qc/, params, launch file and ament index marker in share/) in $((SECONDS - started)) s"
