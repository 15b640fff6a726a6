#!/usr/bin/env bash
# The honest check that a fresh Debian 12 machine needs nothing but what the project
# installs: debootstraps a minimal bookworm root, copies the repository into it and runs,
# inside a chroot, the Dockerfile's steps (deploy/install-deps.sh, the Release configure,
# build and install of motionstyle-server and motionstyle-client, then the runtime checks:
# the installed server starts, `motionstyle-client health` says SERVING and one clip is
# stylised). Prints the time of every step and PASS or FAIL. Docker does not run on the
# build machines; this runs what the Dockerfile's RUN lines run.
#
#   sudo deploy/chroot-check.sh [--root DIR] [--reuse] [--until deps|build] [--readme] [--keep]
#
#   --root DIR    where the chroot lives (default /var/tmp/motionstyle-chroot)
#   --reuse       keep an existing root from an earlier run (skips debootstrap)
#   --until STEP  stop with PASS after that step: deps (debootstrap + install-deps) or build
#   --readme      also run the README's two commands inside (deploy/test.sh, deploy/demo.sh)
#   --keep        leave the root in place afterwards (default: removed on PASS)
#   --git         copy `git archive HEAD` instead of the working tree (build dirs excluded)
#   --mirror URL  the Debian mirror to debootstrap from (default: the host's apt sources)
#
# The stylisation uses two clips from $MOTIONSTYLE_DATA (default ../shared/data); without
# them that step is skipped and said so (the README's commands inside need no ../shared:
# the real-data tests skip and the demo uses the bundled examples/). Needs root and the host's
# own Debian mirror, read from its apt sources (/etc/apt/sources.list and
# /etc/apt/sources.list.d: the first bookworm "deb" line or deb822 URIs; --mirror URL
# overrides); installs debootstrap on the host when missing.
# Takes roughly: debootstrap 2-4 min, install-deps 3-6 min, build 10-20 min on 2 cores.
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
root=/var/tmp/motionstyle-chroot
reuse=0 until=all readme=0 keep=0 use_git=0
mirror=""
while [ $# -gt 0 ]; do
  case "$1" in
    --root) root=$2; shift 2 ;;
    --reuse) reuse=1; shift ;;
    --until) until=$2; shift 2 ;;
    --readme) readme=1; shift ;;
    --keep) keep=1; shift ;;
    --git) use_git=1; shift ;;
    --mirror) mirror=$2; shift 2 ;;
    -h|--help) sed -n '2,27p' "$0"; exit 0 ;;
    *) echo "chroot-check: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
