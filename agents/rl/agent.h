// The RL agent of the paper (section 3.1): a scoped body that perceives the
// cells within distance δ, receives the reward of RLfunc (section 4), and
// chooses experiments by value iteration over what it perceives, or by
// model-free Q-learning. No gRPC and no I/O: the umwelt-rl client and
// in-process drivers feed it percepts and results.
//
// The decision cycle. Each tick the caller passes the result of the
// agent's previous experiment (whether it succeeded, and its reward) and the
// percept of the state that followed; the agent returns its next
// experiment:
//
//   auto agent = umwelt::rl::Agent::Create({.scope = 4, .seed = 7});
//   if (!agent.ok()) return agent.status();
//   std::optional<umwelt::rl::Result> last;  // none before the first tick
//   while (!done) {
//     absl::StatusOr<Experiment> e = (*agent)->Act(last, Perceive());
//     if (!e.ok()) return e.status();
//     Outcome o = Enact(*e);
//     last = umwelt::rl::Result{*e, o.success, o.reward};
//   }
//
// Choosing. With probability α (the paper's exploration parameter) the
// experiment is uniformly random among step, turn_left, turn_right;
// otherwise it is the policy's:
//   Algo::kPlanner (default): the greedy action of value iteration over
//     (cell, heading) within the percept, with the known move model and the
//     reward map of what the body sees (see planner.h for the model, the
//     treatment of the scope's edge and of food, caching and ties). When
//     the experiment is random, planning is skipped for that tick.
//   Algo::kQ: tabular Q-learning over (cell, heading), learning from the
//     world's rewards and from what the percept shows within the scope,
//     ε-greedy with ε = α (see q_learning.h).
// Ties between equally good experiments are broken by Options::ties, and
// Options::scope_mode says whether S_δ moves with the body or stays the
// disc around where it started (docs/paper.md argues the defaults).
// All randomness comes from one umwelt::world::Rng seeded with
// Options::seed: one Bernoulli(α) draw every tick, one Uniform(3) draw
// when it comes out true, and with TieOrder::kRandom one Uniform(k) draw
// when k > 1 experiments tie. The same options and the same inputs give
// the same experiments.
//
// Ownership and threads: an Agent is owned by its caller (unique_ptr) and is
// not thread-safe; one thread drives it at a time. It keeps nothing that the
// caller passes in.
#ifndef UMWELT_AGENTS_RL_AGENT_H_
#define UMWELT_AGENTS_RL_AGENT_H_

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "absl/status/statusor.h"
#include "agents/rl/planner.h"
#include "agents/rl/q_learning.h"
#include "world/maze.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::rl {

enum class Algo : uint8_t {
  kPlanner = 0,  // value iteration over the percept (the paper's eq. 2)
  kQ = 1,        // model-free tabular Q-learning
};

// Which of several equally valued experiments the policy takes. With the
// paper's rewards a step and a turn are worth exactly the same where
// nothing rewarding is in view, so this decides what the agent does there.
enum class TieOrder : uint8_t {
  kStepFirst = 0,   // step, turn_left, turn_right
  kTurnsFirst = 1,  // turn_left, turn_right, step
  kRandom = 2,      // uniformly among the tied, from the agent's Rng
};

// Where S_δ = {s' : ‖s − s'‖ ≤ δ} is centred.
enum class ScopeMode : uint8_t {
  // On the body, wherever it is: the paper's "state s being the location
  // of the agent", and what the body perceives.
  kMoving = 0,
  // On the cell the body started from, for the whole trial (the paper's
  // "an increment in δ corresponds to an increment in space coverage"):
  // the agent plans, and learns, only within that disc.
  kFixedDisc = 1,
};

// "step-first", "turns-first", "random"; "moving", "fixed-disc".
const char* TieOrderName(TieOrder ties);
const char* ScopeModeName(ScopeMode mode);
// INVALID_ARGUMENT naming the accepted values.
absl::StatusOr<TieOrder> ParseTieOrder(std::string_view name);
absl::StatusOr<ScopeMode> ParseScopeMode(std::string_view name);

struct Options {
  // δ, the scope the body joins with. Every percept must carry this scope
  // (the server enforces the one fixed at join); the percept's cells, not
  // this number, are what limits the plan. Finite, > 0, ≤ 1e6. Below 1 the
  // body sees only its own cell and cannot foresee a bump.
  double scope = 2;
  double gamma = 0.9;  // discount, in [0, 1)
  double alpha = 0;    // probability of a random experiment, in [0, 1]
  uint64_t seed = 0;
  Algo algo = Algo::kPlanner;
  TieOrder ties = TieOrder::kStepFirst;
  ScopeMode scope_mode = ScopeMode::kMoving;
  // The reward map the planner plans with; it should be the session's
  // table. A successful step whose reward equals `rewards.food` counts as
  // food eaten in the statistics.
  world::RewardTable rewards;

