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
  options.proclivity =
      arm.proclivity() == sweep::v1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE
          ? el::Proclivity::kWeightTimesValence
          : el::Proclivity::kExpectedValence;
  options.depth_counts =
      arm.depth_counts() == sweep::v1::EL_DEPTH_COUNTS_LEARNED_STEPS
          ? el::DepthCounts::kLearnedSteps
          : el::DepthCounts::kIntendedSteps;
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
  switch (arm.ties()) {
    case sweep::v1::RL_TIE_ORDER_TURNS_FIRST:
      options.ties = rl::TieOrder::kTurnsFirst;
      break;
    case sweep::v1::RL_TIE_ORDER_RANDOM:
      options.ties = rl::TieOrder::kRandom;
      break;
    default:
      options.ties = rl::TieOrder::kStepFirst;
  }
  options.scope_mode = arm.scope_mode() == sweep::v1::RL_SCOPE_MODE_FIXED_DISC
                           ? rl::ScopeMode::kFixedDisc
                           : rl::ScopeMode::kMoving;
  if (arm.has_frontier_value()) options.frontier_value = arm.frontier_value();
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
