#!/bin/bash
# The image's entrypoint: motionprior-server with one flag for every
# MOTIONPRIOR_SERVER_<NAME> variable, then the container's own arguments.
#
#   MOTIONPRIOR_SERVER_WORKERS=2              -> --workers 2
#   MOTIONPRIOR_SERVER_TLS_CERT=/run/s/c.pem  -> --tls-cert /run/s/c.pem
#   MOTIONPRIOR_SERVER_ALLOW_INSECURE=true    -> --allow-insecure   (false: no flag)
#   MOTIONPRIOR_SERVER_CONFIG                 -> --config (the image sets /etc/motionprior/server.json)
#
# Flags override the config file (docs/api.md). The server rejects a flag it
# does not know, so a misspelt variable stops the container with exit 2
# instead of being ignored.
set -euo pipefail
args=()
for name in $(compgen -e | grep '^MOTIONPRIOR_SERVER_' | sort); do
  flag="--$(tr 'A-Z_' 'a-z-' <<<"${name#MOTIONPRIOR_SERVER_}")"
  case "${!name}" in
    true) args+=("$flag") ;;
    false) ;;
    *) args+=("$flag" "${!name}") ;;
  esac
done
exec motionprior-server "${args[@]}" "$@"
