#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, starts the gRPC server on the
# bundled default model and streams a walk through it with the client, frame by frame, in
# the manner and timing of another walk; then the offline converter's quality report, the
# animated 3D viewer of style, source and both results (out/viewer.html) and a pose strip.
#
#   deploy/demo.sh [SOURCE.bvh STYLE.bvh]    default: the bundled examples/ normal and active
#                                             walks; any humanoid rig works
#   MOTIONSTYLE_DEMO_PORT=50051               the port the demo server listens on
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target motionstyle motionstyle-server motionstyle-client
source_clip=${1:-examples/dataset-2_walk_normal_001.bvh}
style_clip=${2:-examples/dataset-2_walk_active_001.bvh}
for clip in "$source_clip" "$style_clip"; do
  [ -f "$clip" ] || { echo "demo: $clip: no such file (deploy/demo.sh SOURCE.bvh STYLE.bvh)" >&2; exit 1; }
done
mkdir -p out
port=${MOTIONSTYLE_DEMO_PORT:-50051}
client="build/client/motionstyle-client --server 127.0.0.1:$port"

build/server/motionstyle-server --listen "127.0.0.1:$port" --store out/styles > out/server.log 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
  $client health >/dev/null 2>&1 && break
  kill -0 $server 2>/dev/null || { cat out/server.log; echo "demo: the server did not start" >&2; exit 1; }
  sleep 0.1
done
$client info | head -6
echo "demo: streaming $(basename "$source_clip") through the server in the style of $(basename "$style_clip")"
$client stylize --style "$style_clip" --in "$source_clip" --out out/streamed.bvh --realtime \
    --time-map out/streamed_time_map.csv
build/engine/motionstyle stylize --source "$source_clip" --style "$style_clip" --out out/stylized.bvh \
    --time-map out/time_map.csv
build/engine/motionstyle evaluate out/streamed.bvh --source "$source_clip" --style "$style_clip"
build/engine/motionstyle render "$style_clip" "$source_clip" out/stylized.bvh out/streamed.bvh \
    --labels style,source,offline,streamed --out out/strip.svg --frames 120 --every 6 \
    --html out/viewer.html --source source --style style --time-map offline=out/time_map.csv \
    --time-map streamed=out/streamed_time_map.csv
echo "demo: out/streamed.bvh (through the server), out/stylized.bvh (offline), out/viewer.html (animated, open it in a browser), out/strip.svg (for documents)"
