#include "agents/harness/policies.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "wire/convert.h"

namespace umwelt::harness {
namespace {

// FAILED_PRECONDITION unless the body offers every primitive experiment.
absl::Status CheckExperiments(const v1::BodyDescription& body) {
  for (v1::ExperimentType needed :
       {v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_TURN_LEFT,
        v1::EXPERIMENT_TYPE_TURN_RIGHT}) {
    if (std::find(body.experiments().begin(), body.experiments().end(),
                  needed) == body.experiments().end()) {
      return absl::FailedPreconditionError(
          absl::StrCat("the body the server gave does not offer ",
                       v1::ExperimentType_Name(needed)));
    }
  }
  return absl::OkStatus();
}

// FAILED_PRECONDITION unless `result` answers `sent`.
absl::Status CheckAnswers(const v1::Result& result, world::Experiment sent) {
  if (result.experiment() != wire::ToProto(sent)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the result is for ", v1::ExperimentType_Name(result.experiment()),
        " but the agent tried ", world::ExperimentName(sent)));
  }
  return absl::OkStatus();
}

void AddValue(v1::Annotation* out, const char* name, double value) {
  v1::AnnotationValue* v = out->add_values();
  v->set_name(name);
  v->set_value(value);
}

// `text` cut to at most kMaxAnnotationText bytes, ending in "..." when cut
// (labels are ASCII).
std::string CutText(std::string text) {
  if (text.size() > kMaxAnnotationText) {
    text.resize(kMaxAnnotationText - 3);
    text += "...";
  }
  return text;
}

}  // namespace

// ElPolicy ------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<ElPolicy>> ElPolicy::Create(
    const el::Options& options) {
  auto agent = el::Agent::Create(options);
  if (!agent.ok()) return agent.status();
  return std::unique_ptr<ElPolicy>(new ElPolicy(*std::move(agent)));
}

std::string ElPolicy::Label() const {
  const el::Options& o = agent_.options();
  return absl::StrCat(
      "el d=", o.depth, " (", el::DepthCountsName(o.depth_counts), ") ",
      el::ProclivityName(o.proclivity),
      o.probability == el::Probability::kShare
          ? ""
          : absl::StrCat(" P=", el::ProbabilityName(o.probability)),
      " alpha=", o.alpha, " seed=", o.seed);
}

v1::BodySpec ElPolicy::Body() const {
  v1::BodySpec body;
  body.mutable_enactive();
  return body;
}

absl::StatusOr<world::Experiment> ElPolicy::Start(const v1::JoinResponse& join,
                                                  const v1::SessionInfo&) {
  if (!join.body().spec().has_enactive()) {
    return absl::FailedPreconditionError(
        "the server did not give the EL agent an enactive body");
  }
  if (absl::Status s = CheckExperiments(join.body()); !s.ok()) return s;
  sent_ = agent_.NextExperiment();
  return *sent_;
}

absl::Status ElPolicy::Observe(const v1::Result& result, TickRecord* record) {
  if (!sent_.has_value()) {
    return absl::FailedPreconditionError(
        "ElPolicy::Observe without an experiment sent");
  }
  if (absl::Status s = CheckAnswers(result, *sent_); !s.ok()) return s;
  sent_.reset();
  auto step = agent_.OnResult(result.success());
  if (!step.ok()) return step.status();
  record->valence = step->valence;
  record->negative = step->negative;
  record->memory = step->memory_size;
  record->intention_length = step->intention_length;
  return absl::OkStatus();
}

absl::StatusOr<world::Experiment> ElPolicy::Decide() {
  sent_ = agent_.NextExperiment();
  return *sent_;
}

bool ElPolicy::Annotate(v1::Annotation* out) const {
  const std::optional<el::Agent::Enacting> e = agent_.enacting();
  if (!e.has_value()) return false;
  out->set_text(CutText(agent_.memory().Label(e->intention)));
  AddValue(out, "step", e->step);
  AddValue(out, "length", e->length);
  AddValue(out, "random", e->random ? 1 : 0);
  if (e->proclivity.has_value() && std::isfinite(*e->proclivity)) {
    AddValue(out, "proclivity", *e->proclivity);
  }
  return true;
}

Policy::Summary ElPolicy::Summarize() const {
  Summary s;
  s.memory = agent_.memory().learned_count();
  s.longest_intention = agent_.stats().longest_intention;
  s.intention_success_rate = agent_.stats().success_rate();
  s.random_decisions = agent_.stats().random_decisions;
  return s;
}