  // Planner: convergence threshold, sweep limit and the value of stepping
  // beyond the scope (unset: rewards.free / (1 − γ)); see planner.h.
  double epsilon = 1e-9;
  int32_t max_sweeps = 10000;
  std::optional<double> frontier_value;

  // Q-learning: the learning rate λ, in (0, 1].
  double learning_rate = 0.1;
};

// INVALID_ARGUMENT naming the first bad field.
absl::Status ValidateOptions(const Options& options);

// The result of the agent's previous experiment, as the world reported it.
struct Result {
  world::Experiment experiment = world::Experiment::kStep;  // as tried
  bool success = false;
  double reward = 0;
};

// Running totals since Create().
struct Statistics {
  // Behaviour, from the results passed to Act().
  uint64_t decisions = 0;           // experiments returned
  uint64_t results = 0;             // results received
  uint64_t food_eaten = 0;          // successful steps rewarded rewards.food
  uint64_t bumps = 0;               // failed steps
  uint64_t steps = 0;               // successful steps
  double total_reward = 0;          // sum of the rewards received
  uint64_t random_experiments = 0;  // chosen with probability α

  // Planner.
  uint64_t plans = 0;              // value iterations run (the model changed)
  uint64_t plans_reused = 0;       // ticks planned whose model was unchanged
  uint64_t rebuilds = 0;           // plans that rebuilt the transition tables
  uint64_t unconverged_plans = 0;  // plans stopped by max_sweeps
  uint64_t sweeps = 0;             // value-iteration sweeps, all plans
  uint64_t backups = 0;            // Bellman backups, all plans
  int64_t states = 0;              // states in the latest model
  int64_t max_states = 0;          // most states in any model
  int64_t planning_ns = 0;         // steady-clock time in the planner

  // Q-learning.
  uint64_t q_states = 0;  // entries in the Q table
};

class Agent {
 public:
  // INVALID_ARGUMENT for options ValidateOptions() rejects.
  static absl::StatusOr<std::unique_ptr<Agent>> Create(const Options& options);

  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  // One decision. `previous` is the result of the experiment this agent
  // returned last; nullopt on the first call and whenever that experiment
  // was not enacted (the body idled), in which case nothing is learned from
  // that tick. `percept` is what the body perceives now.
  //
  // Errors, after which the agent is as it was before the call:
  //   INVALID_ARGUMENT     the percept is malformed (see ValidatePercept),
  //                        its scope is not Options::scope, or the
  //                        result's reward is not finite;
  //   FAILED_PRECONDITION  `previous` is given but no experiment was
  //                        returned before, or it names another experiment
  //                        than the one returned.
  absl::StatusOr<world::Experiment> Act(const std::optional<Result>& previous,
                                        const world::Percept& percept);

  // How the last experiment Act returned was chosen, for people and tools
  // (an annotation, a trace): at random with probability α (exploring),
  // or by the policy, with the value it gave that experiment (the
  // planner's action value, or the Q entry). Reading it changes nothing;
  // nullopt before the first Act.
  struct Choice {
    world::Experiment experiment = world::Experiment::kStep;
    bool exploring = false;
    // None while exploring, and when the planner had no value for the
    // body's place.
    std::optional<double> value;
  };
  const std::optional<Choice>& last_choice() const { return last_choice_; }

  const Statistics& statistics() const { return stats_; }
  const Options& options() const { return options_; }
  // The planner (Algo::kPlanner) or Q table (Algo::kQ); nullptr for the
  // other. For inspection: values, ties, table size.
  const Planner* planner() const {
    return planner_.has_value() ? &*planner_ : nullptr;
  }
  const QLearner* q_learner() const { return q_.has_value() ? &*q_ : nullptr; }

 private:
  Agent(const Options& options, std::optional<Planner> planner);

  Options options_;
  world::Rng rng_;
  std::optional<Planner> planner_;
  std::optional<QLearner> q_;
  // The percept the policy uses: `percept`, or under kFixedDisc its cells
  // within the start's disc while the body is in it.
  const world::Percept& InScope(const world::Percept& percept);
  world::Experiment BreakTies(
      const std::array<double, world::kExperimentCount>& q, double tolerance);

  std::optional<world::Cell> start_;  // the first percept's cell
  world::Percept in_scope_;           // InScope's scratch
  std::optional<Place> last_place_;   // where the last experiment was chosen
  std::optional<world::Experiment> last_experiment_;
  std::optional<Choice> last_choice_;
  Statistics stats_;
};

}  // namespace umwelt::rl

#endif  // UMWELT_AGENTS_RL_AGENT_H_
