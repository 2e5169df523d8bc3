#!/usr/bin/env bash
# Prepares, on the development machine, what the GPU training run carries to a
# GPU machine that has CUDA, CMake, ninja and PyTorch but none of the Debian
# packages core needs and no network (docs/training.md, "Training on a GPU"):
#
#   .gpu/debs/       the -dev packages of the training-only build (apt-get download)
#   .gpu/corpus.npz  the training corpus with int16 rotations (~24 MB instead of 66),
#                    so the working tree stays under the device tool's 64 MiB
#
# Usage: tools/gpu/prepare.sh [CORPUS]   (default build/corpus_v3.npz)
# Then: run tools/gpu/train_on_gpu.sh on the GPU machine with `.gpu` carried.
set -euo pipefail
cd "$(dirname "$0")/../.."
corpus=${1:-build/corpus_v3.npz}
build_corpus=build/release/tools/motionprior-build-corpus
[[ -f $corpus ]] || { echo "prepare.sh: $corpus not found (docs/training.md: building the corpus)" >&2; exit 2; }
[[ -x $build_corpus ]] || { echo "prepare.sh: build $build_corpus first (README)" >&2; exit 2; }

mkdir -p .gpu/debs
# Header-only libraries, Abseil and libzip, with their runtime parts. zlib1g is
# in every image, its -dev part is not.
packages=(libabsl-dev libabsl20220623 libeigen3-dev nlohmann-json3-dev libcli11-dev libnanoflann-dev
          libzip-dev libzip4 zlib1g-dev zlib1g)
(cd .gpu/debs && rm -f ./*.deb && apt-get download "${packages[@]}")
"$build_corpus" --compact "$corpus" --out .gpu/corpus.npz

tracked=$(git ls-files -z | xargs -0 du -cb | tail -1 | cut -f1)
carried=$(du -sb .gpu | cut -f1)
echo "prepare.sh: .gpu holds $((carried / 1000000)) MB; with the tracked files $(((tracked + carried) / 1000000)) MB" \
     "travel (the device tool's limit: 67 MB)"
