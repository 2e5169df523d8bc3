#!/usr/bin/env bash
# Configures and builds one CMake preset (default: release) with Ninja and ccache.
# Usage: deploy/build.sh [preset] [extra ninja targets...]
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
shift || true
jobs="${MOTIONPRIOR_JOBS:-2}"   # 2 is safe in 24 GiB: a torch TU takes ~1.5 GB.
# Paths under the checkout are hashed relative to it, so a fresh clone in
# another folder (as CI makes) still hits the compiler cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
if [ ! -f "build/$preset/build.ninja" ]; then
  cmake --preset "$preset" >/dev/null
fi
cmake --build --preset "$preset" -j "$jobs" ${1:+--target "$@"}
