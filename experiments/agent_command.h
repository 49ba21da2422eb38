// An external agent program for one trial (SweepArm.command, umwelt sweep
// --agent-cmd): started with /bin/sh -c, supervised until it exits.
#ifndef UMWELT_EXPERIMENTS_AGENT_COMMAND_H_
#define UMWELT_EXPERIMENTS_AGENT_COMMAND_H_

#include <atomic>
#include <functional>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace umwelt::experiments {

struct AgentCommand {
  std::string command;  // the expanded command line
  std::string log;      // its stdout and stderr; removed when it succeeds
  absl::Time deadline;  // the trial's timeout
  // True once the sweep is interrupted.
  std::function<bool()> stopping;
  // Turns true when the trial's session has ended.
  const std::atomic<bool>* session_over = nullptr;
};

// Runs the command and waits for it. It is stopped (SIGTERM to its process
// group, SIGKILL 5 s later) past the deadline, when the sweep is
// interrupted, or when it is still running 10 s after its session ended:
// DEADLINE_EXCEEDED saying which. ABORTED with the tail of its output when
// it exits with another code than 0 or is killed; INTERNAL when it cannot
// be started.
absl::Status RunAgentCommand(const AgentCommand& agent);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_AGENT_COMMAND_H_
