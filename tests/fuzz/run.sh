#!/usr/bin/env bash
# Runs each libFuzzer target for a bounded time from its committed seed corpus:
#   tests/fuzz/run.sh BIN_DIR SECONDS_PER_TARGET [TARGET...]
# New inputs go to a scratch folder (the committed corpus is only read); a crash, leak, hang
# (-timeout) or allocation past -rss_limit_mb leaves its reproducer in build-asan/fuzz-artifacts/
# and fails the run. Prints one line per target and a closing "N passed, N failed".
set -uo pipefail
bin=${1:?BIN_DIR}
seconds=${2:?SECONDS_PER_TARGET}
shift 2
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_client_message fuzz_delta fuzz_scene fuzz_cluster_wire)
here=$(cd "$(dirname "$0")" && pwd)
artifacts=$(cd "$bin/.." && pwd)/fuzz-artifacts
mkdir -p "$artifacts"
export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$here/../lsan.supp:print_suppressions=0"
passed=0 failed=0
for target in "${targets[@]}"; do
  scratch=$(mktemp -d)
  log=$artifacts/$target.log
  "$bin/$target" -seed=1 -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -max_len=65536 \
    -print_final_stats=1 -artifact_prefix="$artifacts/$target-" "$scratch" "$here/corpus/$target" >"$log" 2>&1
  rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  if [ $rc -eq 0 ]; then
    passed=$((passed + 1))
    echo "fuzz: $target: ${runs:-?} inputs in $seconds s, no crash"
  else
    failed=$((failed + 1))
    echo "fuzz: $target: FAILED (exit $rc); reproducer and log in $artifacts/"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -10
  fi
  rm -rf "$scratch"
done
echo "fuzz: $passed passed, $failed failed"
[ $failed -eq 0 ]
