// Child processes of the experiment runner: an agent command per trial,
// gnuplot for the report. Each runs in a process group of its own (so that
// stopping it stops what it started), with stdin from /dev/null, SIGINT,
// SIGTERM and SIGPIPE at their defaults, and stdout and stderr in a log
// file.
//
//   auto child = Subprocess::Start({.argv = {"/bin/sh", "-c", command},
//                                   .log = "OUT/logs/trial-3.log"});
//   if (!child.ok()) return child.status();
//   int wstatus = child->Wait();
//
// A Subprocess is owned by one thread; destroying it does not wait for or
// stop the child.
#ifndef UMWELT_EXPERIMENTS_SUBPROCESS_H_
#define UMWELT_EXPERIMENTS_SUBPROCESS_H_

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace umwelt::experiments {

struct SpawnOptions {
  // The program (looked up on PATH when it has no '/') and its arguments.
  std::vector<std::string> argv;
  // The child's working directory; empty: this process's.
  std::string dir;
  // Where stdout and stderr go (created or truncated, relative to `dir`);
  // empty: /dev/null.
  std::string log;
};

class Subprocess {
 public:
  // INTERNAL naming the program when it cannot be started.
  static absl::StatusOr<Subprocess> Start(const SpawnOptions& options);

  pid_t pid() const { return pid_; }
  // The wait status once the child has exited, without blocking; nullopt
  // while it runs.
  std::optional<int> Poll();
  // Blocks until the child exits; its wait status.
  int Wait();
  // Sends `signal` to the child's process group.
  void Signal(int signal) const;

 private:
  explicit Subprocess(pid_t pid) : pid_(pid) {}
  pid_t pid_;
};

// "exited with 3", "was killed by signal 9"; "" for exit code 0.
std::string DescribeExit(int wstatus);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_SUBPROCESS_H_
