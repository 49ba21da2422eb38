#include "agents/el/agent.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "world/check.h"

namespace umwelt::el {
namespace {

// RebuildEnacted without the checks: `steps` is known to be well formed.
InteractionId Rebuild(Memory& memory, InteractionId intended,
                      absl::Span<const InteractionId> steps, size_t& next) {
  const Interaction& interaction = memory.at(intended);
  if (interaction.primitive()) return steps[next++];
  const InteractionId pre = interaction.pre;
  const InteractionId post = interaction.post;
  const InteractionId enacted_pre = Rebuild(memory, pre, steps, next);
  if (enacted_pre != pre) return enacted_pre;
  const InteractionId enacted_post = Rebuild(memory, post, steps, next);
  if (enacted_post == post) return intended;
  return memory.Record(pre, enacted_post);
}

}  // namespace

std::vector<InteractionId> BuildContext(const Memory& memory,
                                        const History& history) {
  std::vector<InteractionId> context;
  auto add = [&context](InteractionId id) {
    if (id != kNoInteraction &&
        std::find(context.begin(), context.end(), id) == context.end()) {
      context.push_back(id);
    }
  };
  if (history.previous != kNoInteraction) {
    add(history.previous);
    add(memory.at(history.previous).post);  // kNoInteraction if primitive
  }
  add(history.super);
  return context;
}

std::vector<InteractionId> Activate(const Memory& memory,
                                    absl::Span<const InteractionId> context) {
  std::vector<InteractionId> activated;
  for (InteractionId pre : context) {
    absl::Span<const InteractionId> learned = memory.LearnedWithPre(pre);
    activated.insert(activated.end(), learned.begin(), learned.end());
  }
  return activated;
}

const char* ProclivityName(Proclivity proclivity) {
  return proclivity == Proclivity::kExpectedValence ? "expected-valence"
                                                    : "weight-times-valence";
}

const char* ProbabilityName(Probability probability) {
  return probability == Probability::kShare ? "share" : "laplace";
}

const char* DepthCountsName(DepthCounts counts) {
  return counts == DepthCounts::kIntendedSteps ? "intended-steps"
                                               : "learned-steps";
}

absl::StatusOr<Proclivity> ParseProclivity(std::string_view name) {
  for (Proclivity p :
       {Proclivity::kExpectedValence, Proclivity::kWeightTimesValence}) {
    if (name == ProclivityName(p)) return p;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown proclivity '", std::string(name),
                   "' (expected expected-valence or weight-times-valence)"));
}

absl::StatusOr<Probability> ParseProbability(std::string_view name) {
  for (Probability p : {Probability::kShare, Probability::kLaplace}) {
    if (name == ProbabilityName(p)) return p;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown probability estimate '", std::string(name),
                   "' (expected share or laplace)"));
}

absl::StatusOr<DepthCounts> ParseDepthCounts(std::string_view name) {
  for (DepthCounts c :
       {DepthCounts::kIntendedSteps, DepthCounts::kLearnedSteps}) {
    if (name == DepthCountsName(c)) return c;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown depth counting '", std::string(name),
                   "' (expected intended-steps or learned-steps)"));
}

std::vector<Proposal> Propose(const Memory& memory,
                              absl::Span<const InteractionId> activated,
                              Proclivity proclivity, Probability probability) {
  std::vector<Proposal> proposals;
  proposals.reserve(world::kExperimentCount + activated.size());
  absl::flat_hash_map<InteractionId, size_t> slot;
  auto entry = [&](InteractionId intention) -> Proposal& {
    auto [it, inserted] = slot.try_emplace(intention, proposals.size());
    if (inserted) proposals.push_back(Proposal{.intention = intention});
    return proposals[it->second];
  };
  for (int e = 0; e < world::kExperimentCount; ++e) {
    entry(Memory::PrimitiveId(static_cast<world::Experiment>(e), true));
  }
  for (InteractionId id : activated) {
    const Interaction& composite = memory.at(id);
    UMWELT_DCHECK(!composite.primitive() && composite.weight >= 1);
    Proposal& p = entry(composite.post);
    p.proposed += composite.weight * memory.at(composite.post).valence;
    p.weight += composite.weight;
  }
  // `proposed` of an entry is now exactly the activated composites'
  // prediction of that interaction, which is what an alternate's expected
  // failure needs.
  for (Proposal& proposal : proposals) {
    for (InteractionId alternate : memory.at(proposal.intention).alternates) {
      auto it = slot.find(alternate);
      if (it != slot.end()) {
        proposal.expected_failure += proposals[it->second].proposed;
        proposal.alternate_weight += proposals[it->second].weight;
      }
    }
  }
  for (Proposal& proposal : proposals) {
    double sum = proposal.proposed + proposal.expected_failure;
    // Per intention, not over all of A_t: a normaliser shared by every
    // proposal would leave the argmax of the weighted sums unchanged.
    double predicted = proposal.weight + proposal.alternate_weight;
    if (proclivity == Proclivity::kWeightTimesValence) {
      proposal.proclivity = sum;
      continue;
    }
    if (probability == Probability::kLaplace) {
      const Interaction& i = memory.at(proposal.intention);
      const InteractionId other = Memory::PrimitiveId(i.experiment, !i.success);
      sum += i.valence + memory.at(other).valence;
      predicted += 2;
    }
    proposal.proclivity = predicted > 0 ? sum / predicted : 0.0;
  }
  return proposals;
}

