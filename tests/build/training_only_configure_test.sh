#!/usr/bin/env bash
# The GPU training build (MOTIONPRIOR_TRAINING_ONLY, tools/gpu/train_on_gpu.sh)
# configures, offers the training tools, and asks for nothing of the service
# layer: no gRPC, protobuf, spdlog or pkg-config, no server or client targets.
# Configure only (seconds): the sources it builds are the release build's.
set -euo pipefail
source_dir=$1 build_dir=$2
rm -rf "$build_dir"
cmake -S "$source_dir" -B "$build_dir" -G Ninja -DMOTIONPRIOR_TRAINING_ONLY=ON > "$build_dir.log" 2>&1 \
  || { cat "$build_dir.log"; echo "FAIL: the training-only configuration failed"; exit 1; }
targets=$(ninja -C "$build_dir" -t targets all)
for wanted in motionprior-train motionprior-export-weights motionprior-evaluate; do
  grep -q "^tools/$wanted:" <<< "$targets" || { echo "FAIL: no $wanted target"; exit 1; }
done
for unwanted in motionprior-server motionprior_client motionprior_proto; do
  if grep -q "$unwanted" <<< "$targets"; then echo "FAIL: $unwanted is configured"; exit 1; fi
done
# (Debian's TorchConfig looks up Protobuf itself, optionally; ours never does.)
for package in gRPC_DIR spdlog_DIR PKG_CONFIG_EXECUTABLE GTest_DIR; do
  if grep -q "^$package:" "$build_dir/CMakeCache.txt"; then echo "FAIL: $package was looked up"; exit 1; fi
done
echo "training-only configuration: OK"
