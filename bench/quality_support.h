// What the quality programs (style_quality, gesture_quality) share: they measure, so they
// stop at the first error, naming the program and what failed. The dataset's takes come
// from the tests' support library (test_data.h RealTakes: never a held-out take).
#pragma once

#include <errno.h>  // program_invocation_short_name (glibc)

#include <cstdio>
#include <cstdlib>
#include <string>

#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/clip.h"

namespace motionstyle::bench {

// Prints "program: message" on stderr and exits with status 1.
[[noreturn]] inline void Die(const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", program_invocation_short_name, message.c_str());
  std::exit(1);
}

// The value, or Die with `what` and the error.
template <typename T>
T OrDie(absl::StatusOr<T> value, const std::string& what) {
  if (!value.ok()) Die(what + ": " + std::string(value.status().message()));
  return *std::move(value);
}

// The clip of the BVH file at `path`, or Die naming the file and the error.
inline Clip ReadClipOrDie(const std::string& path) { return OrDie(ClipFromBvh(OrDie(ReadBvhFile(path), path)), path); }

}  // namespace motionstyle::bench
