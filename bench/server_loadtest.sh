#!/bin/bash
# The capacity figures' load test (bench/RESULTS.md, "Capacity"): starts SERVER on
# 127.0.0.1:50079 (metrics on :9479, --max-streams 1024), runs motionstyle-client loadtest with
# STREAMS streams for SECONDS seconds against three dataset-2 walking styles with a normal walk
# as input, then prints one line: frames/s, latency p50/p90/p99/max (ms), errors, the server's
# CPU microseconds per stylised frame and cores busy (from its own metrics). Extra arguments go
# to loadtest (--realtime, --frames-per-message N, ...). Run from the repository root:
#
#   MOTIONSTYLE_DATA=../shared/data bench/server_loadtest.sh build/server/motionstyle-server 64 20
#   MOTIONSTYLE_DATA=../shared/data bench/server_loadtest.sh build/server/motionstyle-server 256 300 --realtime
#
# The client is build/client/motionstyle-client (CLIENT=... for another); the full table and
# JSON go to /tmp/loadtest.out and /tmp/loadtest.json, the server's log to /tmp/loadtest-server.log.
set -euo pipefail
if [ $# -lt 3 ] || [ "$1" = "--help" ]; then
  sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
SERVER=$1 STREAMS=$2 SECONDS_=$3
shift 3
D=${MOTIONSTYLE_DATA:-../shared/data}/bandai/dataset-2
CLIENT=${CLIENT:-build/client/motionstyle-client}
[ -f "$D/dataset-2_walk_normal_001.bvh" ] || { echo "server_loadtest: no dataset-2 under $D (set MOTIONSTYLE_DATA)" >&2; exit 1; }
"$SERVER" --listen 127.0.0.1:50079 --metrics 127.0.0.1:9479 --max-streams 1024 > /tmp/loadtest-server.log 2>&1 &
PID=$!
trap 'kill $PID 2>/dev/null; wait $PID 2>/dev/null || true' EXIT
sleep 2
rm -f /tmp/loadtest.json
"$CLIENT" --server 127.0.0.1:50079 loadtest --streams "$STREAMS" --duration "$SECONDS_" \
  --styles "$D/dataset-2_walk_active_001.bvh,$D/dataset-2_walk_elderly_001.bvh,$D/dataset-2_walk_masculine_001.bvh" \
  --in "$D/dataset-2_walk_normal_001.bvh" --server-metrics 127.0.0.1:9479 --json /tmp/loadtest.json "$@" > /tmp/loadtest.out 2>&1 \
  || { tail -5 /tmp/loadtest.out >&2; exit 1; }
python3 -c "import json
d=json.load(open('/tmp/loadtest.json')); L=d['latency_ms']; s=d['server']
print('fps %.0f p50 %.2f p90 %.2f p99 %.2f max %.1f errors %s cpu_us %.1f cores %.2f' % (d['frames_per_second'], L['p50'], L['p90'], L['p99'], L['max'], d['errors'], s['cpu_us_per_frame'], s['cores']))"
