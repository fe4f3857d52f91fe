#!/usr/bin/env bash
# Bounded fuzzing of every parser (URDF, MJCF, MVNX, BVH, mapping files, the MVN stream) with libFuzzer, in the
# sanitizer build (build-sanitize/, made by scripts/sanitize.sh). Fails on any crash, hang,
# leak, sanitizer report or unexpected exception; the input that did it is kept in
# build-sanitize/fuzz/findings/ and named in the output. The targets run side by side, as many
# as there are cores.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]     default 60; a longer local run: scripts/fuzz.sh 3600
# The corpus grows in build-sanitize/fuzz/corpus/<target>/ across local runs; it starts from the
# shipped models and configs and from fuzz/seeds/.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-60}"
build="$root/build-sanitize"
[ -x "$build/fuzz/retarget_fuzz_bvh" ] || { echo "fuzz: build first (scripts/sanitize.sh)" >&2; exit 2; }
corpus="$build/fuzz/corpus"
findings="$build/fuzz/findings"
mkdir -p "$corpus"/{urdf,mjcf,mvnx,bvh,mapping,mvn_stream} "$findings"
cp "$root"/models/*.urdf "$corpus/urdf/"
cp "$root"/configs/*.yaml "$corpus/mapping/"
cp "$root"/fuzz/seeds/mjcf/* "$corpus/mjcf/"
cp "$root"/fuzz/seeds/mvnx/* "$corpus/mvnx/"
cp "$root"/fuzz/seeds/bvh/* "$corpus/bvh/"
cp "$root"/fuzz/seeds/mvn_stream/* "$corpus/mvn_stream/"
declare -A dictionary=([urdf]=xml [mjcf]=mjcf [mvnx]=xml [bvh]=bvh [mapping]=yaml [mvn_stream]=mvn_stream)
# One target; its verdict goes to $build/fuzz/<target>.verdict, printed in order at the end.
fuzz_one() {
  local target=$1 log="$build/fuzz/$1.log" runs
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0" \
     "$build/fuzz/retarget_fuzz_$target" -max_total_time="$seconds" -timeout=10 \
       -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/$target-" \
       -dict="$root/fuzz/dictionaries/${dictionary[$target]}.dict" "$corpus/$target" \
       >"$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz $target: clean, $runs inputs in ${seconds} s" >"$build/fuzz/$target.verdict"
  else
    { echo "fuzz $target: FINDING (log: $log)"
      grep -E 'ERROR|SUMMARY|Test unit written|terminate|what\(\)' "$log" | head -20
    } >"$build/fuzz/$target.verdict"
    return 1
  fi
}
# Each target still gets SECONDS of one core.
targets=(urdf mjcf mvnx bvh mapping mvn_stream)
parallel=$(nproc)
status=0
for ((first = 0; first < ${#targets[@]}; first += parallel)); do
  pids=()
  for target in "${targets[@]:first:parallel}"; do
    fuzz_one "$target" &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do wait "$pid" || status=1; done
done
for target in "${targets[@]}"; do
  if grep -q FINDING "$build/fuzz/$target.verdict"; then cat "$build/fuzz/$target.verdict" >&2
  else cat "$build/fuzz/$target.verdict"; fi
done
exit $status