// RlPolicy ------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<RlPolicy>> RlPolicy::Create(
    const rl::Options& options) {
  if (absl::Status s = rl::ValidateOptions(options); !s.ok()) return s;
  return std::unique_ptr<RlPolicy>(new RlPolicy(options));
}

std::string RlPolicy::Label() const {
  return absl::StrCat(
      "rl ", options_.algo == rl::Algo::kQ ? "q" : "planner",
      " scope=", options_.scope, " (", rl::ScopeModeName(options_.scope_mode),
      ", ties ", rl::TieOrderName(options_.ties), ") gamma=", options_.gamma,
      " alpha=", options_.alpha, " seed=", options_.seed);
}

std::string RlPolicy::memory_name() const {
  return options_.algo == rl::Algo::kQ ? "Q-table states" : "planner states";
}

v1::BodySpec RlPolicy::Body() const {
  v1::BodySpec body;
  body.mutable_scoped()->set_scope(options_.scope);
  // One byte a cell rather than a message a cell (servers without the
  // capability send cells, which FromProto reads as well).
  body.mutable_scoped()->set_packed_percept(true);
  return body;
}

absl::StatusOr<world::Experiment> RlPolicy::Start(
    const v1::JoinResponse& join, const v1::SessionInfo& session) {
  const v1::BodyDescription& body = join.body();
  if (!body.spec().has_scoped() || !body.has_percept() || !body.has_reward()) {
    return absl::FailedPreconditionError(
        "the server did not give the RL agent a scoped body with a percept "
        "and rewards");
  }
  if (body.spec().scoped().scope() != options_.scope) {
    return absl::FailedPreconditionError(
        absl::StrCat("the server gave a body of scope ",
                     body.spec().scoped().scope(), ", not ", options_.scope));
  }
  if (absl::Status s = CheckExperiments(body); !s.ok()) return s;
  const v1::RewardTable& r = session.config().rewards();
  options_.rewards = {r.food(), r.free(), r.obstacle(), r.turn()};
  auto agent = rl::Agent::Create(options_);
  if (!agent.ok()) return agent.status();
  agent_ = *std::move(agent);
  auto percept = wire::FromProto(join.percept());
  if (!percept.ok()) return percept.status();
  return agent_->Act(std::nullopt, *percept);
}

absl::Status RlPolicy::Observe(const v1::Result& result, TickRecord* record) {
  if (agent_ == nullptr) {
    return absl::FailedPreconditionError("RlPolicy::Observe before Start");
  }
  if (!result.has_reward() || !result.has_percept()) {
    return absl::FailedPreconditionError(
        "a result for the scoped body carries no reward or no percept");
  }
  auto tried = wire::FromProto(result.experiment());
  if (!tried.ok()) return tried.status();
  const rl::Result previous{*tried, result.success(), result.reward()};
  auto percept = wire::FromProto(result.percept());
  if (!percept.ok()) return percept.status();
  auto next = agent_->Act(previous, *percept);
  if (!next.ok()) return next.status();
  next_ = *next;
  record->negative = result.reward() < 0;
  record->ate_food = *tried == world::Experiment::kStep && result.success() &&
                     result.reward() == options_.rewards.food;
  record->memory = Memory();
  return absl::OkStatus();
}

absl::StatusOr<world::Experiment> RlPolicy::Decide() {
  if (!next_.has_value()) {
    return absl::FailedPreconditionError("RlPolicy::Decide before Observe");
  }
  const world::Experiment e = *next_;
  next_.reset();
  return e;
}

bool RlPolicy::Annotate(v1::Annotation* out) const {
  if (agent_ == nullptr || !agent_->last_choice().has_value()) return false;
  const rl::Agent::Choice& c = *agent_->last_choice();
  AddValue(out, "exploring", c.exploring ? 1 : 0);
  if (c.value.has_value() && std::isfinite(*c.value)) {
    AddValue(out, "value", *c.value);
  }
  return true;
}

uint64_t RlPolicy::Memory() const {
  if (agent_ == nullptr) return 0;
  const rl::Statistics& s = agent_->statistics();
  return options_.algo == rl::Algo::kQ ? s.q_states
                                       : static_cast<uint64_t>(s.states);
}

Policy::Summary RlPolicy::Summarize() const {
  Summary s;
  s.memory = Memory();
  if (agent_ != nullptr) {
    s.random_decisions = agent_->statistics().random_experiments;
  }
  return s;
}

}  // namespace umwelt::harness
