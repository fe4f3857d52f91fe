#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (leaks included),
# built with clang in build-sanitize/ together with the libFuzzer targets, then the bounded
# fuzzing (scripts/fuzz.sh, FUZZ_SECONDS per target, default 60). -O1 with line tables only:
# reports still name file and line, and the units compile a quarter faster than with full -g.
# The compile-only checks (headers on their own, the install consumer, compile failures) run in
# the main build only.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup.sh" clang libclang-rt-14-dev
flags="-O1 -gline-tables-only -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
cmake -S "$root" -B "$root/build-sanitize" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_CXX_FLAGS_DEBUG="" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DRETARGET_BUILD_BENCHMARKS=OFF -DRETARGET_BUILD_FUZZERS=ON \
  -DRETARGET_PACKAGING_CHECKS=OFF >/dev/null
cmake --build "$root/build-sanitize" -j "$(nproc)"
cd "$root/build-sanitize"
# The fault stream runs 10⁵ steps here (10⁶ in the normal build): the sanitizers cost ~20×.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0" \
  RETARGET_FAULT_STEPS=100000 \
  ctest --output-on-failure -j "$(nproc)" --timeout 1200
"$root/scripts/fuzz.sh" "${FUZZ_SECONDS:-60}"
