#include "experiments/in_process_trial.h"

#include <memory>
#include <optional>
#include <utility>

#include "agents/harness/policy.h"
#include "experiments/agent_kinds.h"
#include "wire/body_kind.h"
#include "wire/config.h"
#include "world/world.h"

namespace umwelt::experiments {
namespace {

// The trial's world, the policy's body placed in it as a session places it
// at Join, and what the Join and GetSession would have told the policy.
struct TrialWorld {
  std::unique_ptr<world::World> world;
  v1::BodySpec body;
  v1::JoinResponse join;
  v1::SessionInfo session;
};

absl::StatusOr<TrialWorld> MakeTrialWorld(const Sweep& sweep,
                                          const Trial& trial,
                                          const harness::Policy& policy) {
  auto resolved =
      wire::Resolve(TrialSession(sweep.spec, trial), wire::Limits(), 0);
  if (!resolved.ok()) return resolved.status();
  TrialWorld t;
  auto world = world::World::Create(resolved->world);
  if (!world.ok()) return world.status();
  t.world = *std::move(world);
  auto index = t.world->AddAgent();
  if (!index.ok()) return index.status();
  t.body = policy.Body();
  wire::DescribeBody(*t.world, *index, t.body, &t.join);
  t.join.set_next_tick(t.world->tick());
  t.join.set_tick_limit(t.world->config().tick_limit);
  *t.session.mutable_config() = resolved->config;
  t.session.set_status(v1::EPISODE_STATUS_RUNNING);
  return t;
}

// The tick's Result as the session would send it: the body's kind decides
// what it carries (wire/body_kind.h).
absl::Status Enact(TrialWorld& t, world::Experiment e, v1::Result* result,
                   world::Outcome* outcome) {
  const std::optional<world::Experiment> intents[] = {e};
  const uint64_t tick = t.world->tick();
  auto report = t.world->Step(intents);
  if (!report.ok()) return report.status();
  *outcome = report->outcomes[0];
  wire::FillResult(*t.world, 0, t.body, *outcome, result);
  result->set_tick(tick);
  result->set_seq(tick + 1);
  result->set_status(t.world->ended() ? v1::EPISODE_STATUS_TRUNCATED
                                      : v1::EPISODE_STATUS_RUNNING);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrialResult> RunTrialInProcess(const Sweep& sweep,
                                              const Trial& trial) {
  const sweep::v1::SweepArm& arm = sweep.spec.arms(trial.arm);
  auto policy = MakeTrialPolicy(arm, trial);
  if (!policy.ok()) return policy.status();
  auto t = MakeTrialWorld(sweep, trial, **policy);
  if (!t.ok()) return t.status();
  auto e = (*policy)->Start(t->join, t->session);
  Meter meter(arm.valences(), sweep.spec.window(), arm.record_enactions());
  v1::Result result;
  world::Outcome outcome;
  while (e.ok()) {
    const uint64_t tick = t->world->tick();
    if (absl::Status s = Enact(*t, *e, &result, &outcome); !s.ok()) return s;
    harness::TickRecord record;
    if (absl::Status s = (*policy)->Observe(result, &record); !s.ok()) {
      return s;
    }
    meter.Enacted(tick, *e, outcome.success, outcome.ate_food);
    if (t->world->ended()) break;
    e = (*policy)->Decide();
  }
  if (!e.ok()) return e.status();
  TrialResult measured = std::move(meter.result());
  measured.memory = (*policy)->Summarize().memory;
  measured.food_placed = t->world->food_placed();
  return measured;
}

}  // namespace umwelt::experiments
