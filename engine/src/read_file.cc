#include "motionstyle/read_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

// Closes a file descriptor when it goes out of scope.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

absl::Status TooLarge(const std::string& path, std::size_t max_bytes, std::string_view limit, const std::string& size) {
  return absl::OutOfRangeError(
      absl::StrCat(path, ":1: expected at most ", max_bytes, " bytes (", std::string(limit), "), got ", size));
}

}  // namespace

absl::StatusOr<std::string> ReadWholeFile(const std::string& path, std::size_t max_bytes, std::string_view limit) {
  FileDescriptor file(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (file.get() < 0) return absl::ErrnoToStatus(errno, absl::StrCat(path, ": cannot open"));
  struct stat info;
  if (::fstat(file.get(), &info) != 0) {
    return absl::ErrnoToStatus(errno, absl::StrCat(path, ": cannot stat"));
  }
  const std::size_t size = static_cast<std::size_t>(std::max<off_t>(info.st_size, 0));
  if (size > max_bytes) return TooLarge(path, max_bytes, limit, absl::StrCat(size, " bytes"));

  // One spare byte, so that the read that finds the end of the file has room. A file that
  // is longer than fstat says (growing, or a pipe) grows the buffer, up to max_bytes + 1.
  const std::size_t cap = max_bytes == SIZE_MAX ? max_bytes : max_bytes + 1;
  std::string text(std::min(size + 1, cap), '\0');
  std::size_t used = 0;
  while (true) {
    if (used == text.size()) {
      if (used == cap) return TooLarge(path, max_bytes, limit, "more");
      text.resize(std::min(cap, std::max<std::size_t>(2 * used, 64 << 10)));
    }
    const ssize_t n = ::read(file.get(), text.data() + used, text.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return absl::ErrnoToStatus(errno, absl::StrCat(path, ": cannot read"));
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  if (used > max_bytes) return TooLarge(path, max_bytes, limit, "more");
  text.resize(used);
  return text;
}

}  // namespace motionstyle