# The host's own mirror: the first Debian archive its apt sources name (one-line or deb822).
host_mirror() {
  local line
  line=$(grep -hsE '^\s*deb\s+(\[[^]]*\]\s+)?[a-z]+://[^ ]+\s+bookworm(\s|$)' /etc/apt/sources.list /etc/apt/sources.list.d/*.list \
    | head -n 1 | sed -E 's/^\s*deb\s+(\[[^]]*\]\s+)?//' | awk '{print $1}')
  if [ -z "$line" ]; then
    line=$(awk 'BEGIN{RS=""} /Suites:[^\n]*bookworm([ \n]|$)/ && !/debian-security/ {
             for (i = 1; i <= NF; i++) if ($i == "URIs:") { print $(i + 1); exit } }' /etc/apt/sources.list.d/*.sources 2>/dev/null)
  fi
  echo "$line"
}
[ -n "$mirror" ] || mirror=$(host_mirror)
if [ -z "$mirror" ]; then
  echo "chroot-check: no bookworm mirror in /etc/apt/sources.list*: give one with --mirror URL" >&2
  exit 2
fi
[ "$(id -u)" -eq 0 ] || { echo "chroot-check: run as root (it debootstraps and mounts)" >&2; exit 2; }
case "$until" in deps|build|all) ;; *) echo "chroot-check: --until deps|build" >&2; exit 2 ;; esac

start=$(date +%s)
step_start=$start
timings=()
step() {
  local now; now=$(date +%s)
  [ -n "${current:-}" ] && timings+=("$(printf '%-28s %5d s' "$current" $((now - step_start)))")
  current=$1; step_start=$now
  echo; echo "=== chroot-check: $1 ($((now - start)) s in)"
}
mounted=()
server_pid=""
result=FAIL
cleanup() {
  local rc=$?
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null && wait "$server_pid" 2>/dev/null || true
  for ((i=${#mounted[@]}-1; i>=0; i--)); do
    umount "${mounted[$i]}" 2>/dev/null || umount -l "${mounted[$i]}" 2>/dev/null || true
  done
  step "done"
  echo; echo "step timings:"; printf '  %s\n' "${timings[@]}"
  if [ "$result" = PASS ] && [ "$keep" -eq 0 ] && [ "$reuse" -eq 0 ]; then
    # Only after every mount is gone: never rm -rf through a bind mount.
    if ! grep -q " $root/" /proc/mounts; then rm -rf "$root"; fi
  fi
  echo "chroot-check: $result (total $(( $(date +%s) - start )) s; root: $root)"
  [ "$result" = PASS ] && exit 0
  exit $(( rc == 0 ? 1 : rc ))
}
trap cleanup EXIT
trap 'exit 130' INT TERM

bind() {  # bind SRC DEST-inside-root
  mkdir -p "$root$2"
  mount --bind "$1" "$root$2"
  mounted+=("$root$2")
}
in_root() { chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
              LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"; }

step "debootstrap bookworm (minbase)"
if ! command -v debootstrap >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap
fi
if [ "$reuse" -eq 1 ] && [ -x "$root/bin/bash" ]; then
  echo "reusing $root"
else
  if grep -q " $root/" /proc/mounts; then echo "chroot-check: $root has mounts left; unmount them first" >&2; exit 1; fi
  rm -rf "$root"
  debootstrap --variant=minbase bookworm "$root" "$mirror"
fi
cp /etc/resolv.conf "$root/etc/resolv.conf"
bind /proc /proc
bind /sys /sys
bind /dev /dev
bind /dev/pts /dev/pts

step "copy the repository"
rm -rf "$root/src" && mkdir -p "$root/src"
if [ "$use_git" -eq 1 ]; then
  git -C "$repo" archive HEAD | tar -C "$root/src" -xf -
else
  tar -C "$repo" --exclude='./build*' --exclude='./out' --exclude='./.git' --exclude='./cmake-build-*' -cf - . |
    tar -C "$root/src" -xf -
fi
du -sh "$root/src" | cut -f1

step "deploy/install-deps.sh --build (the Dockerfile's build stage)"
in_root /bin/bash -c 'cd /src && deploy/install-deps.sh --build'
if [ "$until" = deps ]; then result=PASS; exit 0; fi

step "cmake configure + build + install"
# The Dockerfile's build stage, word for word (in build-image/, apart from test.sh's build/).
in_root /bin/bash -c 'cd /src && rm -rf build-image \
  && cmake -S . -B build-image -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr/local \
       -DMOTIONSTYLE_NATIVE=OFF -DMOTIONSTYLE_BUILD_TESTS=OFF -DMOTIONSTYLE_BUILD_BENCH=OFF \
  && cmake --build build-image -j"$(nproc)" --target motionstyle-server motionstyle-client \
  && cmake --install build-image --strip \
  && test -x /usr/local/bin/motionstyle-server && test -x /usr/local/bin/motionstyle-client \
  && test -f /usr/local/share/motionstyle/default.safetensors'
if [ "$until" = build ]; then result=PASS; exit 0; fi

step "runtime libraries (ldd)"
if in_root ldd /usr/local/bin/motionstyle-server /usr/local/bin/motionstyle-client | grep 'not found'; then
  echo "chroot-check: unresolved libraries" >&2; exit 1
fi
# Which packages the binaries load, for comparing with install-deps.sh --runtime.
in_root /bin/bash -c 'ldd /usr/local/bin/motionstyle-server /usr/local/bin/motionstyle-client |
  awk "/=> \\//{print \$3}" | sort -u | xargs -r realpath | xargs -r dpkg -S 2>/dev/null | cut -d: -f1 | sort -u' | tr '\n' ' '
echo

step "server + health + stylise"
mkdir -p "$root/var/lib/motionstyle-check"
log=$root/tmp/motionstyle-server.log
chroot "$root" /usr/local/bin/motionstyle-server --listen 127.0.0.1:0 --store /var/lib/motionstyle-check \
  >"$log" 2>&1 &
server_pid=$!
address=""
for _ in $(seq 1 120); do
  address=$(sed -n 's/.*listening on \([^ ]*:[0-9]*\).*/\1/p' "$log" | head -1)
  [ -n "$address" ] && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$log"; echo "chroot-check: the server exited" >&2; exit 1; }
  sleep 0.5
done
[ -n "$address" ] || { cat "$log"; echo "chroot-check: no 'listening on' line in 60 s" >&2; exit 1; }
echo "server listening on $address"
in_root motionstyle-client --server "$address" health
in_root motionstyle-client --server "$address" info | head -4
data=${MOTIONSTYLE_DATA:-$repo/../shared/data}
pick() { ls "$data"/bandai/dataset-2/dataset-2_walk_"$1"_*.bvh 2>/dev/null | head -1 || true; }
source_clip=$(pick normal)
style_clip=$(pick active)
if [ -n "$source_clip" ] && [ -n "$style_clip" ]; then
  mkdir -p "$root/tmp/check"
  cp "$source_clip" "$root/tmp/check/source.bvh"
  cp "$style_clip" "$root/tmp/check/style.bvh"
  in_root motionstyle-client --server "$address" stylize --style /tmp/check/style.bvh \
    --in /tmp/check/source.bvh --out /tmp/check/stylized.bvh
  head -c 200 "$root/tmp/check/stylized.bvh" | grep -q HIERARCHY
  in_root motionstyle-client --server "$address" styles
else
  echo "chroot-check: SKIPPED the stylisation: no clips in $data/bandai/dataset-2 (set MOTIONSTYLE_DATA)"
fi
kill "$server_pid"; wait "$server_pid" 2>/dev/null || true; server_pid=""

if [ "$readme" -eq 1 ]; then
  step "README: deploy/test.sh"
  if [ -d "$data/bandai" ]; then bind "$(realpath "$data")" /shared/data; fi
  in_root /bin/bash -c 'set -o pipefail; cd /src && MOTIONSTYLE_DATA=/shared/data deploy/test.sh 2>&1 | tee /tmp/test.log'
  # A test command must not pass by running nothing: every test of the suite ran.
  ran=$(grep -oE 'tests passed, [0-9]+ tests failed out of [0-9]+' "$root/tmp/test.log" | grep -oE '[0-9]+$' || echo 0)
  suite=$(in_root /bin/bash -c 'cd /src && ctest --test-dir build -N' | grep -oE 'Total Tests: [0-9]+' | grep -oE '[0-9]+$' || echo 0)
  echo "chroot-check: deploy/test.sh ran $ran of the suite's $suite tests"
  if [ "$ran" -eq 0 ] || [ "$ran" -lt "$suite" ]; then echo "chroot-check: the test step ran fewer tests than the suite has" >&2; exit 1; fi
  step "README: deploy/demo.sh"
  in_root /bin/bash -c 'cd /src && MOTIONSTYLE_DATA=/shared/data deploy/demo.sh'
fi
result=PASS
