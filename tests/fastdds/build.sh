#!/usr/bin/env bash
# Builds the Fast DDS interop peer (tests/fastdds/peer.cpp) against Debian's Fast DDS
# (libfastrtps-dev 2.9, libfastcdr-dev 1.0, fastddsgen 2.3), with the type support fastddsgen
# generates from ros_types.idl at build time (nothing generated is committed). Prints the path
# of the executable on stdout. Cached: the build lives in target/fastdds-peer/<hash>/, the hash
# over the sources, this script and the tool versions, so a rerun with nothing changed only
# prints the path. Exit status 3 when a tool is missing (the tests then skip or fail).
# Usage: bash tests/fastdds/build.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
for tool in fastddsgen g++; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "missing $tool (apt-get install fastddsgen libfastrtps-dev libfastcdr-dev g++)" >&2
    exit 3
  fi
done
if [ ! -e /usr/include/fastdds/dds/domain/DomainParticipant.hpp ] && [ ! -e /usr/local/include/fastdds/dds/domain/DomainParticipant.hpp ]; then
  echo "missing the Fast DDS headers (apt-get install libfastrtps-dev libfastcdr-dev)" >&2
  exit 3
fi
versions="$(dpkg-query -W -f '${Package} ${Version}\n' libfastrtps-dev libfastcdr-dev fastddsgen 2>/dev/null || true)
$(g++ --version | head -n 1)"
hash=$( { cat "$here/peer.cpp" "$here/ros_types.idl" "$here/build.sh"; echo "$versions"; } | sha256sum | cut -c1-16)
base=${CARGO_TARGET_DIR:-$root/target}/fastdds-peer
out=$base/$hash
exe=$out/fqc_fastdds_peer
mkdir -p "$base"
# Tests run in parallel: one build at a time, the others wait and reuse it.
exec 9>"$base/.lock"
flock 9
if [ -x "$exe" ]; then
  echo "$exe"
  exit 0
fi
work=$(mktemp -d "$base/build.XXXXXX")
trap 'rm -rf "$work"' EXIT
echo "building the Fast DDS peer in $out ($versions)" | tr '\n' ' ' >&2
echo >&2
(cd "$work" && fastddsgen -replace -d "$work" "$here/ros_types.idl" >/dev/null)
flags=(-std=c++17 -O1 -g0 -I"$work" -Wall -Wno-unused-variable)
nice -n 10 g++ "${flags[@]}" -c "$work/ros_types.cxx" -o "$work/ros_types.o"
nice -n 10 g++ "${flags[@]}" -c "$work/ros_typesPubSubTypes.cxx" -o "$work/ros_typesPubSubTypes.o"
nice -n 10 g++ "${flags[@]}" -O2 -Wextra -c "$here/peer.cpp" -o "$work/peer.o"
g++ -o "$work/fqc_fastdds_peer" "$work/peer.o" "$work/ros_types.o" "$work/ros_typesPubSubTypes.o" -lfastrtps -lfastcdr -lpthread
rm -rf "$out"
mkdir -p "$out"
mv "$work/fqc_fastdds_peer" "$exe"
# Older builds of the peer are of no further use.
find "$base" -mindepth 1 -maxdepth 1 -type d ! -name "$hash" ! -name 'build.*' -exec rm -rf {} +
echo "$exe"
