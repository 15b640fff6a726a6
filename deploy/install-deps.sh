#!/usr/bin/env bash
# The one list of the Debian 12 packages motionstyle needs to build, test and run.
# The README, .ci/run and the Dockerfile all call this script; add a package here and nowhere else.
#
#   deploy/install-deps.sh            build + test + benchmark dependencies (developer machine, CI)
#   deploy/install-deps.sh --build    what building needs, without the browser and Blender the
#                                     tests drive (the Docker image's build stage)
#   deploy/install-deps.sh --runtime  only the shared libraries the installed programs load
set -euo pipefail

build_packages=(
  build-essential cmake pkg-config git openssl
  libeigen3-dev            # linear algebra for the engine
  libsleef-dev             # vectorised atan2 for Euler angles and exp maps (CMakeLists.txt says why)
  nlohmann-json3-dev       # JSON header of the model file (safetensors layout)
  libcli11-dev             # command lines with --help
  libgtest-dev libgmock-dev  # unit tests (GoogleTest and its matchers)
  libbenchmark-dev         # benchmarks (bench/)
  clang-14 libclang-rt-14-dev libomp-14-dev  # libFuzzer for the fuzz targets; the ASan/UBSan build (.ci/run)
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler libabsl-dev
  prometheus-cpp-dev libspdlog-dev
  libgoogle-perftools-dev  # tcmalloc_minimal under the server and client (CMakeLists.txt says why)
  python3-grpcio python3-protobuf   # the Python client (python/) and its tests
  libjs-three              # three.js, embedded in the pages render --html writes
)
test_packages=(
  chromium python3-websocket  # the viewer's browser test drives headless Chromium (tests/viewer_browser_test.py)
  blender                  # the Blender add-on's test (blender/tests): 3.4.1, ~730 MB, ~80 s to install
)
runtime_packages=(
  libgomp1 libgrpc++1.51 libprotobuf32 libspdlog1.10 libabsl20220623
  libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libtcmalloc-minimal4 libsleef3
)

case "${1:-}" in
  --runtime) packages=("${runtime_packages[@]}") ;;
  --build) packages=("${build_packages[@]}") ;;
  "") packages=("${build_packages[@]}" "${test_packages[@]}") ;;
  *) echo "install-deps: unknown option '$1' (expected --build, --runtime or nothing)" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
