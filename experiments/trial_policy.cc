#include "experiments/trial_policy.h"

#include <utility>

#include "agents/harness/policies.h"

namespace umwelt::experiments {

bool BuiltIn(const sweep::v1::SweepArm& arm) {
  return arm.agent() == sweep::v1::AGENT_KIND_EL ||
         arm.agent() == sweep::v1::AGENT_KIND_RL;
}

el::Options TrialElOptions(const sweep::v1::SweepArm& arm, const Trial& trial) {
  const auto& v = arm.valences();
  el::Options options;
  options.depth = trial.depth.value_or(4);
  options.alpha = trial.alpha;
  options.seed = trial.agent_seed;
  options.valences = {v.step_ok(), v.step_fail(), v.turn_left(),
                      v.turn_right()};
  return options;
}

rl::Options TrialRlOptions(const sweep::v1::SweepArm& arm, const Trial& trial,
                           const world::RewardTable& rewards) {
  rl::Options options;
  options.scope = trial.scope.value_or(2);
  options.alpha = trial.alpha;
  options.seed = trial.agent_seed;
  options.gamma = arm.gamma();
  options.algo = arm.rl_algorithm() == sweep::v1::RL_ALGORITHM_Q
                     ? rl::Algo::kQ
                     : rl::Algo::kPlanner;
  options.rewards = rewards;
  return options;
}

absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const sweep::v1::SweepArm& arm, const Trial& trial) {
  switch (arm.agent()) {
    case sweep::v1::AGENT_KIND_EL: {
      auto policy = harness::ElPolicy::Create(TrialElOptions(arm, trial));
      if (!policy.ok()) return policy.status();
      return std::unique_ptr<harness::Policy>(*std::move(policy));
    }
    case sweep::v1::AGENT_KIND_RL: {
      // The policy plans with the session's rewards, read at Start.
      auto policy = harness::RlPolicy::Create(TrialRlOptions(arm, trial, {}));
      if (!policy.ok()) return policy.status();
      return std::unique_ptr<harness::Policy>(*std::move(policy));
    }
    default:
      return absl::FailedPreconditionError(
          "the arm's agent is not built in: it runs as a command");
  }
}

}  // namespace umwelt::experiments
