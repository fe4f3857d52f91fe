#!/usr/bin/env bash
# Runs two builds of the `retarget` command over the same clips, robots and options and checks
# that they write byte-identical files (the joint CSVs, and the printed summaries but for their
# step times). For
# changes that must not change behaviour: build the old commit elsewhere, then
#   scripts/compare_outputs.sh OLD/build/retarget build/retarget [DATA_DIR]
# DATA_DIR holds robots/ and motions/ (default: ../shared/data beside the repository); without
# it only the shipped humanoid and the demo are compared. Exit 0 when every file matches.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
old="$(realpath "$1")"
new="$(realpath "$2")"
data="${3:-$root/../shared/data}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

runs=()  # "name|robot|map|motion|flags"
add() { runs+=("$1|$2|$3|$4|$5"); }
humanoid="$root/models/retarget_humanoid.urdf"
if [ -d "$data/robots" ]; then
  bvh="$data/motions/bvh"
  mvnx="$data/motions/mvnx"
  icub="$data/robots/icub/iCubGazeboV2_5.urdf"
  atlas="$data/robots/atlas/atlas_convex_hull.urdf"
  nao="$data/robots/nao/nao_V50.urdf"
  baxter="$data/robots/baxter/baxter.urdf"
  human66="$data/robots/human/humanSubject01_66dof.urdf"
  for clip in 02_01 05_06 05_14_daz 10_02_daz 131_03 13_26 13_32_daz 16_36_daz; do
    add "icub-$clip" "$icub" icub "$bvh/$clip.bvh" ""
    add "atlas-$clip" "$atlas" atlas "$bvh/$clip.bvh" ""
  done
  for clip in 02_01 05_14_daz 10_02_daz; do
    add "icub-balance-$clip" "$icub" icub "$bvh/$clip.bvh" "--contacts --balance"
    add "atlas-balance-$clip" "$atlas" atlas "$bvh/$clip.bvh" "--contacts --balance"
  done
  add icub-converge "$icub" icub "$bvh/13_26.bvh" "--converge"
  add icub-smooth "$icub" icub "$bvh/16_36_daz.bvh" "--smooth 0.05 --max-jump 0.5"
  add icub-base "$icub" icub "$bvh/13_32_daz.bvh" "--base-position --contacts"
  add icub-rate "$icub" icub "$bvh/13_26.bvh" "--rate 600"
  add icub-skewvee "$icub" icub "$bvh/02_01.bvh" "--error-map skewvee"
  add icub-quaternion "$icub" icub "$bvh/02_01.bvh" "--error-map quaternion"
  add icub-mvnx "$icub" icub "$mvnx/test_mocap.mvnx" ""
  add icub-meri "$icub" icub "$mvnx/Meri-020.mvnx" ""
  add nao-13_26 "$nao" nao "$bvh/13_26.bvh" ""
  add nao-mvnx "$nao" nao "$mvnx/test_mocap.mvnx" ""
  add baxter-13_26 "$baxter" baxter "$bvh/13_26.bvh" ""
  add human66-mvnx "$human66" human66 "$mvnx/test_mocap.mvnx" ""
  add humanoid-balance "$humanoid" retarget_humanoid "$mvnx/Meri-020.mvnx" "--contacts --balance"
  add humanoid-meri "$humanoid" retarget_humanoid "$mvnx/Meri-020.mvnx" "--base-position --smooth 0.03"
else
  echo "compare_outputs: $data not found: comparing the demo only" >&2
fi

status=0
compare() {  # name, then the command's arguments after the binary
  local name="$1"
  shift
  for side in old new; do
    local bin="$old"
    [ "$side" = new ] && bin="$new"
    mkdir -p "$work/$side"
    local args=()
    for a in "$@"; do args+=("${a//@OUT@/$work/$side/$name}"); done
    if ! "$bin" "${args[@]}" >"$work/$side/$name.log" 2>&1; then
      echo "FAIL $name: the $side build failed:" >&2
      tail -3 "$work/$side/$name.log" >&2
      status=1
      return
    fi
  done
  # The printed summary too, but for its wall-clock figures (step times) and the progress bar
  # (which an older build wrote even to a file).
  for side in old new; do
    grep -v "step time\|^  wrote \|\] *[0-9]*%" "$work/$side/$name.log" >"$work/$side/$name.summary" || true
  done
  local files=0
  for f in "$work/old/$name".*; do
    case "$f" in *.log) continue ;; esac
    files=$((files + 1))
    local g="$work/new/$(basename "$f")"
    if [ -f "$f" ] && ! cmp -s "$f" "$g"; then
      echo "DIFF $name: $(basename "$f") differs" >&2
      status=1
      return
    fi
  done
  echo "same $name ($files files)"
}

compare demo demo --out @OUT@.csv
for run in "${runs[@]}"; do
  IFS='|' read -r name robot map motion flags <<<"$run"
  # shellcheck disable=SC2086
  compare "$name" run --robot "$robot" --map "$root/configs/$map.yaml" --motion "$motion" \
    --out @OUT@.csv $flags
done
[ "$status" -eq 0 ] && echo "compare_outputs: every file identical (${#runs[@]} runs + demo)"
exit "$status"
