#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang and runs each for a bounded time.
#   tests/fuzz/run.sh [--build-only | --no-build] BUILD_DIR [SECONDS [TARGET...]]
# BUILD_DIR gets the binaries, the seed corpus (from tests/fuzz/seeds/*.hex, one input per
# line) and the corpus each run grows. SECONDS (default 5) per target; all targets by default.
# Exit status: 0 no finding, 1 a finding (the crashing input is in BUILD_DIR/findings/), 2 usage.
# A long run: tests/fuzz/run.sh --no-build build/fuzz 0 fuzz_mit -- -runs=10000000
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
mode=all
case "${1:-}" in --build-only|--no-build) mode=${1#--}; shift ;; esac
[ $# -ge 1 ] || { echo "usage: $0 [--build-only|--no-build] BUILD_DIR [SECONDS [TARGET...]] [-- LIBFUZZER_ARGS]" >&2; exit 2; }
build=$1; shift
seconds=${1:-5}; [ $# -gt 0 ] && shift
targets=(); extra=()
while [ $# -gt 0 ]; do
  if [ "$1" = "--" ]; then shift; extra=("$@"); break; fi
  targets+=("$1"); shift
done
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_mit fuzz_gm6020 fuzz_odrive fuzz_dronecan_messages fuzz_dronecan_receiver)

if [ "$mode" != "no-build" ]; then
  cxx=${CXX:-$(command -v clang++-14 || command -v clang++)}
  generator=(); command -v ninja >/dev/null && generator=(-G Ninja)
  cmake -S "$here" -B "$build" "${generator[@]}" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=None >/dev/null
  cmake --build "$build" -j 2
fi
[ "$mode" = "build-only" ] && exit 0

status=0
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t; seeds=$build/seeds/$t
  mkdir -p "$corpus" "$seeds" "$build/findings"
  if [ -f "$here/seeds/$t.hex" ]; then
    i=0
    while read -r hex; do
      [ -n "$hex" ] && [ "${hex:0:1}" != "#" ] || continue
      printf "$(printf '%s' "$hex" | sed 's/[^0-9A-Fa-f]//g; s/../\\x&/g')" > "$seeds/$i"
      i=$((i + 1))
    done < "$here/seeds/$t.hex"
  fi
  # Inputs of a few dozen frames: longer ones add little coverage and cost many executions.
  max_len=256; [ "$t" = fuzz_dronecan_receiver ] && max_len=1024
  args=(-max_len=$max_len -print_final_stats=1 -artifact_prefix="$build/findings/$t-")
  [ "$seconds" = 0 ] || args+=(-max_total_time="$seconds")
  echo "== $t"
  if ! "$build/$t" "${args[@]}" "${extra[@]}" "$corpus" "$seeds" 2> "$build/$t.log"; then
    status=1
    tail -n 40 "$build/$t.log"
  else
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb|^Done" "$build/$t.log" || true
  fi
done
exit $status
