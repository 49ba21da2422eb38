// What the EL agent knows: its primitive and composite interactions.
//
// An interaction is either primitive, an (experiment, result) pair with a
// valence from the agent's Valences, or composite, a sequence ⟨pre, post⟩ of
// two interactions (each primitive or composite) that the agent has enacted
// one after the other. A composite's valence is the sum of its parts', its
// length is the number of primitive steps it takes to enact, and its weight
// counts how often it was learned: 1 when learning creates it, +1 each time
// learning meets it again (Georgeon's reinforcement).
//
// A composite may also exist with weight 0: the interaction that was really
// enacted when an intention was interrupted (see RebuildEnacted in agent.h)
// is recorded so that it can be an alternate and a part of later composites,
// but it has not been learned (the paper's L_t never contains e_t itself). A
// weight-0 composite is never activated; learning it later gives it weight 1.
//
// Storage is an arena: interactions live in a vector, are named by their
// index (InteractionId), and are never removed, so ids stay valid for the
// life of the Memory. A hash index maps (pre, post) to the composite's id,
// and an index by pre lists the learned composites that each interaction
// activates, so that activation costs what it activates, not what is known.
//
// A Memory is a value (copyable, movable); not thread-safe: one owner.
#ifndef UMWELT_AGENTS_EL_MEMORY_H_
#define UMWELT_AGENTS_EL_MEMORY_H_

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/types/span.h"
#include "agents/el/valences.h"
#include "world/check.h"
#include "world/world.h"

namespace umwelt::el {

using InteractionId = uint32_t;
inline constexpr InteractionId kNoInteraction =
    std::numeric_limits<InteractionId>::max();

struct Interaction {
  // Composites only; kNoInteraction for primitives.
  InteractionId pre = kNoInteraction;
  InteractionId post = kNoInteraction;
  // Primitives: the experiment and its result. Composites: those of their
  // first primitive step.
  world::Experiment experiment = world::Experiment::kStep;
  bool success = true;
  double valence = 0.0;
  uint32_t length = 1;  // primitive steps
  uint32_t weight = 0;  // composites: times learned; primitives: 0
  // The interactions that were enacted instead when this one was intended
  // (distinct, in the order first met).
  std::vector<InteractionId> alternates;

  bool primitive() const { return pre == kNoInteraction; }
};

class Memory {
 public:
  // The six primitive interactions, ids 0..5 (see PrimitiveId), and no
  // composite.
  explicit Memory(const Valences& valences);

  // The id of the primitive (experiment, success): 2 * experiment + (success
  // ? 0 : 1), so step_ok = 0, step_fail = 1, turn_left = 2, …
  static constexpr InteractionId PrimitiveId(world::Experiment experiment,
                                             bool success) {
    return 2 * static_cast<InteractionId>(experiment) + (success ? 0 : 1);
  }
  static constexpr size_t kPrimitiveCount = 2 * world::kExperimentCount;

  // `id` must be < size().
  const Interaction& at(InteractionId id) const {
    UMWELT_DCHECK(id < interactions_.size());
    return interactions_[id];
  }
  // Interactions in the arena: primitives, learned and weight-0 composites.
  size_t size() const { return interactions_.size(); }
  // Learned composites (weight ≥ 1): the agent's memory size.
  size_t learned_count() const { return learned_count_; }

  // The composite ⟨pre, post⟩, if it is in the arena (any weight).
  std::optional<InteractionId> Find(InteractionId pre,
                                    InteractionId post) const;
  // The composite ⟨pre, post⟩, added with weight 0 if it is not in the arena.
  // `pre` and `post` must be valid ids.
  InteractionId Record(InteractionId pre, InteractionId post);
  // Learns ⟨pre, post⟩: adds it if needed and increments its weight (so a new
  // composite has weight 1). Returns its id.
  InteractionId Reinforce(InteractionId pre, InteractionId post);
  // Notes that `enacted` happened when `intended` was intended; no-op when
  // they are equal or `enacted` is already an alternate.
  void AddAlternate(InteractionId intended, InteractionId enacted);

  // The learned composites whose pre is `pre`, in the order they were first
  // learned.
  absl::Span<const InteractionId> LearnedWithPre(InteractionId pre) const {
    return by_pre_[pre];
  }

  // Appends the primitive steps of `id` in enaction order.
  void AppendSteps(InteractionId id, std::vector<InteractionId>* steps) const;

  // "step_ok", "step_fail", "turn_left", "turn_left_fail", "turn_right",
  // "turn_right_fail"; composites "<pre post>", e.g. "<step_ok <turn_left
  // step_ok>>".
  std::string Label(InteractionId id) const;

 private:
  std::vector<Interaction> interactions_;
  // by_pre_[i]: the learned composites whose pre is i; one entry per arena
  // slot.
  std::vector<std::vector<InteractionId>> by_pre_;
  absl::flat_hash_map<std::pair<InteractionId, InteractionId>, InteractionId>
      composites_;
  size_t learned_count_ = 0;
};

}  // namespace umwelt::el

#endif  // UMWELT_AGENTS_EL_MEMORY_H_
