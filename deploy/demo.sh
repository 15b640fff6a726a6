#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, and runs the main job on the
# bundled default model. Today that is the engine's round trip (BVH -> features -> latents
# -> features -> BVH) of a clip; the style converter and the server build on it.
#
#   deploy/demo.sh [CLIP.bvh]    default clip: a normal walk from $MOTIONSTYLE_DATA
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target motionstyle
data=${MOTIONSTYLE_DATA:-$(pwd)/../shared/data}
clip=${1:-$(ls "$data"/bandai/dataset-2/dataset-2_walk_normal_*.bvh 2>/dev/null | head -1 || true)}
if [ -z "$clip" ] || [ ! -f "$clip" ]; then
  echo "demo: give a BVH clip on the model's skeleton (deploy/demo.sh CLIP.bvh), or set MOTIONSTYLE_DATA" >&2
  exit 1
fi
mkdir -p out
build/engine/motionstyle info | head -8
build/engine/motionstyle reconstruct --in "$clip" --out out/reconstructed.bvh
echo "demo: compare $clip with out/reconstructed.bvh in any BVH viewer"
