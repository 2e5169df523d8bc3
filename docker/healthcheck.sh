#!/bin/bash
# The image's HEALTHCHECK: grpc.health.v1 through the CLI over loopback (exit 0
# when SERVING, 6 while the model loads or the server drains, 4 unreachable).
#
# The port is MOTIONPRIOR_SERVER_ADDRESS's when that is set, else the image
# config's 50051. A server with TLS needs the CLI's TLS flags, given as
# MOTIONPRIOR_HEALTH_FLAGS (e.g. "--tls --ca /run/secrets/ca.pem
# --tls-server-name motionprior"); health itself needs no token.
set -euo pipefail
address="${MOTIONPRIOR_SERVER_ADDRESS:-0.0.0.0:50051}"
# Word splitting of the flags is intended: they are several arguments.
# shellcheck disable=SC2086
exec motionprior --target "127.0.0.1:${address##*:}" --timeout-s 4 ${MOTIONPRIOR_HEALTH_FLAGS:-} health
