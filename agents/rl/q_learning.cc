#include "agents/rl/q_learning.h"

#include <algorithm>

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

world::Experiment QLearner::Greedy(const Place& s) const {
  const Values q = Get(s);
  int best = 0;
  for (int a = 1; a < world::kExperimentCount; ++a) {
    if (q[static_cast<size_t>(a)] > q[static_cast<size_t>(best)]) best = a;
  }
  return static_cast<world::Experiment>(best);
}

}  // namespace umwelt::rl
