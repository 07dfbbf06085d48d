#!/usr/bin/env bash
# Builds the benchmarks (Release, -march=native: the `bench` preset), runs each binary with
# ${PFOLLOW_BENCH_REPETITIONS:-9} repetitions of --benchmark_min_time=${PFOLLOW_BENCH_MIN_TIME:-0.1} s
# in random interleaved order (--benchmark_enable_random_interleaving: the runs of pfollow and of its
# OpenCV baseline alternate, so slow phases of a shared machine hit both), then builds the
# `bench-default` preset (a distribution's default flags: -O2, no -march, where pfollow picks its
# kernels at run time) and runs the library entries and the kernels below AVX-512 of the three kernel families there
# (bench_clut, bench_hs_histogram, bench_depth_frame, filtered), and writes the generated part of
# benchmarks/README.md (scripts/bench_report.py; the hand-written analysis there is kept): one
# table per kernel family with a row per kernel and a row for the -O2 build, a column per case (hot,
# cold, real frames), then the medians of every benchmark. Ratios are ratios of the medians of one
# run (bench_common.hpp prints them after each binary and writes them as JSON to results/ratios/):
# the machines are shared and noisy, so compare only within one run. About 10-15 minutes on 2 busy
# cores; PFOLLOW_BENCH_DEFAULT=0 skips the -O2 build.
# Extra arguments go to every benchmark binary (e.g. --benchmark_filter=Clut); with a filter, or with
# PFOLLOW_BENCH_PRESET set to another preset than `bench` (run that preset only), the README is not
# rewritten. The real-frame cases read $PFOLLOW_DATA_DIR/vtest.avi or ../shared/data/vtest.avi and
# are skipped without it. A binary that fails (e.g. its agreement check between pfollow and OpenCV)
# is left out of the report, named in its header, and the script exits 1 after the others ran.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install-deps.sh
if ! command -v python3 >/dev/null 2>&1; then
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  ${sudo_cmd} apt-get update -q && ${sudo_cmd} apt-get install -y -q --no-install-recommends python3
fi
preset=${PFOLLOW_BENCH_PRESET:-bench}
reps=${PFOLLOW_BENCH_REPETITIONS:-9}
min_time=${PFOLLOW_BENCH_MIN_TIME:-0.1}
jobs=$(nproc 2>/dev/null || echo 2)

# run_binaries PRESET FILTER BINARY...: runs each binary of PRESET's build into build/PRESET/results.
run_binaries() {
  local p=$1 filter=$2
  shift 2
  local out=build/${p}/results
  mkdir -p "${out}/ratios"
  rm -f "${out}"/*.json "${out}"/ratios/*.json
  local b name
  for b in "$@"; do
    [ -x "$b" ] || continue
    name=$(basename "$b")
    echo "== $b"
    local extra=()
    [ -n "${filter}" ] && extra+=("--benchmark_filter=${filter}")
    if ! PFOLLOW_BENCH_RATIOS="${out}/ratios/${name}.json" \
      "$b" --benchmark_repetitions="${reps}" --benchmark_min_time="${min_time}" \
           --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true \
           --benchmark_out="${out}/${name}.json" --benchmark_out_format=json "${extra[@]}" \
           "${bench_args[@]}" | grep -vE '_(mean|stddev|cv) '; then
      echo "bench: ${b} FAILED (its agreement check or a benchmark); left out of the report" >&2
      rm -f "${out}/${name}.json" "${out}/ratios/${name}.json"
      failed+=("${p}/${name}")
    fi
  done
}
failed=()

bench_args=("$@")
cmake --preset "${preset}"
cmake --build --preset "${preset}" -j "${jobs}"
run_binaries "${preset}" "" build/"${preset}"/benchmarks/bench_*
if [ "$#" -ne 0 ] || [ "${preset}" != bench ]; then
  [ "${#failed[@]}" -eq 0 ] || { echo "bench: failed: ${failed[*]}" >&2; exit 1; }
  exit 0
fi
report_args=()
if [ "${PFOLLOW_BENCH_DEFAULT:-1}" != 0 ]; then
  # The library's entries (run-time kernel choice), every kernel below AVX-512 (with -march=native
  # the compiler may give an AVX2 or SSE kernel AVX-512 encodings; at -O2 they are what an
  # AVX2-only or SSE-only CPU runs) and their OpenCV baselines, every case.
  default_filter='BM_OpenCV_Lut|BM_Pfollow_SegmentClut|BM_Pfollow_Kernel/|BM_OpenCV_HsHistIntersect/[0-9]+/1|'
  default_filter+='BM_Pfollow_HsHistIntersect/[0-9]+/1|BM_OpenCV_HsCounts|BM_Pfollow_HsCounts|'
  default_filter+='BM_OpenCV_PlayerStats|BM_Pfollow_SegmentPacked|BM_Pfollow_PackedKernel'
  cmake --preset bench-default
  cmake --build --preset bench-default -j "${jobs}" --target bench_clut bench_hs_histogram \
    bench_depth_frame
  run_binaries bench-default "${default_filter}" build/bench-default/benchmarks/bench_clut \
    build/bench-default/benchmarks/bench_hs_histogram build/bench-default/benchmarks/bench_depth_frame
  report_args=(--default-build build/bench-default build/bench-default/results/ratios/*.json)
fi
PFOLLOW_BENCH_FAILED="${failed[*]}" python3 scripts/bench_report.py benchmarks/README.md build/bench \
  build/bench/results/bench_*.json "${report_args[@]}"
if [ "${#failed[@]}" -ne 0 ]; then
  echo "bench: failed: ${failed[*]}" >&2
  exit 1
fi
