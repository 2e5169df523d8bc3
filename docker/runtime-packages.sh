#!/bin/bash
# Prints the Debian packages that own the shared libraries the given programs
# load (their ldd closure), one per line, so the image's runtime stage
# installs exactly those, with their dependencies, instead of a hand-kept list
# that drifts from what the build links.
#
#   docker/runtime-packages.sh build/release/server/motionprior-server build/release/client/motionprior
#
# A library reached through the alternatives system (libblas.so.3 ->
# /etc/alternatives -> openblas-openmp/) is owned by no package under its own
# name; its resolved path names the package that was selected at build time.
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: $0 PROGRAM..." >&2; exit 2; }
closure=$(ldd "$@")
if grep 'not found' <<<"$closure"; then
  echo "runtime-packages: a library above is missing" >&2
  exit 1
fi
# One dpkg-query over all paths: it reads the file lists once (one call per
# library took 2 minutes on a loaded 2-core machine). Each library is asked
# for under the name ldd printed, that name in the other half of the merged
# /usr (Debian 12 lists /usr/lib/... for some and /lib/... for others), and
# its resolved path.
mapfile -t libs < <(awk '$2 == "=>" && $3 ~ /^\// {print $3}' <<<"$closure" | sort -u)
names=()
for lib in "${libs[@]}"; do
  case "$lib" in
    /usr/*) names+=("$lib" "${lib#/usr}") ;;
    *) names+=("$lib" "/usr$lib") ;;
  esac
  names+=("$(readlink -f "$lib")")
done
# "package:arch: /path" per owned path; the rest go to stderr, checked below.
owners=$(dpkg-query -S "${names[@]}" 2>/dev/null || true)
owned_paths=$(sed -E 's/^[^ ]+ //' <<<"$owners")
for i in "${!libs[@]}"; do
  if ! grep -qxF -e "${names[3 * i]}" -e "${names[3 * i + 1]}" -e "${names[3 * i + 2]}" <<<"$owned_paths"; then
    echo "runtime-packages: no Debian package owns ${libs[$i]}" >&2
    exit 1
  fi
done
sed -E 's/^([^:]+):.*/\1/' <<<"$owners" | sort -u
