#include "motionstyle/durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

absl::Status Failed(int error, const std::string& path, const std::string& what) {
  return absl::ErrnoToStatus(error, absl::StrCat(path, ": cannot ", what));
}

// Writes all of `contents` to the new file `temporary` and fsyncs it.
absl::Status WriteSynced(const std::string& temporary, std::string_view contents, const std::string& path) {
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return Failed(errno, path, "create " + temporary);
  while (!contents.empty()) {
    const ssize_t n = ::write(fd, contents.data(), contents.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      return Failed(error, path, "write " + temporary);
    }
    contents.remove_prefix(static_cast<std::size_t>(n));
  }
  // Without the fsync a crash soon after the rename can leave an empty file under `path`;
  // a failing close can report a lost write.
  if (::fsync(fd) != 0) {
    const int error = errno;
    ::close(fd);
    return Failed(error, path, "sync " + temporary);
  }
  if (::close(fd) != 0) return Failed(errno, path, "write " + temporary);
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteFileDurably(const std::string& path, std::string_view contents,
                              const std::function<void(DurableWriteStep)>& after_step) {
  // Unique per write, not only per process: two threads writing the same path (two clients
  // registering the same style) must not share a temporary, or one renames the other's away.
  static std::atomic<unsigned long> writes{0};
  const std::string temporary = absl::StrCat(path, ".tmp-", ::getpid(), "-", writes++);
  if (absl::Status written = WriteSynced(temporary, contents, path); !written.ok()) {
    std::remove(temporary.c_str());
    return written;
  }
  if (after_step) after_step(DurableWriteStep::kTemporarySynced);
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int error = errno;
    std::remove(temporary.c_str());
    return Failed(error, path, "rename " + temporary + " to it");
  }
  if (after_step) after_step(DurableWriteStep::kRenamed);
  std::string folder = std::filesystem::path(path).parent_path().string();
  if (folder.empty()) folder = ".";
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir < 0) return Failed(errno, path, "open its folder " + folder + " to sync it");
  const int synced = ::fsync(dir);
  const int error = errno;
  ::close(dir);
  if (synced != 0) return Failed(error, path, "sync its folder " + folder);
  if (after_step) after_step(DurableWriteStep::kFolderSynced);
  return absl::OkStatus();
}

}  // namespace motionstyle
