// Tabular Q-learning over (cell, heading) within the scope: the RL agent's
// alternative to the planner (Options::algo = Algo::kQ), the paper's "Q-
// Learning mechanism [...] updating the reward states based on any
// dynamically added food unit", restricted to S_δ.
//
// The state is where the body is and which way it faces. After each real
// transition (s, a, r, s'):
//   Q(s, a) ← Q(s, a) + λ [ r + γ max_a' Q(s', a') − Q(s, a) ]
// with learning rate λ. Then LearnWithin(percept) makes the same update
// once for every state and action whose outcome the percept shows: each
// perceived standable cell, each heading, each experiment whose effect
// stays within the scope (a turn; a step into a perceived cell, with the
// reward that cell's kind gives, or a bump). So food appearing within δ
// raises the values around it at once, and a wider scope learns more per
// tick; nothing beyond the scope is updated. Unvisited entries are 0. The
// greedy choice breaks ties in the order step, turn_left, turn_right (the
// Agent applies its Options::ties to Get() instead).
//
// Not thread-safe: one QLearner per owner.
#ifndef UMWELT_AGENTS_RL_Q_LEARNING_H_
#define UMWELT_AGENTS_RL_Q_LEARNING_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "world/maze.h"
#include "world/world.h"

namespace umwelt::rl {

// A state of the table: a cell and a heading.
struct Place {
  world::Cell cell;
  world::Heading heading = world::Heading::kEast;
  friend bool operator==(const Place&, const Place&) = default;
  template <typename H>
  friend H AbslHashValue(H h, const Place& s) {
    return H::combine(std::move(h), s.cell.x, s.cell.y,
                      static_cast<uint8_t>(s.heading));
  }
};

class QLearner {
 public:
  using Values = std::array<double, world::kExperimentCount>;

  // gamma in [0, 1), learning_rate in (0, 1]; the Agent validates them.
  QLearner(double gamma, double learning_rate)
      : gamma_(gamma), learning_rate_(learning_rate) {}

  // Q(s, ·), indexed by world::Experiment; zeros for an unvisited state.
  Values Get(const Place& s) const;

  // One Q-learning update for the transition (s, a, reward, next).
  void Learn(const Place& s, world::Experiment a, double reward,
             const Place& next);

  // One update of every state and experiment within `percept` whose
  // outcome it shows (see the file comment), with the rewards of `rewards`.
  // `percept` must be valid (ValidatePercept).
  void LearnWithin(const world::Percept& percept,
                   const world::RewardTable& rewards);

  // argmax_a Q(s, a), ties broken in the order step, turn_left, turn_right.
  world::Experiment Greedy(const Place& s) const;

  // Number of states with an entry (visited as the origin of a transition).
  size_t size() const { return table_.size(); }

 private:
  double gamma_;
  double learning_rate_;
  absl::flat_hash_map<Place, Values> table_;
};

}  // namespace umwelt::rl

#endif  // UMWELT_AGENTS_RL_Q_LEARNING_H_
