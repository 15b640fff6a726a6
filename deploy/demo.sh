#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, and runs the main job on the
# bundled default model: a walk converted to another style's manner and timing, with its
# quality report and a pose strip to look at.
#
#   deploy/demo.sh [SOURCE.bvh STYLE.bvh]    default: a normal and an active walk from
#                                             $MOTIONSTYLE_DATA (default ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target motionstyle
data=${MOTIONSTYLE_DATA:-$(pwd)/../shared/data}
pick() { ls "$data"/bandai/dataset-2/dataset-2_walk_"$1"_*.bvh 2>/dev/null | head -1 || true; }
source_clip=${1:-$(pick normal)}
style_clip=${2:-$(pick active)}
if [ -z "$source_clip" ] || [ ! -f "$source_clip" ] || [ -z "$style_clip" ] || [ ! -f "$style_clip" ]; then
  echo "demo: give two BVH clips on the model's skeleton (deploy/demo.sh SOURCE.bvh STYLE.bvh)," \
       "or set MOTIONSTYLE_DATA to the shared data folder" >&2
  exit 1
fi
mkdir -p out
ms=build/engine/motionstyle
$ms info | head -4
$ms stylize --source "$source_clip" --style "$style_clip" --out out/stylized.bvh --time-map out/time_map.csv
$ms stylize --source "$source_clip" --style "$style_clip" --rigid --out out/rigid.bvh
$ms evaluate out/stylized.bvh --source "$source_clip" --style "$style_clip"
$ms render --out out/strip.svg "$style_clip" "$source_clip" out/rigid.bvh out/stylized.bvh \
    --labels style,source,rigid,elastic --frames 120 --every 6
echo "demo: out/stylized.bvh (open in any BVH viewer), out/strip.svg (in a browser), out/time_map.csv"
