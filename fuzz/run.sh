#!/usr/bin/env bash
# Builds the libFuzzer targets (CMake preset `fuzz`: clang, ASan + UBSan) and
# runs each for a while, from the seeds in fuzz/corpus/<target>/ plus, when
# ../shared/data is there, a few real BVH and ASF/AMC files (excerpts written
# under out/fuzz/, never into the checkout). Prints one line per target and
# exits non-zero when any target found a crash, a leak or a sanitizer report
# (the reproducer is left in out/fuzz/<target>/crash-*).
#
#   fuzz/run.sh                         # every target, 600 s each
#   fuzz/run.sh --seconds 10 npy_fuzzer point_cloud_fuzzer
#   fuzz/run.sh --quick                 # the torch-free targets, 10 s each (CI)
#   fuzz/run.sh --no-build ...          # run what build/fuzz already holds
#
# Needs clang and libclang-rt-14-dev (deploy/setup.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=600
seed_flag=()
build=1
targets=()
torch_free=(npy_fuzzer point_cloud_fuzzer motion_file_fuzzer server_config_fuzzer)
all=("${torch_free[@]}" bvh_fuzzer asf_amc_fuzzer request_fuzzer)
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --quick) seconds=10; seed_flag=(-seed=1); targets=("${torch_free[@]}"); shift ;;  # reproducible
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    -*) echo "fuzz/run.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")
for t in "${targets[@]}"; do
  [[ " ${all[*]} " == *" $t "* ]] || { echo "fuzz/run.sh: no target $t (one of: ${all[*]})" >&2; exit 2; }
done

[ $build -eq 0 ] || deploy/build.sh fuzz "${targets[@]}"

out=out/fuzz
shared=../shared/data/mocap
# Real files as extra seeds: BVH text, and ASF + NUL + the first frames of an AMC.
seeds() {
  local target="$1"
  local dir="$out/seeds/$target"
  mkdir -p "$dir"
  case "$target" in
    bvh_fuzzer)
      for f in "$shared"/cmu_mb/02_01.bvh.gz "$shared"/cmu_iclone_cc/02_07.bvh.gz; do
        [ -f "$f" ] && { zcat "$f" | head -c 60000 > "$dir/$(basename "$f" .gz)" || true; }
      done ;;
    asf_amc_fuzzer)
      if [ -f "$shared/cmu_asf/asf/01.asf" ] && [ -f "$shared/cmu_asf/amc/01_02.amc.gz" ]; then
        { cat "$shared/cmu_asf/asf/01.asf"; printf '\0'; zcat "$shared/cmu_asf/amc/01_02.amc.gz" | head -c 20000 || true; } \
          > "$dir/01_02.asf_amc"
      fi ;;
  esac
  echo "$dir"
}

status=0
printf '%-22s %8s %12s %8s %s\n' target seconds executions corpus result
for t in "${targets[@]}"; do
  work="$out/$t"
  mkdir -p "$work/corpus"
  seed_dir=$(seeds "$t")
  log="$work/log.txt"
  set +e
  (cd "$work" && "../../../build/fuzz/fuzz/$t" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 \
      -max_len=65536 -print_final_stats=1 ${seed_flag[@]+"${seed_flag[@]}"} corpus "../../../fuzz/corpus/$t" "../../../$seed_dir") > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  size=$(find "$work/corpus" -type f | wc -l)
  if [ $rc -eq 0 ]; then result="ok"; else result="FAILED (exit $rc; see $log)"; status=1; fi
  printf '%-22s %8s %12s %8s %s\n' "$t" "$seconds" "$execs" "$size" "$result"
done
exit $status
