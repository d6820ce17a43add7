#!/usr/bin/env bash
# Runs every libFuzzer target of a PAW4D_FUZZ build for SECONDS each (docs/reliability.md).
#
#   scripts/run-fuzzers.sh BUILD_DIR SECONDS [TARGET...]
#
# Each target fuzzes a working corpus BUILD_DIR/fuzz-work/<target>/corpus seeded from
# fuzz/corpus/<target> (new coverage stays there; `-merge=1` a minimised set back into fuzz/corpus
# by hand), with fuzz/dict/<target>.dict, ASan + UBSan, a 2 GiB memory limit and a 10 s
# per-input time limit. A crash, leak, sanitizer report, out-of-memory or timeout leaves its
# input in BUILD_DIR/fuzz-work/<target>/findings/; the script prints one summary line per
# target (runs, coverage, findings of this run) and exits 1 when any target has a finding.
# FUZZ_NICE (default 19) sets the niceness, so fuzzing only takes idle CPU.
set -uo pipefail

if [ $# -lt 2 ]; then
  echo "usage: $0 BUILD_DIR SECONDS [TARGET...]" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
seconds=$2
shift 2
source_dir=$(cd "$(dirname "$0")/.." && pwd)
nice_level=${FUZZ_NICE:-19}
# Images are fuzzed under a 4-megapixel ceiling (default 2^28): a 500-byte EXR may declare a data
# window within the default ceiling, which the reader then allocates (up to 1 GB, legitimately:
# docs/reliability.md "Resource ceilings"); under ASan that takes longer than the per-input time
# limit and hides the parser bugs the run is for. The ceiling checks are tested in core/limits_test.
export PAW4D_MAX_IMAGE_PIXELS=${PAW4D_MAX_IMAGE_PIXELS:-4194304}

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for binary in "$build"/fuzz/fuzz_*; do
    [ -x "$binary" ] && targets+=("$(basename "$binary" | sed 's/^fuzz_//')")
  done
fi
if [ ${#targets[@]} -eq 0 ]; then
  echo "run-fuzzers: no fuzz_* binaries in $build/fuzz (configure with -DPAW4D_FUZZ=ON and build target paw4d_fuzzers)" >&2
  exit 2
fi

failed=0
for target in "${targets[@]}"; do
  binary="$build/fuzz/fuzz_$target"
  work="$build/fuzz-work/$target"
  mkdir -p "$work/corpus" "$work/findings"
  cp -n "$source_dir/fuzz/corpus/$target/"* "$work/corpus/" 2>/dev/null || true
  dict=()
  [ -f "$source_dir/fuzz/dict/$target.dict" ] && dict=(-dict="$source_dir/fuzz/dict/$target.dict")
  log="$work/fuzz-$(date +%Y%m%d-%H%M%S).log"
  start=$(date +%s)
  marker="$work/.run-started"
  touch "$marker"  # findings of earlier runs stay in findings/ but are not counted again
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
    nice -n "$nice_level" "$binary" "${dict[@]}" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -max_len=16384 -print_final_stats=1 -artifact_prefix="$work/findings/" "$work/corpus" >"$log" 2>&1
  rc=$?
  elapsed=$(( $(date +%s) - start ))
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  findings=$(find "$work/findings" -type f -newer "$marker" | wc -l)
  echo "$target: ${elapsed}s, ${runs:-0} runs, cov ${cov:-?} edges, ft ${ft:-?}, $findings findings, exit $rc (log $log)"
  if [ $rc -ne 0 ] || [ "$findings" -ne 0 ]; then failed=1; fi
done
exit $failed
