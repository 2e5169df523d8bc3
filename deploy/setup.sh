#!/usr/bin/env bash
# Installs what motionprior needs on Debian 12 (bookworm) and selects the
# OpenMP OpenBLAS. Idempotent: when everything is there it takes seconds.
#
# Why the BLAS step: Debian's libtorch calls whatever libblas.so.3 the
# alternatives system selects; the reference BLAS is ~29x slower, and selecting
# OpenBLAS for only some of the three alternatives leaves the pthread build
# loaded, which fights OpenMP for the cores.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libtorch-dev libopenblas0-openmp
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  libeigen3-dev libspdlog-dev libabsl-dev libcli11-dev nlohmann-json3-dev
  libzip-dev zlib1g-dev libnanoflann-dev libsqlite3-dev
  libpq-dev                  # the PostgreSQL job store's client library (libpq)
  postgresql                 # initdb and postgres for the tests' throwaway servers (tests/support/postgres_server.h)
  libssl-dev                 # SHA-256 and constant-time compare for bearer tokens (server/token_auth.cc)
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev   # the fuzz preset (fuzz/run.sh): libFuzzer, ASan, UBSan
  assimp-utils               # a glTF reader that is not ours (gltf_export_test)
  openssl                    # certificates for the TLS tests (tls_test)
  python3-yaml               # the Kubernetes manifests' check (deploy/k8s/validate.py)
  python3-grpcio python3-protobuf python3-numpy python3-matplotlib python3-pytest  # client/python and its tests
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Select the OpenMP OpenBLAS for all three BLAS/LAPACK alternatives.
for name in libblas.so.3-x86_64-linux-gnu liblapack.so.3-x86_64-linux-gnu libopenblas.so.0-x86_64-linux-gnu; do
  choice=$(update-alternatives --list "$name" 2>/dev/null | grep openblas-openmp | head -n1 || true)
  if [ -z "$choice" ]; then
    echo "setup: no openblas-openmp choice for $name (is libopenblas0-openmp installed?)" >&2
    exit 1
  fi
  current=$(update-alternatives --query "$name" | awk '/^Value:/{print $2}')
  if [ "$current" != "$choice" ]; then
    $SUDO update-alternatives --set "$name" "$choice" >/dev/null
    echo "setup: $name -> $choice"
  fi
done