InteractionId SelectIntention(absl::Span<const Proposal> proposals,
                              world::Rng& rng) {
  // Every primitive experiment is proposed, whatever was activated.
  UMWELT_DCHECK(proposals.size() >= world::kExperimentCount);
  double best = proposals.front().proclivity;
  for (const Proposal& p : proposals) best = std::max(best, p.proclivity);
  std::vector<InteractionId> tied;
  for (const Proposal& p : proposals) {
    if (p.proclivity == best) tied.push_back(p.intention);
  }
  if (tied.size() == 1) return tied.front();
  return tied[static_cast<size_t>(rng.Uniform(tied.size()))];
}

absl::StatusOr<InteractionId> RebuildEnacted(
    Memory& memory, InteractionId intended,
    absl::Span<const InteractionId> steps) {
  if (intended >= memory.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown intended interaction ", intended));
  }
  std::vector<InteractionId> plan;
  memory.AppendSteps(intended, &plan);
  if (steps.empty() || steps.size() > plan.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "enacted ", steps.size(), " steps of an intention of ", plan.size()));
  }
  for (size_t i = 0; i < steps.size(); ++i) {
    if (steps[i] >= Memory::kPrimitiveCount ||
        memory.at(steps[i]).experiment != memory.at(plan[i]).experiment) {
      return absl::InvalidArgumentError(absl::StrCat(
          "step ", i, " is not a result of the intended experiment"));
    }
    const bool last = i + 1 == steps.size();
    if (!last && steps[i] != plan[i]) {
      return absl::InvalidArgumentError(absl::StrCat(
          "step ", i, " differs from the intention but is not the last"));
    }
    if (last && steps.size() < plan.size() && steps[i] == plan[i]) {
      return absl::InvalidArgumentError(
          "the steps stop before the intention ended or failed");
    }
  }
  size_t next = 0;
  return Rebuild(memory, intended, steps, next);
}

std::vector<InteractionId> Learn(Memory& memory, History& history,
                                 InteractionId enacted, int limit) {
  std::vector<InteractionId> learned;
  const auto fits = [&](InteractionId pre, InteractionId post) {
    return pre != kNoInteraction && post != kNoInteraction &&
           static_cast<int64_t>(memory.at(pre).length) +
                   memory.at(post).length <=
               limit;
  };
  InteractionId super = kNoInteraction;
  if (fits(history.previous, enacted)) {
    super = memory.Reinforce(history.previous, enacted);
    learned.push_back(super);
  }
  if (fits(history.penultimate, super)) {
    learned.push_back(memory.Reinforce(history.penultimate, super));
  }
  if (fits(history.super, enacted)) {
    learned.push_back(memory.Reinforce(history.super, enacted));
  }
  history.penultimate = history.previous;
  history.previous = enacted;
  history.super = super;
  return learned;
}

Agent::Agent(const Options& options)
    : options_(options), memory_(options.valences), rng_(options.seed) {}

absl::StatusOr<Agent> Agent::Create(const Options& options) {
  if (options.proclivity != Proclivity::kExpectedValence &&
      options.proclivity != Proclivity::kWeightTimesValence) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown proclivity ", static_cast<int>(options.proclivity)));
  }
  if (options.depth_counts == DepthCounts::kIntendedSteps) {
    if (options.depth < 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "depth must be at least 1 (intended steps), got ", options.depth));
    }
  } else if (options.depth_counts == DepthCounts::kLearnedSteps) {
    if (options.depth < 2) {
      return absl::InvalidArgumentError(absl::StrCat(
          "depth must be at least 2 when it counts learned steps (with 1 "
          "nothing can be learned), got ",
          options.depth));
    }
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown depth counting ", static_cast<int>(options.depth_counts)));
  }
  if (options.depth > 1024) {
    return absl::InvalidArgumentError(
        absl::StrCat("depth must be at most 1024, got ", options.depth));
  }
  if (!(options.alpha >= 0.0 && options.alpha <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("alpha must be in [0, 1], got ", options.alpha));
  }
  const Valences& v = options.valences;
  for (double x : {v.step_ok, v.step_fail, v.turn_left, v.turn_right}) {
    if (!std::isfinite(x)) {
      return absl::InvalidArgumentError(
          absl::StrCat("valences must be finite, got ", x));
    }
  }
  return Agent(options);
}

