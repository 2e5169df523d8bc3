#!/usr/bin/env bash
# Sets up the machine, builds everything and runs every test suite, then a
# short, reproducible run of the torch-free fuzz targets (fuzz/run.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
deploy/build.sh release
ctest --preset release "$@"
fuzz/run.sh --quick
