#!/bin/bash
# Issue 12's ratio, the server's CPU per stylised frame over the offline converter's, measured
# in one run: the load test and the offline benchmark take turns every few seconds, so both
# see the same machine (these machines' speed drifts by 1.5x within minutes, which a server
# round followed by an offline round does not cancel).
#
# Starts SERVER on 127.0.0.1:50079 (metrics on :9479) and one long `motionstyle-client
# loadtest` of 64 streams as fast as possible in 8-frame messages against the load test's
# three dataset-2 styles (as bench/server_loadtest.sh). Then, ROUNDS times: the server's CPU
# seconds and stylised frames over SLICE seconds of load (its own metrics), the client paused
# (SIGSTOP: the server idles), offline `BM_Stylize/300/300` on one core (bench/stylize_bench,
# cores 0 and 1 in turn), the client resumed. Prints each round and the median and mean of
# the rounds' ratios. Extra arguments go to loadtest (--frame-format quaternions, ...). From
# the repository root:
#
#   MOTIONSTYLE_DATA=../shared/data bench/server_over_offline.sh build/server/motionstyle-server 10
#   MOTIONSTYLE_DATA=../shared/data bench/server_over_offline.sh build/server/motionstyle-server 10 --frame-format quaternions
#
# CLIENT=... and BENCH=... for other builds of the client and of stylize_bench; SLICE=3 by default.
set -euo pipefail
if [ $# -lt 2 ] || [ "$1" = "--help" ]; then
  sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
SERVER=$1 ROUNDS=$2
shift 2
D=${MOTIONSTYLE_DATA:-../shared/data}/bandai/dataset-2
CLIENT=${CLIENT:-build/client/motionstyle-client}
BENCH=${BENCH:-build/bench/stylize_bench}
SLICE=${SLICE:-3}
[ -f "$D/dataset-2_walk_normal_001.bvh" ] || { echo "server_over_offline: no dataset-2 under $D (set MOTIONSTYLE_DATA)" >&2; exit 1; }
[ -x "$BENCH" ] || { echo "server_over_offline: no $BENCH (cmake --build build --target stylize_bench)" >&2; exit 1; }
"$SERVER" --listen 127.0.0.1:50079 --metrics 127.0.0.1:9479 --max-streams 1024 > /tmp/server_over_offline-server.log 2>&1 &
SPID=$!
CPID=
trap '[ -n "$CPID" ] && kill -CONT $CPID 2>/dev/null && kill $CPID 2>/dev/null; kill $SPID 2>/dev/null; wait 2>/dev/null || true' EXIT
sleep 2
"$CLIENT" --server 127.0.0.1:50079 loadtest --streams 64 --duration 100000 --frames-per-message 8 \
  --styles "$D/dataset-2_walk_active_001.bvh,$D/dataset-2_walk_elderly_001.bvh,$D/dataset-2_walk_masculine_001.bvh" \
  --in "$D/dataset-2_walk_normal_001.bvh" "$@" > /tmp/server_over_offline-client.log 2>&1 &
CPID=$!
sleep 4  # the streams' ramp and warm-up
# The server's CPU seconds and stylised frames, from its Prometheus text.
counters() {
  python3 -c "
import urllib.request
text = urllib.request.urlopen('http://127.0.0.1:9479/metrics', timeout=5).read().decode()
def value(name):
    return sum(float(l.split()[-1]) for l in text.splitlines() if l.startswith(name) and not l.startswith('#'))
print(value('process_cpu_seconds_total'), value('motionstyle_stylized_frames_total'))"
}
RATIOS=()
for ((r = 1; r <= ROUNDS; ++r)); do
  kill -0 $CPID 2>/dev/null || { echo "server_over_offline: the load test ended:" >&2; tail -5 /tmp/server_over_offline-client.log >&2; exit 1; }
  read -r cpu0 frames0 < <(counters)
  sleep "$SLICE"
  read -r cpu1 frames1 < <(counters)
  kill -STOP $CPID
  sleep 0.3  # the server's last messages
  offline_ms=$(taskset -c $((r % 2)) "$BENCH" --benchmark_filter='BM_Stylize/300/300$' --benchmark_min_time=0.5 2>/dev/null |
               awk '/^BM_Stylize/ {print $4}')
  kill -CONT $CPID
  line=$(python3 -c "
cpu, frames, off = $cpu1 - $cpu0, $frames1 - $frames0, $offline_ms * 1000 / 300
server = 1e6 * cpu / frames
print('%.1f %.1f %.3f %.0f' % (server, off, server / off, frames / $SLICE))")
  read -r server_us offline_us ratio fps <<< "$line"
  RATIOS+=("$ratio")
  echo "round $r: server $server_us us a frame ($fps frames/s), offline $offline_us us a frame: ${ratio}x"
done
python3 -c "
import statistics, sys
r = [float(x) for x in sys.argv[1:]]
print('server over offline, %d rounds: median %.2fx, mean %.2fx, %.2f-%.2fx, %d at or under 1.5x' %
      (len(r), statistics.median(r), statistics.mean(r), min(r), max(r), sum(x <= 1.5 for x in r)))" "${RATIOS[@]}"
