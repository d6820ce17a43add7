#!/usr/bin/env bash
# Runs every Google Benchmark executable of the build (bench_*), printing the machine first.
# Figures are recorded by hand in docs/performance.md with the machine they ran on; compare
# ratios measured in the same run (these machines are noisy).
# Usage: scripts/run-benchmarks.sh [BUILD_DIR] [extra google-benchmark flags]
set -euo pipefail
build=${1:-build}
shift || true
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
for bench in "$build"/bench/bench_*; do
  [ -x "$bench" ] || continue
  echo "== $(basename "$bench")"
  "$bench" --benchmark_counters_tabular=true "$@"
done
