// The built-in agent of a trial: the harness policy for an arm's agent kind
// (EL or RL) at the trial's grid point, seeded with the trial's agent seed.
#ifndef UMWELT_EXPERIMENTS_TRIAL_POLICY_H_
#define UMWELT_EXPERIMENTS_TRIAL_POLICY_H_

#include <memory>

#include "absl/status/statusor.h"
#include "agents/harness/policy.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

// INVALID_ARGUMENT for settings the agent refuses; FAILED_PRECONDITION for
// an arm whose agent is not built in (AGENT_KIND_COMMAND).
absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const sweep::v1::SweepArm& arm, const Trial& trial);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRIAL_POLICY_H_
