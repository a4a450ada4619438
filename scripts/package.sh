#!/usr/bin/env bash
# Builds the Debian package softarm_<version>_amd64.deb into dist/:
#   bash scripts/package.sh
# Configures build/ (as scripts/setup.sh does; SOFTARM_BUILD_DIR for another),
# builds the daemons and the LCM types and runs CPack (cmake/debian.cmake).
# Needs dpkg-dev (dpkg-shlibdeps) for the Depends: line.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SOFTARM_BUILD_DIR:-build}
JOBS=${SOFTARM_JOBS:-$(nproc)}
# CMAKE_SKIP_INSTALL_ALL_DEPENDENCY: CPack would otherwise build `all` (the
# tests and benchmarks too); the packaged targets are built just below.
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target softarm-controller softarm-plant softarm-recorder softarm-valves \
  softarm_lcmtypes_gen softarm_lcmtypes_java >&2
(cd "$BUILD" && cpack -G DEB --config CPackConfig.cmake >&2)
mkdir -p dist
deb=$(ls -t "$BUILD"/dist/softarm_*_amd64.deb | head -1)
cp "$deb" dist/
echo "dist/$(basename "$deb")"
