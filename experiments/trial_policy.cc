#include "experiments/trial_policy.h"

#include <utility>

#include "agents/harness/policies.h"

namespace umwelt::experiments {

absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const sweep::v1::SweepArm& arm, const Trial& trial) {
  switch (arm.agent()) {
    case sweep::v1::AGENT_KIND_EL: {
      const auto& v = arm.valences();
      el::Options options;
      options.depth = trial.depth.value_or(4);
      options.alpha = trial.alpha;
      options.seed = trial.agent_seed;
      options.valences = {v.step_ok(), v.step_fail(), v.turn_left(),
                          v.turn_right()};
      auto policy = harness::ElPolicy::Create(options);
      if (!policy.ok()) return policy.status();
      return std::unique_ptr<harness::Policy>(*std::move(policy));
    }
    case sweep::v1::AGENT_KIND_RL: {
      rl::Options options;
      options.scope = trial.scope.value_or(2);
      options.alpha = trial.alpha;
      options.seed = trial.agent_seed;
      options.gamma = arm.gamma();
      options.algo = arm.rl_algorithm() == sweep::v1::RL_ALGORITHM_Q
                         ? rl::Algo::kQ
                         : rl::Algo::kPlanner;
      auto policy = harness::RlPolicy::Create(options);
      if (!policy.ok()) return policy.status();
      return std::unique_ptr<harness::Policy>(*std::move(policy));
    }
    default:
      return absl::FailedPreconditionError(
          "the arm's agent is not built in: it runs as a command");
  }
}

}  // namespace umwelt::experiments
