#!/usr/bin/env bash
# The ablations of the paper's Fig. 5 at an equal, modest training budget:
# m = 4, D = 256 against m = 1, D = 1024, and learned against fixed
# segmentation, plus the shipped m = 8 configuration, all with the shipped
# network size (d 128, 3 layers, decoder 3 x 256). Writes runs/ablation_*/ and
# docs/ablations.{md,csv} and docs/images/ablations.png.
#
#   tools/ablations.sh [steps] [threads]
set -euo pipefail
cd "$(dirname "$0")/.."
steps="${1:-500}"
threads="${2:-1}"
corpus="${CORPUS:-build/corpus_v2.npz}"
bin=build/release/tools
common=(--corpus "$corpus" --steps "$steps" --lr 3e-4 --joints-3d-weight 10 --joints-3d-start 0.3
        --eval-every "$steps" --checkpoint-every "$steps" --log-every 50 --width 128 --layers 3 --ff 512
        --decoder-width 256 --threads "$threads" --seed 7)
declare -A configs=(
  [m8_d256]="--primitives 8 --latent-dim 256"
  [m4_d256]="--primitives 4 --latent-dim 256"
  [m1_d1024]="--primitives 1 --latent-dim 1024"
  [m4_d256_fixed]="--primitives 4 --latent-dim 256 --fixed-segmentation"
)
order=(m8_d256 m4_d256 m1_d1024 m4_d256_fixed)
for name in "${order[@]}"; do
  # shellcheck disable=SC2086
  "$bin/motionprior-train" "${common[@]}" ${configs[$name]} --out "runs/ablation_$name" \
      --model-version "ablation-$name" 2> "runs/ablation_$name.log"
  tail -n 1 "runs/ablation_$name.log"
done
args=()
for name in "${order[@]}"; do args+=(--checkpoint "runs/ablation_$name/last.ckpt" --label "$name"); done
mkdir -p docs/images docs/eval
"$bin/motionprior-evaluate" "${args[@]}" --corpus "$corpus" --threads "$threads" --windows-per-clip 2 \
    --csv docs/eval/ablations.csv --png docs/images/ablations.png --markdown docs/eval/ablations_table.md
