#!/usr/bin/env bash
# Trains the motion prior on a GPU machine for a given number of minutes and
# writes the checkpoint to a given folder (docs/training.md, "Training on a
# GPU"). The machine needs CMake, ninja, a C++17 compiler, CUDA and a
# CUDA-enabled PyTorch (its libtorch is what the trainer builds against); the
# Debian packages core needs and the corpus come from .gpu/ (tools/gpu/prepare.sh,
# run on the development machine first). Only core and the training tools are
# built (MOTIONPRIOR_TRAINING_ONLY): no gRPC, protobuf or server.
#
#   tools/gpu/train_on_gpu.sh --minutes 6 --from training/prior_v22 --out "$OUT" [-- TRAINER FLAGS]
#
# --from   folder with last.ckpt (and metrics.csv, best.ckpt) to resume; a run
#          already in build/gpu-run on this machine (an earlier call) is resumed
#          instead, so a second call on a warm machine continues the first.
# --out    receives last.ckpt (with Adam's state), best.ckpt, metrics.csv,
#          train.log and build.log. Checkpoints hold CPU tensors: the CPU build
#          resumes and evaluates them as they are.
# --build-only   configure and build, then stop (to time the build apart).
# MP_CXX_STANDARD=20 builds as C++20 (should the PyTorch there require it);
# MP_BUILD_JOBS and MP_TRAIN_THREADS default to every core.
# MP_TRAIN_DEVICE=cpu runs the same script on a CPU machine (to check it there;
# with Debian's python3-torch also TORCH_CMAKE_PREFIX=/usr/lib/x86_64-linux-gnu/cmake).
# TRAINER FLAGS replace the default recipe below (the shipped architecture and
# the CPU restarts' loss settings, at a GPU batch); they must name the same
# architecture as the checkpoint, which the trainer checks.
set -uo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

minutes="" from="" out="" build_only=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --minutes) minutes=$2; shift 2 ;;
    --from) from=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --build-only) build_only=1; shift ;;
    --) shift; break ;;
    *) echo "train_on_gpu.sh: unknown argument '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
done
[[ -n $out ]] || { echo "train_on_gpu.sh: --out is required" >&2; exit 2; }
[[ $build_only == 1 || -n $minutes ]] || { echo "train_on_gpu.sh: --minutes is required" >&2; exit 2; }
mkdir -p "$out"
recipe=(--batch 256 --lr 2e-3 --warmup 100 --min-lr 1e-5 --schedule cosine --joints-3d-weight 10
        --joints-3d-start 0.05 --betas-noise 0.3 --encoder-rotation-noise 0.02 --pose-offset-degrees 5 --dataset-weight ReActIdle=0.25
        --width 128 --layers 3 --ff 512 --decoder-width 256 --model-version mp-prior-4.0-gpu --steps 370000)
[[ $# -gt 0 ]] && recipe=("$@")

phase_start=$(date +%s)
phase() { local now; now=$(date +%s); echo "== $1 ($((now - phase_start)) s since start)"; }

phase "machine"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || echo "no nvidia-smi"
for tool in cmake ninja python3 c++; do command -v $tool > /dev/null || { echo "missing: $tool" >&2; exit 3; }; done
[[ -d .gpu/debs && -f .gpu/corpus.npz ]] || { echo "no .gpu/debs or .gpu/corpus.npz: run tools/gpu/prepare.sh here" \
  "first and carry .gpu" >&2; exit 3; }
read -r torch_prefix torch_abi torch_cuda < <(python3 -c \
  'import torch; print(torch.utils.cmake_prefix_path, int(torch.compiled_with_cxx11_abi()), torch.cuda.is_available())')
[[ -d $torch_prefix/Torch ]] || torch_prefix=${TORCH_CMAKE_PREFIX:-$torch_prefix}  # Debian's python3-torch has none
echo "PyTorch: $(python3 -c 'import torch; print(torch.__version__)'), CMake prefix $torch_prefix," \
     "CXX11 ABI $torch_abi, CUDA available $torch_cuda"
if [[ $torch_abi != 1 ]]; then
  echo "this PyTorch uses the pre-C++11 string ABI; Debian's Abseil uses the C++11 one: the link would fail" >&2
  exit 3
fi

phase "packages"
prefix=$root/.gpu/prefix
if [[ ! -d $prefix/usr/include/absl ]]; then
  mkdir -p "$prefix"
  for deb in .gpu/debs/*.deb; do dpkg -x "$deb" "$prefix" || exit 3; done
fi
libdir=$prefix/usr/lib/x86_64-linux-gnu

phase "configure"
build=$root/build/gpu
cuda_root=""
for c in /usr/local/cuda "$(dirname "$(dirname "$(command -v nvcc 2> /dev/null || echo /x/x)")")"; do
  [[ -x $c/bin/nvcc ]] && { cuda_root=$c; break; }
done
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONPRIOR_TRAINING_ONLY=ON \
  -DCMAKE_PREFIX_PATH="$prefix/usr;$torch_prefix" ${cuda_root:+-DCUDAToolkit_ROOT=$cuda_root} \
  ${cuda_root:+-DCMAKE_CUDA_COMPILER=$cuda_root/bin/nvcc} ${MP_CXX_STANDARD:+-DCMAKE_CXX_STANDARD=$MP_CXX_STANDARD} \
  > "$out/build.log" 2>&1 \
  || { tail -40 "$out/build.log"; echo "configure failed: $out/build.log" >&2; exit 4; }

phase "build"
ninja -C "$build" -j"${MP_BUILD_JOBS:-$(nproc)}" motionprior-train motionprior-export-weights >> "$out/build.log" 2>&1 \
  || { grep -E "error|FAILED" "$out/build.log" | head -40; echo "build failed: $out/build.log" >&2; exit 4; }
[[ $build_only == 1 ]] && { phase "built"; exit 0; }

phase "train"
run=$root/build/gpu-run
if [[ ! -f $run/last.ckpt ]]; then
  [[ -n $from && -f $from/last.ckpt ]] || { echo "--from must name a folder with last.ckpt" >&2; exit 2; }
  mkdir -p "$run" && cp "$from"/last.ckpt "$run"/ && { cp "$from"/metrics.csv "$run"/ 2> /dev/null || true; }
fi
export LD_LIBRARY_PATH=$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
"$build/tools/motionprior-train" --device "${MP_TRAIN_DEVICE:-cuda}" --threads "${MP_TRAIN_THREADS:-$(nproc)}" --corpus .gpu/corpus.npz \
  --body-model models/open_body.npz --out "$run" --max-minutes "$minutes" "${recipe[@]}" 2>&1 \
  | tr '\r' '\n' | awk '!/^step / || ++n % 50 == 0' | tee "$out/train.log"
status=${PIPESTATUS[0]}

phase "copy"
for f in last.ckpt best.ckpt metrics.csv; do [[ -f $run/$f ]] && cp "$run/$f" "$out/"; done
ls -la "$out"
exit "$status"
