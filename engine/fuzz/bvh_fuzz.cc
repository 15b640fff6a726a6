// libFuzzer target for the BVH reader: any input must parse or fail cleanly, and whatever
// parses must format and parse again to the same thing.
//
// Build and run (as .ci/run does). engine/CMakeLists.txt compiles src/bvh.cc into this
// target, so the parser itself carries the coverage and sanitizer instrumentation.
// libFuzzer writes new inputs into its first corpus folder, hence a copy of the seeds:
//   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo \
//       -DMOTIONSTYLE_FUZZ=ON -DMOTIONSTYLE_BUILD_TESTS=OFF -DMOTIONSTYLE_BUILD_BENCH=OFF
//   cmake --build build-fuzz -j2 --target bvh_fuzz
//   mkdir -p build-fuzz/corpus && cp engine/fuzz/corpus/* build-fuzz/corpus/
//   build-fuzz/engine/bvh_fuzz -max_total_time=20 -max_len=65536 build-fuzz/corpus
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "motionstyle/bvh.h"

namespace {

// Small limits keep each run fast and let the fuzzer reach the limit errors too.
motionstyle::BvhLimits FuzzLimits() {
  motionstyle::BvhLimits limits;
  limits.max_bytes = 1 << 20;
  limits.max_frames = 10'000;
  limits.max_joints = 256;
  return limits;
}

bool SameSkeleton(const motionstyle::Bvh& a, const motionstyle::Bvh& b) {
  if (a.joints.size() != b.joints.size()) return false;
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const motionstyle::BvhJoint& x = a.joints[i];
    const motionstyle::BvhJoint& y = b.joints[i];
    if (x.name != y.name || x.parent != y.parent || x.channels != y.channels ||
        x.has_end_site != y.has_end_site || x.offset != y.offset ||
        x.end_site_offset != y.end_site_offset) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const motionstyle::BvhLimits limits = FuzzLimits();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const absl::StatusOr<motionstyle::Bvh> bvh = motionstyle::ParseBvh(text, "fuzz", limits);
  if (!bvh.ok()) {
    if (bvh.status().message().empty()) std::abort();
    return 0;
  }
  // FormatBvh writes shortest round-trip numbers, so the second parse must give the very
  // same values. Its text can be longer than the input ("1e5" becomes "100000"), hence the
  // default limits.
  const absl::StatusOr<motionstyle::Bvh> again =
      motionstyle::ParseBvh(motionstyle::FormatBvh(*bvh), "formatted");
  if (!again.ok() || again->num_frames() != bvh->num_frames() ||
      again->frame_time != bvh->frame_time || again->motion != bvh->motion ||
      !SameSkeleton(*bvh, *again)) {
    std::abort();
  }
  return 0;
}
