// What an agent is to the harness: a Policy chooses one experiment per tick
// from the results the server sends; the harness does everything else
// (connecting, joining, the experiment loop, resuming after a broken
// connection, metrics).
//
// The harness calls, in this order and from one thread:
//
//   Start(join, session)      once, after Join: the first experiment
//   Observe(result, &record)  for each Result, in tick order
//   Decide()                  after each Observe, unless the episode is over
//   Annotate(&annotation)     optionally, after Start and after each Decide,
//                             before the experiment is sent (and again if
//                             it is sent again): what the policy says
//                             about the experiment it just chose
//
// An experiment the server never enacted (the tick resolved while the agent
// was away, e.g. reconnecting) is not reported to the policy: the harness
// sends the same decision again for the open tick, so a policy only ever
// sees the results of the experiments it chose, one after the other.
//
// A Policy is owned by its caller and used by one Run at a time; it need
// not be thread-safe.
#ifndef UMWELT_AGENTS_HARNESS_POLICY_H_
#define UMWELT_AGENTS_HARNESS_POLICY_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "umwelt/v1/umwelt.pb.h"
#include "world/world.h"

namespace umwelt::harness {

// What a policy values a tick by: the EL agent's intrinsic valence of the
// enacted interaction, or the reward the server gives a scoped body.
enum class ValueKind { kValence, kReward };

// One tick as the agent lived it. The harness fills the fields it can read
// from the Result; Policy::Observe adds its own (valence, negative, memory,
// intention_length, and ate_food when the policy can tell).
struct TickRecord {
  uint64_t tick = 0;
  uint64_t seq = 0;
  world::Experiment experiment = world::Experiment::kStep;
  bool success = false;
  bool bump = false;  // a failed step
  bool step = false;  // a successful step
  // The value of the tick: `valence` for ValueKind::kValence policies,
  // `reward` (from the Result) for scoped bodies.
  std::optional<double> valence;
  std::optional<double> reward;
  // The tick's value was below 0 (for the EL agent: a negative-valence
  // enaction, the paper's measure of §5.A).
  bool negative = false;
  // Whether the body ate food at this tick, when the agent can know it (a
  // scoped body reads it from its reward; an enactive body is not told).
  std::optional<bool> ate_food;
  // The size of what the agent has learned after this tick (see
  // Policy::memory_name()).
  uint64_t memory = 0;
  // EL: the length, in primitive steps, of the intention this step belongs
  // to.
  std::optional<uint32_t> intention_length;
  // The Result as the server sent it.
  v1::Result result;
};

class Policy {
 public:
  virtual ~Policy() = default;

  // A label for people (the Join name unless the user gives one), e.g.
  // "el d=4 alpha=0 seed=1".
  virtual std::string Label() const = 0;
  virtual ValueKind value_kind() const = 0;
  // What TickRecord::memory counts, for people: "learned composites",
  // "Q-table states", ….
  virtual std::string memory_name() const = 0;
  // The body to join with.
  virtual v1::BodySpec Body() const = 0;

  // After Join. Checks that the body the server gave fits this policy
  // (FAILED_PRECONDITION saying what is missing otherwise) and returns the
  // first experiment. `session` is the session as GetSession reported it
  // right after the join (its config has every default filled in).
  virtual absl::StatusOr<world::Experiment> Start(
      const v1::JoinResponse& join, const v1::SessionInfo& session) = 0;
  // The Result of the experiment last returned by Start or Decide: learn
  // from it and complete `record`.
  virtual absl::Status Observe(const v1::Result& result,
                               TickRecord* record) = 0;
  // The experiment for the next tick.
  virtual absl::StatusOr<world::Experiment> Decide() = 0;

  // What the policy says about the experiment Start or Decide returned
  // last, for people and tools (an enaction trace): fills `out` (empty)
  // and returns true, or returns false to attach nothing (the default). It
  // must change nothing the policy decides by, and keep within the bounds
  // of wire/annotation.h (its text within kMaxAnnotationText). The
  // harness asks only when annotations are on (PlayOptions::annotate).
  virtual bool Annotate(v1::Annotation* /*out*/) const { return false; }

  // Totals that only the policy knows, for the summary.
  struct Summary {
    uint64_t memory = 0;
    // EL: the longest intention enacted, and the share of decision cycles
    // whose intention was enacted as intended.
    std::optional<uint32_t> longest_intention;
    std::optional<double> intention_success_rate;
    // Experiments chosen at random (probability alpha).
    uint64_t random_decisions = 0;
  };
  virtual Summary Summarize() const = 0;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_POLICY_H_
