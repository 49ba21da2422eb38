// The built-in agent of a trial: the EL or RL agent's options for an arm at
// the trial's grid point, seeded with the trial's agent seed, and the
// harness policy that drives it over the protocol.
#ifndef UMWELT_EXPERIMENTS_TRIAL_POLICY_H_
#define UMWELT_EXPERIMENTS_TRIAL_POLICY_H_

#include <memory>

#include "absl/status/statusor.h"
#include "agents/el/agent.h"
#include "agents/harness/policy.h"
#include "agents/rl/agent.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

// Whether the arm's agent is built in (EL or RL), not a command.
bool BuiltIn(const sweep::v1::SweepArm& arm);

el::Options TrialElOptions(const sweep::v1::SweepArm& arm, const Trial& trial);
// The rewards are the session's (`rewards`), which the agent plans with.
rl::Options TrialRlOptions(const sweep::v1::SweepArm& arm, const Trial& trial,
                           const world::RewardTable& rewards);

// INVALID_ARGUMENT for settings the agent refuses; FAILED_PRECONDITION for
// an arm whose agent is not built in (AGENT_KIND_COMMAND).
absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const sweep::v1::SweepArm& arm, const Trial& trial);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRIAL_POLICY_H_
