// Durable writes: a crash at each step (a child process that dies there) leaves the old file
// or the new one, whole, and never a mix; errors name the path. And the one file reader
// (read_file.h): every byte, the limit before reading, errors that name the path.
#include "motionstyle/durable_file.h"
#include "motionstyle/read_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>
#include <vector>

namespace motionstyle {
namespace {

std::string Read(const std::string& path) { return ReadWholeFile(path).value_or(""); }

class DurableFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("motionstyle_durable_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "file.txt").string();
    ASSERT_TRUE(WriteFileDurably(path_, old_).ok());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs the write in a child that dies (_exit, no clean-up) right after `step`.
  void CrashAfter(DurableWriteStep step) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      (void)WriteFileDurably(path_, new_, [&](DurableWriteStep s) {
        if (s == step) ::_exit(0);
      });
      ::_exit(1);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }

  std::filesystem::path dir_;
  std::string path_;
  const std::string old_ = std::string(100000, 'o');
  const std::string new_ = std::string(200000, 'n');
};

TEST_F(DurableFileTest, ACrashAtEachStepLeavesTheOldOrTheNewFile) {
  CrashAfter(DurableWriteStep::kTemporarySynced);
  EXPECT_EQ(Read(path_), old_) << "before the rename the old file stands";
  for (DurableWriteStep step : {DurableWriteStep::kRenamed, DurableWriteStep::kFolderSynced}) {
    ASSERT_TRUE(WriteFileDurably(path_, old_).ok());
    CrashAfter(step);
    EXPECT_EQ(Read(path_), new_) << "after the rename the new file stands";
  }
}

TEST_F(DurableFileTest, AKillWhileWritingLeavesTheOldFile) {
  const std::string huge(256 << 20, 'h');
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    (void)WriteFileDurably(path_, huge);
    ::_exit(0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  const std::string now = Read(path_);
  EXPECT_TRUE(now == old_ || now == huge) << "a file of " << now.size() << " bytes";
}

// Two threads writing the same file at once (two clients registering one style): every
// write succeeds and the file is one of them, whole. With one temporary per process, one
// thread's rename took the other's temporary away ("No such file or directory").
TEST_F(DurableFileTest, ConcurrentWritersOfOnePathAllSucceed) {
  const std::string path = (dir_ / "shared.txt").string();
  const std::string a(100000, 'a'), b(100000, 'b');
  std::atomic<int> failures{0};
  std::vector<std::thread> writers;
  for (const std::string* contents : {&a, &b})
    writers.emplace_back([&, contents] {
      for (int i = 0; i < 50; ++i)
        if (!WriteFileDurably(path, *contents).ok()) ++failures;
    });
  for (std::thread& t : writers) t.join();
  EXPECT_EQ(failures, 0);
  const std::string read = Read(path);
  EXPECT_TRUE(read == a || read == b);
  for (const auto& entry : std::filesystem::directory_iterator(dir_))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << "left behind: " << entry.path();
}

TEST_F(DurableFileTest, ErrorsNameThePath) {
  const std::string nowhere = (dir_ / "missing" / "file.txt").string();
  const absl::Status status = WriteFileDurably(nowhere, "x");
  EXPECT_FALSE(status.ok());
  EXPECT_NE(std::string(status.message()).find(nowhere + ": cannot create"), std::string::npos) << status;
  EXPECT_FALSE(std::filesystem::exists(nowhere));
}

TEST_F(DurableFileTest, ReadWholeFileReadsEveryByteAndRefusesWhatIsTooLarge) {
  const std::string bytes("a\0b\r\n\xff", 6);
  ASSERT_TRUE(WriteFileDurably(path_, bytes).ok());
  absl::StatusOr<std::string> read = ReadWholeFile(path_);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(*read, bytes);
  EXPECT_TRUE(ReadWholeFile(path_, 6).ok());  // the limit itself is allowed

  const absl::StatusOr<std::string> large = ReadWholeFile(path_, 5, "Settings::max");
  ASSERT_FALSE(large.ok());
  EXPECT_EQ(large.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(large.status().message(), path_ + ":1: expected at most 5 bytes (Settings::max), got 6 bytes");

  const std::string missing = (dir_ / "missing.bin").string();
  const absl::StatusOr<std::string> none = ReadWholeFile(missing);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(none.status().message()), ::testing::StartsWith(missing + ": cannot open"));
}

}  // namespace
}  // namespace motionstyle
