// What an agent binary prints for people: the session and agent it plays
// as, one line per window of ticks, the totals, and a maze drawn as text.
// Diagnostics go to the log (stderr); this is the program's output (stdout).
//
// Console is a PlayObserver: pass it to Run or Play. Not thread-safe.
#ifndef UMWELT_AGENTS_HARNESS_CONSOLE_H_
#define UMWELT_AGENTS_HARNESS_CONSOLE_H_

#include <ostream>
#include <string>

#include "agents/harness/metrics.h"
#include "agents/harness/play.h"
#include "client/render.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::harness {

class Console final : public PlayObserver {
 public:
  // `out` must outlive the Console. `window` is the window length the
  // lines are for (PlayOptions::window).
  Console(std::ostream& out, ValueKind kind, std::string memory_name,
          uint32_t window)
      : out_(out),
        kind_(kind),
        memory_name_(std::move(memory_name)),
        window_(window) {}

  // "session s-1-… (maze paper-8x10, 10x8, world seed 1, 1000 ticks,
  // lockstep, 1 agent)" and "agent agent-1 "el d=4 …": enactive body …",
  // flushed at once so that another program can read the session id.
  void OnJoined(const v1::JoinResponse& join,
                const v1::SessionInfo& session) override;
  // A table row per window, after a header line before the first.
  void OnWindow(const WindowReport& window) override;

  // The totals of a finished run.
  void PrintSummary(const Report& report);

 private:
  std::ostream& out_;
  const ValueKind kind_;
  const std::string memory_name_;
  const uint32_t window_;
  bool header_printed_ = false;
};

// The maze of `keyframe` as text (client::DrawMaze): one line per row,
// '#' wall, '.' free, '*' food, and each active body as '^' '>' 'v' '<' by
// its heading; then a legend line, and a line per body when there are
// several.
using client::DrawMaze;

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CONSOLE_H_
