#include "agents/rl/q_learning.h"

#include <algorithm>
#include <cstdint>

#include "absl/container/flat_hash_map.h"

namespace umwelt::rl {

QLearner::Values QLearner::Get(const Place& s) const {
  const auto it = table_.find(s);
  return it == table_.end() ? Values{} : it->second;
}

void QLearner::Learn(const Place& s, world::Experiment a, double reward,
                     const Place& next) {
  const Values after = Get(next);
  const double target =
      reward + gamma_ * std::max({after[0], after[1], after[2]});
  // Looked up after Get(next): inserting may move the entries.
  double& q = table_[s][static_cast<size_t>(a)];
  q += learning_rate_ * (target - q);
}

void QLearner::LearnWithin(const world::Percept& percept,
                           const world::RewardTable& rewards) {
  // The kinds of the perceived cells; the body's own is standable.
  const auto key = [](world::Cell c) {
    return (uint64_t{static_cast<uint32_t>(c.x)} << 32) |
           static_cast<uint32_t>(c.y);
  };
  absl::flat_hash_map<uint64_t, world::CellKind> kind;
  kind.reserve(percept.cells.size());
  for (const world::PerceivedCell& c : percept.cells) {
    kind[key(c.cell)] =
        c.cell == percept.cell ? world::CellKind::kFree : c.kind;
  }
  const auto standable = [](world::CellKind k) {
    return k == world::CellKind::kFree || k == world::CellKind::kFood;
  };
  const double scope2 = percept.scope * percept.scope;
  const auto within = [&](world::Cell c) {
    const double dx = static_cast<double>(int64_t{c.x} - percept.cell.x);
    const double dy = static_cast<double>(int64_t{c.y} - percept.cell.y);
    return dx * dx + dy * dy <= scope2;
  };
  for (const world::PerceivedCell& c : percept.cells) {
    if (!standable(kind[key(c.cell)])) continue;
    for (int h = 0; h < 4; ++h) {
      const auto heading = static_cast<world::Heading>(h);
      const Place s{c.cell, heading};
      Learn(s, world::Experiment::kTurnLeft, rewards.turn,
            {c.cell, world::TurnLeft(heading)});
      Learn(s, world::Experiment::kTurnRight, rewards.turn,
            {c.cell, world::TurnRight(heading)});
      const world::Cell ahead = world::Ahead(c.cell, heading);
      const auto it = kind.find(key(ahead));
      if (it != kind.end() && standable(it->second)) {
        Learn(
            s, world::Experiment::kStep,
            it->second == world::CellKind::kFood ? rewards.food : rewards.free,
            {ahead, heading});
      } else if (it != kind.end() || within(ahead)) {
        // A wall or a body, or a cell within the scope the percept does not
        // list: outside the grid, which is wall.
        Learn(s, world::Experiment::kStep, rewards.obstacle, s);
      }
    }
  }
}

world::Experiment QLearner::Greedy(const Place& s) const {
  const Values q = Get(s);
  int best = 0;
  for (int a = 1; a < world::kExperimentCount; ++a) {
    if (q[static_cast<size_t>(a)] > q[static_cast<size_t>(best)]) best = a;
  }
  return static_cast<world::Experiment>(best);
}

}  // namespace umwelt::rl
