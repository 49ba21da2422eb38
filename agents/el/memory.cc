#include "agents/el/memory.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace umwelt::el {

Memory::Memory(const Valences& valences) {
  interactions_.reserve(kPrimitiveCount);
  for (int e = 0; e < world::kExperimentCount; ++e) {
    for (bool success : {true, false}) {
      const auto experiment = static_cast<world::Experiment>(e);
      Interaction primitive;
      primitive.experiment = experiment;
      primitive.success = success;
      primitive.valence = valences.Of(experiment, success);
      interactions_.push_back(std::move(primitive));
    }
  }
  by_pre_.resize(interactions_.size());
}

std::optional<InteractionId> Memory::Find(InteractionId pre,
                                          InteractionId post) const {
  auto it = composites_.find(std::make_pair(pre, post));
  if (it == composites_.end()) return std::nullopt;
  return it->second;
}

InteractionId Memory::Record(InteractionId pre, InteractionId post) {
  auto [it, inserted] = composites_.try_emplace(
      std::make_pair(pre, post), static_cast<InteractionId>(size()));
  if (!inserted) return it->second;
  UMWELT_DCHECK(pre < size() && post < size());
  const Interaction& first = interactions_[pre];
  const Interaction& second = interactions_[post];
  Interaction composite;
  composite.pre = pre;
  composite.post = post;
  composite.experiment = first.experiment;
  composite.success = first.success;
  composite.valence = first.valence + second.valence;
  composite.length = first.length + second.length;
  interactions_.push_back(std::move(composite));
  by_pre_.emplace_back();
  return it->second;
}

InteractionId Memory::Reinforce(InteractionId pre, InteractionId post) {
  const InteractionId id = Record(pre, post);
  if (++interactions_[id].weight == 1) {
    by_pre_[pre].push_back(id);
    ++learned_count_;
  }
  return id;
}

void Memory::AddAlternate(InteractionId intended, InteractionId enacted) {
  if (intended == enacted) return;
  std::vector<InteractionId>& alternates = interactions_[intended].alternates;
  if (std::find(alternates.begin(), alternates.end(), enacted) ==
      alternates.end()) {
    alternates.push_back(enacted);
  }
}

void Memory::AppendSteps(InteractionId id,
                         std::vector<InteractionId>* steps) const {
  const Interaction& interaction = at(id);
  if (interaction.primitive()) {
    steps->push_back(id);
    return;
  }
  // A well-formed composite: made of interactions learned before it, as
  // long as they are together.
  UMWELT_DCHECK(interaction.pre < id && interaction.post < id &&
                interaction.length ==
                    at(interaction.pre).length + at(interaction.post).length);
  AppendSteps(interaction.pre, steps);
  AppendSteps(interaction.post, steps);
}

std::string Memory::Label(InteractionId id) const {
  const Interaction& interaction = interactions_[id];
  if (!interaction.primitive()) {
    return absl::StrCat("<", Label(interaction.pre), " ",
                        Label(interaction.post), ">");
  }
  if (interaction.experiment == world::Experiment::kStep) {
    return interaction.success ? "step_ok" : "step_fail";
  }
  return absl::StrCat(world::ExperimentName(interaction.experiment),
                      interaction.success ? "" : "_fail");
}

}  // namespace umwelt::el
