#!/usr/bin/env bash
# Builds the benchmarks (Release, -march=native: the `bench` preset) and runs each binary with
# 5 repetitions, printing medians. Every binary times pfollow beside the obvious OpenCV way in the
# same run, so compare ratios from one run: the machines are shared and noisy.
# Extra arguments go to every benchmark binary (e.g. --benchmark_filter=Clut).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install-deps.sh
cmake --preset bench
cmake --build --preset bench -j "$(nproc 2>/dev/null || echo 2)"
for b in build/bench/benchmarks/bench_*; do
  [ -x "$b" ] || continue
  echo "== $b"
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true "$@" | grep -vE '_(mean|stddev|cv) '
done
