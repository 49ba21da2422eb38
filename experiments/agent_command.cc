#include "experiments/agent_command.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "experiments/subprocess.h"

namespace umwelt::experiments {
namespace {

// The last `max` bytes of a file, for an error message.
std::string Tail(const std::string& path, size_t max) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return "";
  std::fseek(f, 0, SEEK_END);
  const long size = std::ftell(f);
  const long from = std::max(0L, size - static_cast<long>(max));
  std::fseek(f, from, SEEK_SET);
  std::string text(static_cast<size_t>(size - from), '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) {
    text.pop_back();
  }
  return text;
}

}  // namespace

absl::Status RunAgentCommand(const AgentCommand& agent) {
  auto child = Subprocess::Start(
      {.argv = {"/bin/sh", "-c", agent.command}, .log = agent.log});
  if (!child.ok()) return child.status();

  std::optional<int> wstatus;
  std::optional<absl::Time> term_sent;
  std::optional<absl::Time> over_since;
  const char* why = "";
  bool killed = false;
  while (!(wstatus = child->Poll())) {
    const absl::Time now = absl::Now();
    const bool stopping = agent.stopping && agent.stopping();
    if (!over_since && agent.session_over != nullptr &&
        agent.session_over->load()) {
      over_since = now;
    }
    const bool lingering = over_since && now > *over_since + absl::Seconds(10);
    if (!term_sent && (now > agent.deadline || stopping || lingering)) {
      why = stopping               ? "the sweep was interrupted"
            : now > agent.deadline ? "it took longer than trial_timeout_s"
                                   : "it was still running 10 s after its "
                                     "session ended";
      child->Signal(SIGTERM);
      term_sent = now;
    } else if (term_sent && !killed && now > *term_sent + absl::Seconds(5)) {
      child->Signal(SIGKILL);
      killed = true;
    }
    absl::SleepFor(absl::Milliseconds(20));
  }
  if (term_sent) {
    return absl::DeadlineExceededError(
        absl::StrCat("the agent command was stopped: ", why,
                     "; its output is in ", agent.log));
  }
  if (const std::string how = DescribeExit(*wstatus); !how.empty()) {
    return absl::AbortedError(
        absl::StrCat("the agent command '", agent.command, "' ", how, ": ",
                     Tail(agent.log, 300), " (all of it in ", agent.log, ")"));
  }
  unlink(agent.log.c_str());
  return absl::OkStatus();
}

}  // namespace umwelt::experiments
