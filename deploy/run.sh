#!/usr/bin/env bash
# Sets up the machine, builds the release preset and runs the project's main
# program with the shipped model. Until the gRPC server lands that program is
# motionprior-body, which poses the shipped body model and writes a mesh.
# Extra arguments go to the program.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
deploy/build.sh release
model="models/open_body.npz"
if [ ! -f "$model" ]; then
  echo "run: $model is missing; build it with build/release/tools/motionprior-build-body-model" >&2
  exit 1
fi
mkdir -p out
exec build/release/tools/motionprior-body --model "$model" --out out/tpose.obj "$@"
