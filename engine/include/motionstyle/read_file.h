// Reading a file whole: the one way the project reads a file it is given (BVH, model and
// style files, rig maps, TLS certificates and keys), as durable_file.h is the one way it
// writes one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace motionstyle {

// The bytes of the file at `path`. A file larger than `max_bytes` is refused before it is
// read (and one that grows past it while read): OUT_OF_RANGE, "PATH:1: expected at most N
// bytes (LIMIT), got M bytes", `limit` naming the setting that bounds it. A file that cannot
// be opened or read: the errno's status (NOT_FOUND, PERMISSION_DENIED, ...), "PATH: cannot
// open: <reason>".
absl::StatusOr<std::string> ReadWholeFile(const std::string& path, std::size_t max_bytes = SIZE_MAX,
                                          std::string_view limit = "the limit");

}  // namespace motionstyle
