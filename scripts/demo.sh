#!/usr/bin/env bash
# The README's demo command: builds, then runs the demo on the shipped models.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh"
"$root/build/examples/retarget_demo" "$@"
