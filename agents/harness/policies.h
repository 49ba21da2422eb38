// The harness's policies for the two agents of the paper: ElPolicy drives
// an el::Agent in an enactive body, RlPolicy an rl::Agent in a scoped body.
// Both only translate between umwelt.v1 messages and the agents' own
// interfaces; what they learn and choose is the agent libraries' business.
//
// Neither is thread-safe (see policy.h).
#ifndef UMWELT_AGENTS_HARNESS_POLICIES_H_
#define UMWELT_AGENTS_HARNESS_POLICIES_H_

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "agents/el/agent.h"
#include "agents/harness/policy.h"
#include "agents/rl/agent.h"

namespace umwelt::harness {

// The longest text a built-in policy's annotation carries, in bytes: with
// its values it stays well within the server's default
// max_annotation_bytes (wire/annotation.h).
inline constexpr size_t kMaxAnnotationText = 320;

// The EL agent: an enactive body, which perceives only the result of its
// experiment and gets no reward. Each tick's value is the valence of the
// enacted primitive interaction; memory counts learned composites.
class ElPolicy final : public Policy {
 public:
  // INVALID_ARGUMENT for options el::Agent::Create rejects.
  static absl::StatusOr<std::unique_ptr<ElPolicy>> Create(
      const el::Options& options);

  std::string Label() const override;
  ValueKind value_kind() const override { return ValueKind::kValence; }
  std::string memory_name() const override { return "learned composites"; }
  v1::BodySpec Body() const override;
  absl::StatusOr<world::Experiment> Start(
      const v1::JoinResponse& join, const v1::SessionInfo& session) override;
  absl::Status Observe(const v1::Result& result, TickRecord* record) override;
  absl::StatusOr<world::Experiment> Decide() override;
  // The intention: its label (text; Memory::Label, cut to
  // kMaxAnnotationText), and the values step (the experiment's place in
  // it, 0-based), length (its primitive steps), random (1 for a random
  // pick under α, else 0) and, unless random, proclivity.
  bool Annotate(v1::Annotation* out) const override;
  Summary Summarize() const override;

  const el::Agent& agent() const { return agent_; }

 private:
  explicit ElPolicy(el::Agent agent) : agent_(std::move(agent)) {}
  el::Agent agent_;
  // The experiment handed out and not yet answered.
  std::optional<world::Experiment> sent_;
};

// The RL agent: a scoped body of scope δ, which perceives the cells within
// δ and gets the session's rewards. The agent plans with the session's own
// reward table (read at Start). Each tick's value is the reward; memory is
// the number of states of the planner's current model, or of the Q table.
class RlPolicy final : public Policy {
 public:
  // INVALID_ARGUMENT for options rl::ValidateOptions rejects. The rewards
  // in `options` are replaced by the session's at Start.
  static absl::StatusOr<std::unique_ptr<RlPolicy>> Create(
      const rl::Options& options);

  std::string Label() const override;
  ValueKind value_kind() const override { return ValueKind::kReward; }
  std::string memory_name() const override;
  v1::BodySpec Body() const override;
  absl::StatusOr<world::Experiment> Start(
      const v1::JoinResponse& join, const v1::SessionInfo& session) override;
  absl::Status Observe(const v1::Result& result, TickRecord* record) override;
  absl::StatusOr<world::Experiment> Decide() override;
  // The choice: the values exploring (1 for a random experiment under α,
  // else 0) and, when the policy valued it, value (the planner's action
  // value or the Q entry of the experiment chosen); no text.
  bool Annotate(v1::Annotation* out) const override;
  Summary Summarize() const override;

  // Null before Start.
  const rl::Agent* agent() const { return agent_.get(); }

 private:
  explicit RlPolicy(const rl::Options& options) : options_(options) {}
  uint64_t Memory() const;

  rl::Options options_;
  std::unique_ptr<rl::Agent> agent_;
  // Observe decides at once (the agent learns from a result and chooses in
  // one call); Decide hands the choice out.
  std::optional<world::Experiment> next_;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_POLICIES_H_
