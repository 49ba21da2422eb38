#include "experiments/in_process_trial.h"

#include <memory>
#include <optional>
#include <utility>

#include "experiments/trial_policy.h"
#include "wire/config.h"
#include "world/world.h"

namespace umwelt::experiments {
namespace {

// The world of the trial with the agent's body placed, as a session makes
// it at Join.
absl::StatusOr<std::unique_ptr<world::World>> TrialWorld(
    const Sweep& sweep, const Trial& trial, world::RewardTable* rewards) {
  auto resolved =
      wire::Resolve(TrialSession(sweep.spec, trial), wire::Limits(), 0);
  if (!resolved.ok()) return resolved.status();
  *rewards = resolved->world.rewards;
  auto world = world::World::Create(resolved->world);
  if (!world.ok()) return world.status();
  if (auto index = (*world)->AddAgent(); !index.ok()) return index.status();
  return world;
}

absl::StatusOr<world::Outcome> Step(world::World& world, world::Experiment e) {
  const std::optional<world::Experiment> intents[] = {e};
  auto report = world.Step(intents);
  if (!report.ok()) return report.status();
  return report->outcomes[0];
}

absl::Status PlayEl(const el::Options& options, world::World& world,
                    Meter& meter, TrialResult& result) {
  auto agent = el::Agent::Create(options);
  if (!agent.ok()) return agent.status();
  while (!world.ended()) {
    const uint64_t tick = world.tick();
    const world::Experiment e = agent->NextExperiment();
    auto outcome = Step(world, e);
    if (!outcome.ok()) return outcome.status();
    if (auto step = agent->OnResult(outcome->success); !step.ok()) {
      return step.status();
    }
    meter.Enacted(tick, e, outcome->success, outcome->ate_food);
  }
  result.memory = agent->memory().learned_count();
  return absl::OkStatus();
}

absl::Status PlayRl(const rl::Options& options, world::World& world,
                    Meter& meter, TrialResult& result) {
  auto agent = rl::Agent::Create(options);
  if (!agent.ok()) return agent.status();
  std::optional<rl::Result> last;
  // Like the harness's policy, the agent takes each result with the percept
  // that follows it, the last one included.
  do {
    const uint64_t tick = world.tick();
    auto e = (*agent)->Act(last, world.Perceive(0, options.scope));
    if (!e.ok()) return e.status();
    auto outcome = Step(world, *e);
    if (!outcome.ok()) return outcome.status();
    last = rl::Result{*e, outcome->success, outcome->reward};
    meter.Enacted(tick, *e, outcome->success, outcome->ate_food);
  } while (!world.ended());
  if (auto e = (*agent)->Act(last, world.Perceive(0, options.scope)); !e.ok()) {
    return e.status();
  }
  const rl::Statistics& s = (*agent)->statistics();
  result.memory = options.algo == rl::Algo::kQ
                      ? s.q_states
                      : static_cast<uint64_t>(s.states);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrialResult> RunTrialInProcess(const Sweep& sweep,
                                              const Trial& trial) {
  const sweep::v1::SweepArm& arm = sweep.spec.arms(trial.arm);
  if (!BuiltIn(arm)) {
    return absl::FailedPreconditionError(
        "the arm's agent is not built in: it runs as a command");
  }
  world::RewardTable rewards;
  auto world = TrialWorld(sweep, trial, &rewards);
  if (!world.ok()) return world.status();
  Meter meter(arm.valences(), sweep.spec.window());
  TrialResult result;
  const absl::Status played =
      arm.agent() == sweep::v1::AGENT_KIND_EL
          ? PlayEl(TrialElOptions(arm, trial), **world, meter, result)
          : PlayRl(TrialRlOptions(arm, trial, rewards), **world, meter, result);
  if (!played.ok()) return played;
  std::optional<uint64_t> memory = result.memory;
  result = std::move(meter.result());
  result.memory = memory;
  result.food_placed = (*world)->food_placed();
  return result;
}

}  // namespace umwelt::experiments
