// What an agent's run produced: per-window and whole-run totals, and the
// metrics CSV file (--metrics-out).
//
// Metrics CSV format
// ------------------
// One header line, then one row per tick the agent played (kind "tick"), in
// tick order, then one row of totals (kind "summary"). Fields are plain
// numbers or words, never quoted; an empty field means "not known to this
// agent". Columns:
//
//   kind              "tick" or "summary"
//   tick              the tick the experiment was resolved at
//                     (summary: the number of tick rows, i.e. results)
//   seq               the experiment's sequence number (summary: the last)
//   experiment        step | turn_left | turn_right (summary: empty)
//   success           1 if the experiment succeeded, else 0
//                     (summary: successes)
//   valence           EL: the valence of the enacted primitive interaction;
//                     empty for RL (summary: the sum)
//   reward            RL: the reward the server gave; empty for EL
//                     (summary: the sum)
//   negative          1 if the tick's value (valence, or reward) was < 0
//                     (summary: the count; for EL the paper's
//                     negative-valence enactions)
//   bump              1 for a failed step (summary: the count)
//   step              1 for a successful step (summary: the count)
//   food              1 if the body ate food at this tick; empty when the
//                     agent cannot know (an enactive body is not told)
//                     (summary: food eaten as the server counts it,
//                     GetSession -> AgentInfo.score.food, for every agent)
//   memory            what the agent has learned after the tick: EL learned
//                     composites, RL-q Q-table states, RL-planner states of
//                     its current model (summary: the last value)
//   intention_length  EL: the length in primitive steps of the intention
//                     the step belongs to; empty for RL (summary: the
//                     longest)
//   idle              0 on tick rows (an idle tick has no result); summary:
//                     the ticks the server counted this agent idle
//
// Example (umwelt-el --embedded --metrics-out el.csv):
//   kind,tick,seq,experiment,success,valence,reward,negative,bump,step,food,memory,intention_length,idle
//   tick,0,1,turn_left,1,-0.3,,1,0,0,,0,1,0
//   tick,1,2,turn_left,1,-0.3,,1,0,0,,1,1,0
//   tick,2,3,step,0,-1,,1,1,0,,4,1,0
//   …
//   tick,999,1000,step,1,10,,0,0,1,,94,3,0
//   summary,1000,1000,,833,5567.4,,419,167,581,54,94,3,0
// and an RL row: tick,0,1,step,1,,0.04,0,0,1,0,56,,0
//
// Not thread-safe: one owner.
#ifndef UMWELT_AGENTS_HARNESS_METRICS_H_
#define UMWELT_AGENTS_HARNESS_METRICS_H_

#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "agents/harness/policy.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::harness {

// Counts over a stretch of ticks.
struct Totals {
  uint64_t ticks = 0;  // results received
  uint64_t successes = 0;
  uint64_t negatives = 0;
  uint64_t bumps = 0;
  uint64_t steps = 0;
  double value = 0;  // sum of valences (EL) or rewards (RL)
  // Food eaten, counted from the records where the agent knows it.
  uint64_t food_known = 0;

  void Add(const TickRecord& record);
};

// One window of ticks [k * window, (k + 1) * window).
struct WindowReport {
  uint64_t first_tick = 0;  // k * window
  // The last tick played in the window: (k + 1) * window - 1 unless the
  // episode ended earlier.
  uint64_t last_tick = 0;
  Totals totals;
  // Food eaten since the start, as the server counts it at the end of the
  // window; unset when the server could not be asked.
  std::optional<uint64_t> food_so_far;
  uint64_t memory = 0;  // at the end of the window
};

// The outcome of a whole run.
struct Report {
  std::string session_id;
  std::string agent_id;
  std::string label;  // the policy's
  ValueKind value_kind = ValueKind::kValence;
  std::string memory_name;
  // How the episode stood when the agent stopped: TRUNCATED or CLOSED.
  v1::EpisodeStatus status = v1::EPISODE_STATUS_UNSPECIFIED;
  uint64_t first_tick = 0;  // JoinResponse.next_tick
  uint64_t last_tick = 0;   // of the last Result (when totals.ticks > 0)
  uint64_t tick_limit = 0;
  Totals totals;
  std::vector<WindowReport> windows;
  // The agent's score as the server reports it at the end.
  v1::AgentScore score;
  Policy::Summary policy;
  // Times the connection was re-established and an experiment re-sent.
  uint64_t reconnects = 0;
  // Ticks that resolved without this agent's experiment (it was away) and
  // whose decision was then sent for a later tick.
  uint64_t missed_ticks = 0;
  // The seq of the last experiment answered.
  uint64_t last_seq = 0;
};

// Writes the metrics CSV described above. Rows are written as they come;
// the file is complete after WriteSummary.
class MetricsCsv {
 public:
  // INVALID_ARGUMENT naming the path when it cannot be opened for writing.
  static absl::StatusOr<std::unique_ptr<MetricsCsv>> Open(
      const std::string& path);

  // The header line (with a trailing '\n').
  static std::string Header();
  // One row, with a trailing '\n'.
  static std::string TickRow(const TickRecord& record);
  static std::string SummaryRow(const Report& report);

  void WriteTick(const TickRecord& record);
  // Writes the summary and closes the file; INTERNAL naming the path when a
  // write failed at any point.
  absl::Status WriteSummary(const Report& report);

 private:
  MetricsCsv(std::string path, std::ofstream out)
      : path_(std::move(path)), out_(std::move(out)) {}
  std::string path_;
  std::ofstream out_;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_METRICS_H_
