#!/usr/bin/env bash
# The README's demo command: builds what the demo runs (the demo, the host loop and the
# `retarget` command, not the test suite), then runs the demo on the shipped models.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh" retarget_demo retarget_host_loop retarget_cli
"$root/build/examples/retarget_demo" "$@"
if [ $# -eq 0 ]; then
  echo
  echo "== retargeting a procedural person onto the humanoid, 200 Hz (examples/host_loop.cpp) =="
  "$root/build/examples/retarget_host_loop" 5
fi
