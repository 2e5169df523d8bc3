#!/usr/bin/env bash
# Sets up the machine, builds the release preset and starts the motion-prior
# gRPC server with the shipped model: models/prior.ckpt (the trained prior)
# and models/open_body.npz (its body model), listening on 127.0.0.1:50051.
#
#   deploy/run.sh                                  # serve on 127.0.0.1:50051
#   MOTIONPRIOR_ADDRESS=0.0.0.0:50051 deploy/run.sh --tls-cert server.pem --tls-key server.key
#   MOTIONPRIOR_ADDRESS=0.0.0.0:50051 deploy/run.sh --allow-insecure   # plaintext for everyone on the network
#   deploy/run.sh --config server.json --workers 2 # any motionprior-server flag
#
# Then, from another shell: build/release/client/motionprior info (docs/api.md).
# SIGTERM / Ctrl-C shut the server down gracefully.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/setup.sh
deploy/build.sh release
args=("$@")
# The shipped files are the server's defaults; check them unless the caller
# points the server elsewhere.
if [[ " ${args[*]-} " != *" --checkpoint "* && " ${args[*]-} " != *" --config "* ]]; then
  for f in models/prior.ckpt models/open_body.npz; do
    if [ ! -f "$f" ]; then
      echo "run: $f is missing. The server needs the trained prior (models/prior.ckpt, made by" >&2
      echo "     build/release/tools/motionprior-train) and its body model (models/open_body.npz);" >&2
      echo "     or start it on other files: deploy/run.sh --checkpoint X.ckpt --body-model Y.npz" >&2
      exit 1
    fi
  done
fi
if [[ " ${args[*]-} " != *" --address "* ]]; then
  args+=(--address "${MOTIONPRIOR_ADDRESS:-127.0.0.1:50051}")
fi
exec build/release/server/motionprior-server "${args[@]}"
