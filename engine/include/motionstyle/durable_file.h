// Files written so that a crash at any moment leaves the old file or the new one, whole:
// the one way every writer of the project (BVH, model and style files, checkpoints, the
// CLI's maps and pictures) puts a file on disk.
//
// Steps: write "<path>.tmp-<pid>-<n>" (n counts this process's writes) and fsync it, rename
// it over <path>, fsync the folder (so the rename itself survives a power cut). A crash
// before the rename leaves the old file and possibly the temporary (which readers of <path>
// never see); after it, the new file. Threads may write the same path at once: each has its
// own temporary, and the file is whole, the last rename's.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace motionstyle {

enum class DurableWriteStep { kTemporarySynced, kRenamed, kFolderSynced };

// Writes `contents` to `path` as above. Errors (the errno's status) name the path and what
// failed; the temporary is removed on an error. `after_step`, for tests, runs after each step.
absl::Status WriteFileDurably(const std::string& path, std::string_view contents,
                              const std::function<void(DurableWriteStep)>& after_step = {});

}  // namespace motionstyle
