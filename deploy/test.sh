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
# Tests on explicitly, so a build folder configured without them (a Docker step's) is not reused
# as is; ctest fails when it finds no test rather than passing by running nothing.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DMOTIONSTYLE_BUILD_TESTS=ON
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure --no-tests=error -j"$(nproc)" "$@"