std::vector<InteractionId> Agent::Context() const {
  return BuildContext(memory_, history_);
}

std::vector<InteractionId> Agent::Activated() const {
  return Activate(memory_, Context());
}

std::vector<Proposal> Agent::Proposals() const {
  return Propose(memory_, Activated(), options_.proclivity,
                 options_.probability);
}

void Agent::Decide() {
  decided_now_ = true;
  activated_now_ = 0;
  proposals_now_ = 0;
  // Always one draw, so the stream does not depend on alpha.
  random_now_ = rng_.Bernoulli(options_.alpha);
  if (random_now_) {
    const auto experiment =
        static_cast<world::Experiment>(rng_.Uniform(world::kExperimentCount));
    intention_ = Memory::PrimitiveId(experiment, true);
  } else {
    const std::vector<InteractionId> activated = Activated();
    const std::vector<Proposal> proposals =
        Propose(memory_, activated, options_.proclivity, options_.probability);
    activated_now_ = static_cast<uint32_t>(activated.size());
    proposals_now_ = static_cast<uint32_t>(proposals.size());
    intention_ = SelectIntention(proposals, rng_);
    chosen_proclivity_.reset();
    for (const Proposal& p : proposals) {
      if (p.intention == intention_) chosen_proclivity_ = p.proclivity;
    }
  }
  random_cycle_ = random_now_;
  if (random_now_) chosen_proclivity_.reset();
  plan_.clear();
  enacted_.clear();
  memory_.AppendSteps(intention_, &plan_);
  ++stats_.decisions;
  if (random_now_) ++stats_.random_decisions;
  stats_.longest_intention =
      std::max(stats_.longest_intention, static_cast<uint32_t>(plan_.size()));
}

std::optional<Agent::Enacting> Agent::enacting() const {
  if (!pending_) return std::nullopt;
  Enacting e;
  e.intention = intention_;
  e.length = static_cast<uint32_t>(plan_.size());
  e.step = static_cast<uint32_t>(enacted_.size());
  e.random = random_cycle_;
  e.proclivity = chosen_proclivity_;
  return e;
}

world::Experiment Agent::NextExperiment() {
  if (!pending_) {
    if (!in_cycle()) {
      Decide();
    } else {
      decided_now_ = false;
      random_now_ = false;
      activated_now_ = 0;
      proposals_now_ = 0;
    }
    pending_ = true;
  }
  return memory_.at(plan_[enacted_.size()]).experiment;
}

absl::StatusOr<StepRecord> Agent::OnResult(bool success) {
  if (!pending_) {
    return absl::FailedPreconditionError(
        "OnResult without a pending experiment: call NextExperiment first");
  }
  pending_ = false;
  const size_t position = enacted_.size();
  const InteractionId expected = plan_[position];
  const world::Experiment experiment = memory_.at(expected).experiment;
  const InteractionId primitive = Memory::PrimitiveId(experiment, success);
  enacted_.push_back(primitive);

  StepRecord record;
  record.step = stats_.steps;
  record.experiment = experiment;
  record.success = success;
  record.enacted_primitive = primitive;
  record.valence = memory_.at(primitive).valence;
  record.negative = record.valence < 0.0;
  record.bump = experiment == world::Experiment::kStep && !success;
  record.intention = intention_;
  record.intention_length = static_cast<uint32_t>(plan_.size());
  record.position = static_cast<uint32_t>(position);
  record.decided = decided_now_;
  record.random = random_now_;
  record.activated = activated_now_;
  record.proposals = proposals_now_;

  ++stats_.steps;
  if (record.negative) ++stats_.negatives;
  if (record.bump) ++stats_.bumps;
  stats_.valence += record.valence;

  if (primitive != expected || enacted_.size() == plan_.size()) {
    // The steps are well formed by construction: every earlier one matched
    // its plan step, and this one is unexpected or the last.
    size_t next = 0;
    const InteractionId enacted = Rebuild(memory_, intention_, enacted_, next);
    memory_.AddAlternate(intention_, enacted);
    Learn(memory_, history_, enacted, options_.LearnedLimit());
    record.cycle_ended = true;
    record.enacted = enacted;
    record.intention_succeeded = enacted == intention_;
    ++stats_.cycles;
    if (record.intention_succeeded) ++stats_.intentions_succeeded;
    intention_ = kNoInteraction;
    plan_.clear();
    enacted_.clear();
  }
  record.memory_size = memory_.learned_count();
  last_step_ = record;
  return record;
}

}  // namespace umwelt::el
