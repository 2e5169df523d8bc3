#!/bin/bash
# Builds the image (docker/Dockerfile) with podman and runs it on this machine:
# from the host it asks health, info and one Decode, submits a completion job,
# stops the container with SIGTERM (exit 0 expected) and starts a second one on
# the same volume, which must still list the job. docs/deploy.md, "docker/test.sh".
#
#   docker/test.sh                  # as root; skips (exit 0) where podman cannot be had
#
# Environment:
#   MOTIONPRIOR_JOBS         ninja jobs of the image's compile (default 1)
#   MOTIONPRIOR_CCACHE_DIR   compiler cache lent to the build (default: ccache's own, as the host build uses)
#   MOTIONPRIOR_PODMAN_DIR   podman's configuration here (default /var/tmp/motionprior-podman)
#   MOTIONPRIOR_CLI          the host's CLI (default build/release/client/motionprior)
#   MOTIONPRIOR_TEST_PORT    host port published on 127.0.0.1 (default 50551)
#
# Podman here needs what the defaults lack (measured on this Debian 12 VM):
# runc (crun fails on setrlimit), cgroupfs, a file events log, ulimits the
# sandbox allows, and the overlay driver named before the first podman command
# (otherwise every run waits 20 s on a driver-mismatch cleanup). No registry is
# reachable, so the base image is made with debootstrap from this machine's own
# apt sources (~90 s, once).
set -euo pipefail
cd "$(dirname "$0")/.."

skip() {
  echo "docker/test.sh: SKIPPED: $*"
  exit 0
}
log() { echo "docker/test.sh: $*"; }

if ! command -v podman >/dev/null || ! command -v debootstrap >/dev/null; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    log "installing podman, buildah, runc, debootstrap"
    apt-get update -q >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends podman buildah runc debootstrap \
      >/dev/null || skip "podman could not be installed with apt"
  else
    skip "podman and debootstrap are not installed and cannot be installed here (needs root and apt)"
  fi
fi
[ "$(id -u)" -eq 0 ] || skip "rootful podman is what works on this machine; run as root"

cli="${MOTIONPRIOR_CLI:-build/release/client/motionprior}"
[ -x "$cli" ] || { echo "docker/test.sh: $cli is missing: build the CLI first (deploy/build.sh release)" >&2; exit 1; }
cli=$(readlink -f "$cli")

state="${MOTIONPRIOR_PODMAN_DIR:-/var/tmp/motionprior-podman}"
mkdir -p "$state"
cat >"$state/containers.conf" <<'EOF'
[containers]
default_ulimits = ["nofile=4096:4096", "nproc=4096:4096"]
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
EOF
cat >"$state/storage.conf" <<'EOF'
[storage]
driver = "overlay"
graphroot = "/var/lib/containers/storage"
runroot = "/run/containers/storage"
EOF
export CONTAINERS_CONF="$state/containers.conf" CONTAINERS_STORAGE_CONF="$state/storage.conf"

# The Debian archive this machine installs from. The image gets the same
# sources file, so its packages (and compiler) are the host's versions, which
# is also what lets the host's ccache hit.
if [ -f /etc/apt/sources.list.d/debian.sources ]; then
  sources=/etc/apt/sources.list.d/debian.sources
  mirror=$(awk '$1 == "URIs:" {print $2; exit}' "$sources")
elif [ -f /etc/apt/sources.list ]; then
  sources=/etc/apt/sources.list
  mirror=$(awk '$1 == "deb" && $0 ~ / bookworm / {for (i = 2; i <= NF; i++) if ($i ~ /:\/\//) {print $i; exit}}' "$sources")
fi
[ -n "${mirror:-}" ] || skip "no Debian bookworm archive found in this machine's apt sources"

