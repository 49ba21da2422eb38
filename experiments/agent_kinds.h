// The kinds of agent a sweep arm runs (SweepArm.agent), each described
// once: its default label, which of the arm's fields are its own, the
// value its grid parameter takes by default, how its choices resolve, and,
// for the built-in agents, the harness policy (agents/harness/policy.h)
// that plays a trial of it. That one policy drives every transport: the
// batched streams (batch_driver.h), a stream per trial (runner.cc) and in
// process, with no server (in_process_trial.h).
//
// A new built-in agent is an entry in kAgentKinds (agent_kinds.cc), its
// options and its policy; a new field of an arm that only some kinds may
// set is an entry in kOwnedFields.
#ifndef UMWELT_EXPERIMENTS_AGENT_KINDS_H_
#define UMWELT_EXPERIMENTS_AGENT_KINDS_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "agents/el/agent.h"
#include "agents/harness/policy.h"
#include "agents/rl/agent.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

struct AgentKind {
  sweep::v1::AgentKind kind;
  const char* label;  // the arm's label when it gives none: "el", …
  // Fills in the arm's own defaults (its grid parameter's value, its
  // choices) and checks them; `path` names the arm in errors.
  absl::Status (*resolve)(const std::string& path, sweep::v1::SweepArm* arm);
  // The policy of a trial of the arm (INVALID_ARGUMENT for settings the
  // agent refuses); null for an agent that runs as a command.
  absl::StatusOr<std::unique_ptr<harness::Policy>> (*policy)(
      const sweep::v1::SweepArm& arm, const Trial& trial) = nullptr;
};

// The kind `kind`, or INVALID_ARGUMENT naming `path`.agent for
// AGENT_KIND_UNSPECIFIED and unknown values.
absl::StatusOr<const AgentKind*> KindOf(sweep::v1::AgentKind kind,
                                        const std::string& path);
// INVALID_ARGUMENT naming the first field `arm` sets that its kind may not
// (an EL arm's scope, an RL-only choice of another kind's arm, …).
absl::Status CheckFieldsOfKind(const sweep::v1::SweepArm& arm,
                               const std::string& path);

// Whether the arm's agent is built in (it has a policy), not a command.
bool BuiltIn(const sweep::v1::SweepArm& arm);
// The policy of a trial of a resolved arm. FAILED_PRECONDITION for an arm
// whose agent runs as a command.
absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const sweep::v1::SweepArm& arm, const Trial& trial);

// The agents' options at the trial's grid point, seeded with its agent
// seed. The RL agent plans with the session's rewards, which its policy
// reads at Start.
el::Options TrialElOptions(const sweep::v1::SweepArm& arm, const Trial& trial);
rl::Options TrialRlOptions(const sweep::v1::SweepArm& arm, const Trial& trial);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_AGENT_KINDS_H_
