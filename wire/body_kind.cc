#include "wire/body_kind.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "wire/convert.h"

namespace umwelt::wire {
namespace {

bool Scoped(const v1::BodySpec& body) {
  return body.kind_case() == v1::BodySpec::kScoped;
}

}  // namespace

absl::Status ValidateBody(const v1::BodySpec& body) {
  if (Scoped(body)) {
    const double s = body.scoped().scope();
    if (!std::isfinite(s) || s <= 0 || s > 1e6) {
      return absl::InvalidArgumentError(absl::StrCat(
          "body.scoped.scope is ", s, "; it must be a number in (0, 1e6]"));
    }
  }
  return absl::OkStatus();
}

bool SameBody(const v1::BodySpec& a, const v1::BodySpec& b) {
  if (Scoped(a) != Scoped(b)) return false;
  return !Scoped(a) || a.scoped().scope() == b.scoped().scope();
}

bool ReceivesReward(const v1::BodySpec& body) { return Scoped(body); }

bool HasPercept(const v1::BodySpec& body) { return Scoped(body); }

void Perceive(const world::World& world, int index, const v1::BodySpec& body,
              v1::Percept* out) {
  ToProto(world.Perceive(index, body.scoped().scope()), out,
          body.scoped().packed_percept());
}

void FillResult(const world::World& world, int index, const v1::BodySpec& body,
                const world::Outcome& outcome, v1::Result* result) {
  result->set_experiment(ToProto(outcome.experiment));
  result->set_success(outcome.success);
  if (HasPercept(body)) Perceive(world, index, body, result->mutable_percept());
  if (ReceivesReward(body)) result->set_reward(outcome.reward);
}

void DescribeBody(const world::World& world, int index,
                  const v1::BodySpec& body, v1::JoinResponse* join) {
  auto* desc = join->mutable_body();
  *desc->mutable_spec() = body;
  desc->add_experiments(v1::EXPERIMENT_TYPE_STEP);
  desc->add_experiments(v1::EXPERIMENT_TYPE_TURN_LEFT);
  desc->add_experiments(v1::EXPERIMENT_TYPE_TURN_RIGHT);
  desc->set_has_percept(HasPercept(body));
  desc->set_has_reward(ReceivesReward(body));
  if (HasPercept(body)) Perceive(world, index, body, join->mutable_percept());
}

void ApplyRewardRule(const v1::BodySpec& body, v1::AgentScore* score) {
  if (!ReceivesReward(body)) score->set_reward(0);
}

std::string BodyName(const v1::BodySpec& body, BodyText form) {
  if (Scoped(body)) {
    const double scope = body.scoped().scope();
    switch (form) {
      case BodyText::kShort:
        return absl::StrCat("scoped ", scope);
      case BodyText::kName:
        return absl::StrCat("scoped body, scope ", scope);
      case BodyText::kExplained:
        return absl::StrCat("scoped body, scope ", scope,
                            " (perceives the cells within it; gets rewards)");
    }
  }
  switch (form) {
    case BodyText::kShort:
      return "enactive";
    case BodyText::kName:
      return "enactive body";
    case BodyText::kExplained:
      break;
  }
  return "enactive body (perceives only its results; no reward)";
}

}  // namespace umwelt::wire