# The base prefers, for every package, the version installed here, so that
# the build stage compiles against the host's very headers and compiler:
# ccache keys on their contents, and one header of a newer security update
# (say glibc's) turns every lookup into a miss. Priority 990 prefers without
# downgrading what debootstrap installed. The tag names these preferences, so
# the base is made again after the host upgrades. The image a release builds
# from debian:bookworm takes the archive's current packages.
host_versions=$(dpkg-query -W -f='Package: ${Package}\nPin: version ${Version}\nPin-Priority: 990\n\n')
base="localhost/debian:bookworm-host-$(sha256sum <<<"$host_versions" | cut -c1-12)"
if ! podman image exists "$base"; then
  log "making $base with debootstrap from this machine's apt sources"
  rootfs=$(mktemp -d "$state/rootfs.XXXXXX")
  start=$SECONDS
  nice -n 19 debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$state/debootstrap.log" 2>&1 ||
    { tail -n 20 "$state/debootstrap.log" >&2; rm -rf "$rootfs"; exit 1; }
  rm -f "$rootfs/etc/apt/sources.list"
  cp "$sources" "$rootfs/etc/apt/sources.list.d/"
  printf '%s\n' "$host_versions" >"$rootfs/etc/apt/preferences.d/host-versions"
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin "$rootfs"/var/cache/apt/archives/*.deb
  tar -C "$rootfs" -c . | podman import --quiet - "$base" >/dev/null
  rm -rf "$rootfs"
  log "$base made in $((SECONDS - start)) s"
fi

ccache_dir="${MOTIONPRIOR_CCACHE_DIR:-$(ccache -k cache_dir 2>/dev/null || echo /root/.cache/ccache)}"
mkdir -p "$ccache_dir"
image=localhost/motionprior:test
log "building $image (nice 19, ${MOTIONPRIOR_JOBS:-1} compile job(s), ccache $ccache_dir)"
start=$SECONDS
nice -n 19 podman build --format docker -f docker/Dockerfile -t "$image" \
  --build-arg BASE="$base" --build-arg JOBS="${MOTIONPRIOR_JOBS:-1}" --build-arg LANG="${LANG:-}" \
  -v "$ccache_dir:/ccache" . \
  >"$state/build.log" 2>&1 || { tail -n 40 "$state/build.log" >&2; exit 1; }
log "built in $((SECONDS - start)) s; $(podman image inspect --format '{{.Size}}' "$image" | awk '{printf "%.0f MB", $1 / 1e6}')"

port="${MOTIONPRIOR_TEST_PORT:-50551}"
volume=motionprior-test-jobs
remove_containers() {
  podman rm -f -t 0 motionprior-test >/dev/null 2>&1 || true
  podman volume rm -f "$volume" >/dev/null 2>&1 || true
}
remove_containers  # what an interrupted run left
work=$(mktemp -d)
trap 'remove_containers; rm -rf "$work"' EXIT

# Published on loopback only: plaintext is allowed inside the container (its
# 0.0.0.0 is the container's own network), not on the host's interfaces.
start_server() {
  podman run -d --name motionprior-test -p "127.0.0.1:$port:50051" -v "$volume:/var/lib/motionprior" \
    -e MOTIONPRIOR_SERVER_ALLOW_INSECURE=true -e MOTIONPRIOR_SERVER_WORKERS=1 -e MOTIONPRIOR_SERVER_TORCH_THREADS=1 \
    "$image" >/dev/null 2>>"$work/podman.err" || { cat "$work/podman.err" >&2; exit 1; }
  local start=$SECONDS
  until "$cli" --target "127.0.0.1:$port" --timeout-s 2 health >/dev/null 2>&1; do
    if [ "$(podman inspect --format '{{.State.Running}}' motionprior-test)" != true ] || ((SECONDS - start > 120)); then
      podman logs motionprior-test >&2
      echo "docker/test.sh: the server did not become SERVING" >&2
      exit 1
    fi
    sleep 1
  done
  log "SERVING $((SECONDS - start)) s after start"
}

stop_server() {
  # podman stop sends the image's STOPSIGNAL (SIGTERM) and waits; 30 s is well
  # past the server's drain (shutdown_grace_s, 5 s by default).
  # Its stderr: complaints that no systemd runs the healthcheck's timer here.
  podman stop -t 30 motionprior-test >/dev/null 2>>"$work/podman.err"
  local code
  code=$(podman inspect --format '{{.State.ExitCode}}' motionprior-test)
  podman logs motionprior-test >"$work/server-$1.log" 2>&1
  podman rm motionprior-test >/dev/null 2>>"$work/podman.err"
  if [ "$code" != 0 ]; then
    cat "$work/server-$1.log" >&2
    echo "docker/test.sh: the server exited with $code after SIGTERM" >&2
    exit 1
  fi
  log "SIGTERM: exit 0"
}

mp() { "$cli" --target "127.0.0.1:$port" --timeout-s 60 "$@"; }

start_server
user=$(podman exec motionprior-test id -u)
[ "$user" = 10001 ] || { echo "docker/test.sh: the server runs as uid $user, not 10001" >&2; exit 1; }
health=$(podman image inspect --format '{{.HealthCheck}}' "$image")
[[ "$health" == *motionprior-healthcheck* ]] || { echo "docker/test.sh: no HEALTHCHECK in the image" >&2; exit 1; }
podman healthcheck run motionprior-test || { echo "docker/test.sh: the image's HEALTHCHECK failed" >&2; exit 1; }
mp health
mp info >"$work/info.txt"
head -n 3 "$work/info.txt"
mp sample --count 1 --duration-s 2 --seed 7 --fps 0 -o "$work/latents.npz" >/dev/null
mp decode "$work/latents.npz" --fps 30 -o "$work/decoded.bvh"
frames=$(awk '/^Frames:/ {print $2}' "$work/decoded.bvh")
[ "${frames:-0}" -ge 60 ] || { echo "docker/test.sh: the Decode returned ${frames:-no} frames" >&2; exit 1; }
log "Decode: $frames frames at 30 fps"

mkdir "$work/clouds"
for f in 0 1 2; do
  awk -v f="$f" 'BEGIN {for (i = 0; i < 200; i++) printf "%.3f %.3f %.3f\n", 0.2 * sin(i), 0.9 + 0.8 * sin(0.37 * i), 0.05 * f + 0.2 * cos(i)}' \
    >"$work/clouds/$f.xyz"
done
job=$(mp --json complete "$work/clouds" --input-fps 10 --iterations 5 --name container-test |
  sed -n 's/.*"job_id": *"\([^"]*\)".*/\1/p')
[ -n "$job" ] || { echo "docker/test.sh: the completion job was not created" >&2; exit 1; }
log "completion job $job submitted"
stop_server first

start_server
mp jobs list | grep -q "$job" || { echo "docker/test.sh: job $job is gone after the restart" >&2; exit 1; }
log "job $job kept on the volume across the restart"
stop_server second
echo "docker/test.sh: PASSED"
