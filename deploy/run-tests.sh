#!/usr/bin/env bash
# Sets up the machine, builds everything and runs every test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
deploy/build.sh release
ctest --preset release "$@"
