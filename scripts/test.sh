#!/usr/bin/env bash
# The README's test command (and what .ci/run calls): installs what is missing, builds, runs the
# whole test suite (the report's browser test included), then the same suite under
# AddressSanitizer + UndefinedBehaviorSanitizer and a bounded fuzzing of every parser
# (scripts/sanitize.sh; FUZZ_SECONDS per fuzz target, 30 by default here).
#   RETARGET_QUICK=1 scripts/test.sh     skips the sanitizer build and the fuzzing
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup-browser.sh"
"$root/scripts/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "$(nproc)" --timeout 1200)
if [ "${RETARGET_QUICK:-0}" != 1 ]; then
  FUZZ_SECONDS="${FUZZ_SECONDS:-30}" "$root/scripts/sanitize.sh"
fi
