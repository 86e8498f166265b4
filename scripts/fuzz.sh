#!/usr/bin/env bash
# The fuzz run (tests/fuzz/): builds the libFuzzer targets with clang under ASan and UBSan in
# build/fuzz, then for each file reader replays its whole corpus (tests/fuzz/corpus/<name>/: the
# seeds and the regression inputs of issue 16) and fuzzes it for FUZZ_SECONDS (default 20) from
# there. Any crash, leak, undefined behaviour, out-of-memory or input slower than 10 s fails the
# run; the input is kept in build/fuzz/artifacts/. New corpus entries go to build/fuzz/corpus/,
# never into the repository.
#   scripts/fuzz.sh                 build, replay every corpus, fuzz each target 20 s
#   FUZZ_SECONDS=0 scripts/fuzz.sh  build and replay the corpora only
#   scripts/fuzz.sh y4m script      only these targets
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-20}"
build="${FUZZ_BUILD_DIR:-build/fuzz}"
jobs="${JOBS:-$(nproc)}"
all=(pgm y4m y4m_source config goal camera font script)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (scripts/setup.sh installs clang)" >&2; exit 1; }
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" \
  -DTELEAID_FUZZ=ON -DTELEAID_BUILD_TESTS=OFF -DTELEAID_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" --parallel "$jobs" --target "${targets[@]/#/fuzz_}"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
mkdir -p "$build/artifacts"
status=0
printf '%-8s %8s %10s %8s %6s\n' target inputs execs seconds result
for t in "${targets[@]}"; do
  seeds="tests/fuzz/corpus/$t"
  work="$build/corpus/$t"
  mkdir -p "$work"
  log="$build/fuzz_$t.log"
  inputs=$(find "$seeds" -type f | wc -l)
  start=$(date +%s.%N)
  result=ok
  # Every corpus input once, then (when seconds > 0) fuzzing from them.
  if ! "$build/fuzz_$t" -runs=0 -timeout=10 -rss_limit_mb=2048 "$seeds" >"$log" 2>&1; then
    result=CORPUS-FAILED
  elif [ "$seconds" -gt 0 ] && ! "$build/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" "$work" "$seeds" >>"$log" 2>&1; then
    result=FAILED
  fi
  end=$(date +%s.%N)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo 0)
  printf '%-8s %8s %10s %8s %6s\n' "$t" "$inputs" "${execs:-0}" "$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')" "$result"
  if [ "$result" != ok ]; then
    status=1
    tail -n 40 "$log" >&2
  fi
done
exit "$status"
