// The experiment loop shared by every way of running an agent: join, then
// one experiment per tick until the episode ends, with per-tick records,
// per-window reports and a final Report.
//
//   GrpcLink link = …;          // or InProcessLink
//   ElPolicy policy(options);
//   absl::StatusOr<Report> report = Play(policy, link, {.window = 100});
//
// Ticks and sequence numbers follow proto/umwelt/v1/umwelt.proto: the first
// experiment is for JoinResponse.next_tick, each next one for the previous
// Result's tick + 1; seq starts at 1 and grows by 1 per experiment sent. When
// the server refuses an experiment because its tick has already resolved
// without it (the agent was away longer than the session's tick deadline),
// the same decision is sent again for the open tick with the next seq, and
// the ticks skipped are counted in Report::missed_ticks.
//
// The loop stops after the Result whose status is TRUNCATED or CLOSED (or
// when the session is found ended); it then reads the agent's score from the
// server (the food an enactive body ate is only known there). On an error
// after joining it leaves the session (best effort), so that a lockstep
// session does not wait for it any longer.
#ifndef UMWELT_AGENTS_HARNESS_PLAY_H_
#define UMWELT_AGENTS_HARNESS_PLAY_H_

#include <atomic>
#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "agents/harness/metrics.h"
#include "agents/harness/policy.h"
#include "agents/harness/session_link.h"

namespace umwelt::harness {

struct PlayOptions {
  // The Join name; empty: the policy's label.
  std::string name;
  // Ticks per window report, ≥ 1.
  uint32_t window = 100;
  // How many times in a row one decision may be re-sent for a later tick
  // before the agent gives up (the session outpaces it).
  int max_catch_up = 100;
  // Attach the policy's annotation (Policy::Annotate) to every experiment:
  // watchers and recordings then show what the agent meant to do.
  bool annotate = false;
  // When it points to true (a signal handler sets it), the loop stops
  // before the next experiment, leaves the session and returns CANCELLED.
  // Not owned.
  const std::atomic<bool>* interrupted = nullptr;
};

// Hooks for what happens during Play; called on Play's thread. Every hook
// defaults to doing nothing.
class PlayObserver {
 public:
  virtual ~PlayObserver() = default;
  virtual void OnJoined(const v1::JoinResponse& /*join*/,
                        const v1::SessionInfo& /*session*/) {}
  virtual void OnTick(const TickRecord& /*record*/) {}
  virtual void OnWindow(const WindowReport& /*window*/) {}
};

// Runs `policy` in the session `link` reaches. `observer` may be null.
// Errors: the link's (Join refused, the connection lost for good), the
// policy's, and INTERNAL when the server answers with a Result that does not
// belong to the experiment sent.
absl::StatusOr<Report> Play(Policy& policy, SessionLink& link,
                            const PlayOptions& options,
                            PlayObserver* observer = nullptr);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_PLAY_H_
