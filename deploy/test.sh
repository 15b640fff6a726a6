#!/usr/bin/env bash
# Installs what is missing, builds (Release, warnings on) and runs every test with ctest.
# This is the README's test command and what .ci/run runs first.
#
# Tests that need the real motion capture read MOTIONSTYLE_DATA (default ../shared/data
# beside the checkout) and skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
build=${BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" "$@"
