#include "experiments/agent_kinds.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "agents/harness/policies.h"

namespace umwelt::experiments {
namespace {

using sweep::v1::SweepArm;
namespace sv1 = sweep::v1;

absl::Status Invalid(const std::string& path, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", why));
}

bool HasAny(const sv1::ParameterValues& values) {
  return values.values_size() > 0 || values.ranges_size() > 0 ||
         values.has_powers_of_two();
}

// A choice of an arm that names an enum: the default when unspecified,
// and a known value.
template <typename Enum>
absl::Status ResolveChoice(const std::string& path, Enum value, Enum fallback,
                           bool (*valid)(int), void (SweepArm::*set)(Enum),
                           SweepArm* arm, const char* what = "value") {
  if (value == Enum{}) (arm->*set)(value = fallback);
  if (!valid(value)) {
    return Invalid(
        path, absl::StrCat("unknown ", what, " ", static_cast<int>(value)));
  }
  return absl::OkStatus();
}

// The EL arm: depth d (the agent's default when not given), its
// proclivity and what d counts, named, known, and its depths allowed by
// what they count.
absl::Status ResolveEl(const std::string& path, SweepArm* arm) {
  if (arm->depth().values_size() == 0) {
    arm->mutable_depth()->add_values(el::Options().depth);
  }
  if (absl::Status s = ResolveChoice(path + ".proclivity", arm->proclivity(),
                                     sv1::EL_PROCLIVITY_EXPECTED_VALENCE,
                                     sv1::ElProclivity_IsValid,
                                     &SweepArm::set_proclivity, arm);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = ResolveChoice(
          path + ".probability", arm->probability(), sv1::EL_PROBABILITY_SHARE,
          sv1::ElProbability_IsValid, &SweepArm::set_probability, arm);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = ResolveChoice(
          path + ".depth_counts", arm->depth_counts(),
          sv1::EL_DEPTH_COUNTS_INTENDED_STEPS, sv1::ElDepthCounts_IsValid,
          &SweepArm::set_depth_counts, arm);
      !s.ok()) {
    return s;
  }
  if (arm->depth_counts() == sv1::EL_DEPTH_COUNTS_LEARNED_STEPS) {
    for (double d : arm->depth().values()) {
      if (d < 2) {
        return Invalid(path + ".depth",
                       "depth 1 counts no learned composite; with "
                       "EL_DEPTH_COUNTS_LEARNED_STEPS depth is 2 … 64");
      }
    }
  }
  return absl::OkStatus();
}

// The RL arm: scope δ (the agent's default when not given), its
// algorithm, γ, tie order and scope mode, named and known.
absl::Status ResolveRl(const std::string& path, SweepArm* arm) {
  if (arm->scope().values_size() == 0) {
    arm->mutable_scope()->add_values(rl::Options().scope);
  }
  if (absl::Status s =
          ResolveChoice(path + ".rl_algorithm", arm->rl_algorithm(),
                        sv1::RL_ALGORITHM_PLANNER, sv1::RlAlgorithm_IsValid,
                        &SweepArm::set_rl_algorithm, arm, "algorithm");
      !s.ok()) {
    return s;
  }
  if (!arm->has_gamma()) arm->set_gamma(rl::Options().gamma);
  if (!(arm->gamma() >= 0 && arm->gamma() < 1)) {
    return Invalid(path + ".gamma", absl::StrCat(FormatNumber(arm->gamma()),
                                                 " is not in [0, 1)"));
  }
  if (absl::Status s = ResolveChoice(
          path + ".ties", arm->ties(), sv1::RL_TIE_ORDER_STEP_FIRST,
          sv1::RlTieOrder_IsValid, &SweepArm::set_ties, arm);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = ResolveChoice(
          path + ".scope_mode", arm->scope_mode(), sv1::RL_SCOPE_MODE_MOVING,
          sv1::RlScopeMode_IsValid, &SweepArm::set_scope_mode, arm);
      !s.ok()) {
    return s;
  }
  if (arm->has_frontier_value() && !std::isfinite(arm->frontier_value())) {
    return Invalid(path + ".frontier_value", "not finite");
  }
  return absl::OkStatus();
}

absl::Status ResolveCommand(const std::string&, SweepArm*) {
  return absl::OkStatus();
}

template <typename PolicyType, typename Options>
absl::StatusOr<std::unique_ptr<harness::Policy>> Make(const Options& options) {
  auto policy = PolicyType::Create(options);
  if (!policy.ok()) return policy.status();
  return std::unique_ptr<harness::Policy>(*std::move(policy));
}

absl::StatusOr<std::unique_ptr<harness::Policy>> ElTrialPolicy(
    const SweepArm& arm, const Trial& trial) {
  return Make<harness::ElPolicy>(TrialElOptions(arm, trial));
}

absl::StatusOr<std::unique_ptr<harness::Policy>> RlTrialPolicy(
    const SweepArm& arm, const Trial& trial) {
  return Make<harness::RlPolicy>(TrialRlOptions(arm, trial));
}

const AgentKind kAgentKinds[] = {
    {sv1::AGENT_KIND_EL, "el", ResolveEl, ElTrialPolicy},
    {sv1::AGENT_KIND_RL, "rl", ResolveRl, RlTrialPolicy},
    {sv1::AGENT_KIND_COMMAND, "command", ResolveCommand},
};

// A field of an arm that only some kinds may set, in the order they are
// checked.
struct OwnedField {
  const char* field;
  bool (*set)(const SweepArm& arm);
  bool el, rl, command;  // who may set it
  const char* refusal;
};

const OwnedField kOwnedFields[] = {
    {"scope", [](const SweepArm& a) { return HasAny(a.scope()); }, false, true,
     true,
     "an EL arm has no scope (the enactive body perceives nothing); vary "
     "depth instead"},
    {"depth", [](const SweepArm& a) { return HasAny(a.depth()); }, true, false,
     true,
     "an RL arm has no depth (that is the EL agent's d); vary scope "
     "instead"},
    {"rl_algorithm",
     [](const SweepArm& a) {
       return a.rl_algorithm() != sv1::RL_ALGORITHM_UNSPECIFIED;
     },
     false, true, false, "applies to RL arms only"},
    {"gamma", [](const SweepArm& a) { return a.has_gamma(); }, false, true,
     false, "applies to RL arms only"},
    {"ties",
     [](const SweepArm& a) {
       return a.ties() != sv1::RL_TIE_ORDER_UNSPECIFIED;
     },
     false, true, false, "applies to RL arms only"},
    {"scope_mode",
     [](const SweepArm& a) {
       return a.scope_mode() != sv1::RL_SCOPE_MODE_UNSPECIFIED;
     },
     false, true, false, "applies to RL arms only"},
    {"frontier_value", [](const SweepArm& a) { return a.has_frontier_value(); },
     false, true, false, "applies to RL arms only"},
    {"proclivity",
     [](const SweepArm& a) {
       return a.proclivity() != sv1::EL_PROCLIVITY_UNSPECIFIED;
     },
     true, false, false, "applies to EL arms only"},
    {"depth_counts",
     [](const SweepArm& a) {
       return a.depth_counts() != sv1::EL_DEPTH_COUNTS_UNSPECIFIED;
     },
     true, false, false, "applies to EL arms only"},
    {"probability",
     [](const SweepArm& a) {
       return a.probability() != sv1::EL_PROBABILITY_UNSPECIFIED;
     },
     true, false, false, "applies to EL arms only"},
    {"command", [](const SweepArm& a) { return !a.command().empty(); }, false,
     false, true,
     "applies to AGENT_KIND_COMMAND arms only (to run every arm through a "
     "program, use --agent-cmd)"},
};

bool MaySet(const OwnedField& f, sv1::AgentKind kind) {
  switch (kind) {
    case sv1::AGENT_KIND_EL:
      return f.el;
    case sv1::AGENT_KIND_RL:
      return f.rl;
    default:
      return f.command;
  }
}

}  // namespace

absl::StatusOr<const AgentKind*> KindOf(sweep::v1::AgentKind kind,
                                        const std::string& path) {
  for (const AgentKind& k : kAgentKinds) {
    if (k.kind == kind) return &k;
  }
  if (kind == sv1::AGENT_KIND_UNSPECIFIED) {
    return Invalid(path + ".agent",
                   "missing; use AGENT_KIND_EL, AGENT_KIND_RL or "
                   "AGENT_KIND_COMMAND");
  }
  return Invalid(path + ".agent",
                 absl::StrCat("unknown agent kind ", static_cast<int>(kind)));
}

absl::Status CheckFieldsOfKind(const SweepArm& arm, const std::string& path) {
  for (const OwnedField& f : kOwnedFields) {
    if (f.set(arm) && !MaySet(f, arm.agent())) {
      return Invalid(absl::StrCat(path, ".", f.field), f.refusal);
    }
  }
  return absl::OkStatus();
}

bool BuiltIn(const SweepArm& arm) {
  auto kind = KindOf(arm.agent(), "");
  return kind.ok() && (*kind)->policy != nullptr;
}

absl::StatusOr<std::unique_ptr<harness::Policy>> MakeTrialPolicy(
    const SweepArm& arm, const Trial& trial) {
  if (!BuiltIn(arm)) {
    return absl::FailedPreconditionError(
        "the arm's agent is not built in: it runs as a command");
  }
  return (*KindOf(arm.agent(), ""))->policy(arm, trial);
}

el::Options TrialElOptions(const SweepArm& arm, const Trial& trial) {
  const auto& v = arm.valences();
  el::Options options;
  options.depth = trial.depth.value_or(options.depth);
  options.alpha = trial.alpha;
  options.seed = trial.agent_seed;
  options.valences = ElValences(v);
  options.proclivity =
      arm.proclivity() == sv1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE
          ? el::Proclivity::kWeightTimesValence
          : el::Proclivity::kExpectedValence;
  options.depth_counts =
      arm.depth_counts() == sv1::EL_DEPTH_COUNTS_LEARNED_STEPS
          ? el::DepthCounts::kLearnedSteps
          : el::DepthCounts::kIntendedSteps;
  options.probability = arm.probability() == sv1::EL_PROBABILITY_LAPLACE
                            ? el::Probability::kLaplace
                            : el::Probability::kShare;
  return options;
}

rl::Options TrialRlOptions(const SweepArm& arm, const Trial& trial) {
  rl::Options options;
  options.scope = trial.scope.value_or(options.scope);
  options.alpha = trial.alpha;
  options.seed = trial.agent_seed;
  options.gamma = arm.gamma();
  options.algo = arm.rl_algorithm() == sv1::RL_ALGORITHM_Q ? rl::Algo::kQ
                                                           : rl::Algo::kPlanner;
  switch (arm.ties()) {
    case sv1::RL_TIE_ORDER_TURNS_FIRST:
      options.ties = rl::TieOrder::kTurnsFirst;
      break;
    case sv1::RL_TIE_ORDER_RANDOM:
      options.ties = rl::TieOrder::kRandom;
      break;
    default:
      options.ties = rl::TieOrder::kStepFirst;
  }
  options.scope_mode = arm.scope_mode() == sv1::RL_SCOPE_MODE_FIXED_DISC
                           ? rl::ScopeMode::kFixedDisc
                           : rl::ScopeMode::kMoving;
  if (arm.has_frontier_value()) options.frontier_value = arm.frontier_value();
  return options;
}

}  // namespace umwelt::experiments
