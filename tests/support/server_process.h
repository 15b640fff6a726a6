// The motionstyle-server program run as a child process, for what an in-process server
// cannot show: a SIGKILL, a restart on the same store, clients in other processes. Its
// output (the server's log) goes to a file, kept for a failing test to print.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace motionstyle::testing {

// The motionstyle-server built with the tests (a compile-time path).
std::string ServerBinaryPath();

class ServerProcess {
 public:
  // Runs ServerBinaryPath() with `args` and "--listen 127.0.0.1:<port>" (0: any free port),
  // its stdout and stderr appended to `log_path`, and waits up to `timeout_seconds` for its
  // "listening on" line. An error names the log's last lines when it exits or times out.
  static absl::StatusOr<std::unique_ptr<ServerProcess>> Start(const std::vector<std::string>& args,
                                                              const std::string& log_path, int port = 0,
                                                              double timeout_seconds = 60);
  ~ServerProcess();  // SIGKILL when still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  // The Prometheus port when started with --metrics, else 0.
  int metrics_port() const { return metrics_port_; }
  pid_t pid() const { return pid_; }
  // SIGKILL and wait for it: nothing is flushed, no handler runs.
  void Kill();
  // SIGTERM (the server drains for its --grace-seconds) and wait; the exit status as
  // waitpid gives it.
  int Terminate();

 private:
  ServerProcess() = default;
  pid_t pid_ = -1;
  int port_ = 0;
  int metrics_port_ = 0;
};

// The last `lines` lines of a text file ("" when it cannot be read).
std::string TailOfFile(const std::string& path, int lines = 30);

}  // namespace motionstyle::testing
