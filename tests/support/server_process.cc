#include "server_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <deque>
#include <fstream>
#include <thread>

#include "absl/strings/str_cat.h"

namespace motionstyle::testing {

std::string ServerBinaryPath() { return MOTIONSTYLE_SERVER_BIN; }

std::string TailOfFile(const std::string& path, int lines) {
  std::ifstream in(path);
  std::deque<std::string> last;
  for (std::string line; std::getline(in, line);) {
    last.push_back(line);
    if (static_cast<int>(last.size()) > lines) last.pop_front();
  }
  std::string text;
  for (const std::string& line : last) absl::StrAppend(&text, line, "\n");
  return text;
}

namespace {

// The port of the first "<marker>HOST:PORT" in `log_path` past byte `from` (the server's
// "listening on" and "metrics on http://" lines), 0 before it is written.
int LoggedPort(const std::string& log_path, std::streamoff from, const std::string& marker) {
  std::ifstream in(log_path);
  in.seekg(from);
  for (std::string line; std::getline(in, line);) {
    const std::size_t at = line.find(marker);
    if (at == std::string::npos) continue;
    const std::size_t begin = at + marker.size();
    const std::string address = line.substr(begin, line.find_first_of(" /", begin) - begin);
    return std::atoi(address.substr(address.rfind(':') + 1).c_str());
  }
  return 0;
}

}  // namespace

absl::StatusOr<std::unique_ptr<ServerProcess>> ServerProcess::Start(const std::vector<std::string>& args,
                                                                    const std::string& log_path, int port,
                                                                    double timeout_seconds) {
  // The log of an earlier run of the same file stays above; this start's lines come after.
  std::streamoff from = 0;
  if (std::ifstream existing(log_path, std::ios::ate); existing) from = existing.tellg();
  std::vector<std::string> argv = {ServerBinaryPath(), "--listen", absl::StrCat("127.0.0.1:", port)};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c_args;
  for (std::string& a : argv) c_args.push_back(a.data());
  c_args.push_back(nullptr);
  std::unique_ptr<ServerProcess> process(new ServerProcess);
  process->pid_ = ::fork();
  if (process->pid_ < 0) return absl::InternalError("fork failed");
  if (process->pid_ == 0) {  // only async-signal-safe calls until exec: other threads exist
    const int fd = ::open(log_path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execv(c_args[0], c_args.data());
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    if (const int bound = LoggedPort(log_path, from, "listening on "); bound > 0) {
      process->port_ = bound;
      process->metrics_port_ = LoggedPort(log_path, from, "metrics on http://");  // logged before
      return process;
    }
    int status = 0;
    if (::waitpid(process->pid_, &status, WNOHANG) == process->pid_) {
      process->pid_ = -1;
      return absl::UnavailableError(absl::StrCat("motionstyle-server exited before listening; its log ends:\n",
                                                 TailOfFile(log_path)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return absl::DeadlineExceededError(absl::StrCat("motionstyle-server did not listen within ", timeout_seconds,
                                                  " s; its log ends:\n", TailOfFile(log_path)));
}

ServerProcess::~ServerProcess() { Kill(); }

void ServerProcess::Kill() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

int ServerProcess::Terminate() {
  if (pid_ <= 0) return -1;
  ::kill(pid_, SIGTERM);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  return status;
}

}  // namespace motionstyle::testing
