// The RL agent's planner: value iteration over what the body perceives.
//
// The paper (section 3.1) restricts the MDP of a scoped agent to
// S_δ = {s' : ‖s − s'‖ ≤ δ} and finds the optimal policy by iterating the
// value function (eq. 2). Planner does this for one umwelt::world::Percept:
//
//   States   (cell, heading) for every perceived cell the body could stand on
//            (free or food): the standable part of S_δ, times N, E, S, W.
//            Walls, other bodies and unperceived cells are not states.
//   Actions  step, turn_left, turn_right, with the known deterministic move
//            model of the world: a turn rotates in place; a step moves to the
//            cell ahead when it is perceived free or food, and bumps (stays)
//            when that cell is a wall, another body, or a cell within the
//            scope that the percept does not list (outside the grid, which is
//            wall).
//   Frontier A step to a cell beyond the scope leaves S_δ. It is modelled as
//            reaching an absorbing frontier: the reward of a free cell, then
//            `frontier_value` forever after (default r_free / (1 − γ), "the
//            unseen world is empty floor"). With the paper's rewards that is
//            exactly what turning in place is worth, so the unseen world
//            neither attracts nor repels, and no plan goes through a cell the
//            body does not perceive.
//   Rewards  the paper's RLfunc, read from a world::RewardTable: r_food for a
//            step into a food cell, r_free for a step into a free cell,
//            r_obstacle for a bump, r_turn for a turn.
//   Food     The reward map is stationary, as in the paper, where r(s_t)
//            depends only on the kind of cell: a perceived food cell pays
//            r_food every time it is entered. The world consumes food on
//            entry; modelling that exactly needs the set of remaining food in
//            the state (2^F times the states), so the planner does not, and
//            re-plans instead as soon as the percept shows the food gone. The
//            price: a food cell is valued as if it paid on every entry (a
//            lone unit about twice, r_food / (1 − γ^6) for the 6-tick
//            in-and-out loop), so between food at similar distances the
//            order can differ from an exact model's: at γ = 0.9 a pair of
//            adjacent units in a corridor outbids a lone unit up to 4 steps
//            nearer.
//
// Planning is Gauss–Seidel value iteration (sweeps alternately in row-major
// and reverse row-major order) of the Bellman optimality equation
//   V(s) = max_a [ R(s, a) + γ V(T(s, a)) ]
// from a warm start, until a sweep changes no value by `epsilon` or more
// (or after `max_sweeps` sweeps). A cell is recomputed in a sweep only if
// one of the values it depends on changed since it was last computed; that
// skips only recomputations whose result is known, so the values are those
// of full sweeps in the same order.
//
// Caching: Update() compares the model built from the new percept with the
// current one. Unchanged (the body moved under a scope that covers the whole
// maze, or turned): nothing is recomputed, unless the last plan stopped at
// max_sweeps, which then goes on. Only food changed: the transition
// tables are kept, the rewards of the few affected transitions are updated
// and iteration resumes from the current values. Otherwise (the body moved
// and the scope moved with it, or another body moved): the model is rebuilt
// and values of cells perceived before are reused as the warm start; new
// cells start from the lower bound r_turn / (1 − γ) (turning forever).
//
// Fixed region: FixRegion(center, radius) makes the state space the fixed
// disc of that radius around `center` (the paper's S_δ read around the
// start rather than around the body): perceived cells outside it are
// modelled as walls, unperceived ones inside it as frontier. While the body
// stands outside the disc (a random step took it there) the planner plans
// over its percept as if no region were fixed.
//
// Ties: actions whose values differ by less than tie_tolerance() are equal;
// Greedy() chooses the first in the fixed order step, turn_left, turn_right
// (the Agent applies its Options::ties to ActionValues() instead).
// The tolerance covers the convergence error (2ε / (1 − γ)) and rounding, so
// that neither decides between actions that are worth the same.
//
// Not thread-safe: one Planner per owner. It copies what it needs from the
// percept; the percept need not outlive the call.
#ifndef UMWELT_AGENTS_RL_PLANNER_H_
#define UMWELT_AGENTS_RL_PLANNER_H_

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "world/maze.h"
#include "world/world.h"

namespace umwelt::rl {

struct PlannerOptions {
  double gamma = 0.9;          // discount, in [0, 1)
  double epsilon = 1e-9;       // convergence: max |ΔV| of a sweep < epsilon
  int32_t max_sweeps = 10000;  // ≥ 1; planning stops there, converged or not
  world::RewardTable rewards;  // the reward map (the paper's RLfunc)
  // The value of having stepped beyond the scope; unset: r_free / (1 − γ).
  std::optional<double> frontier_value;
};

// INVALID_ARGUMENT naming the first bad field: gamma outside [0, 1),
// epsilon not > 0, max_sweeps < 1, a non-finite reward or frontier value.
absl::Status ValidatePlannerOptions(const PlannerOptions& options);

// Checks that `percept` is one a world could produce: scope > 0 and finite,
// cells strictly row-major (no duplicates), each within the scope
// (dx² + dy² ≤ δ²), and the body's own cell listed and not a wall (it may be
// listed as free, food or body). INVALID_ARGUMENT saying what is wrong.
absl::Status ValidatePercept(const world::Percept& percept);

// What one Update() did.
struct PlanReport {
  bool replanned = false;  // false: the model was unchanged, values reused
  bool rebuilt = false;    // the transition tables were rebuilt
  bool converged = true;   // the last sweep changed no value by ≥ epsilon
  int64_t sweeps = 0;      // value-iteration sweeps run
  int64_t backups = 0;     // Bellman backups (state value recomputations)
  int64_t states = 0;      // states in the model: 4 × standable cells
};

class Planner {
 public:
  // `options` must be valid (ValidatePlannerOptions); Create() checks.
  static absl::StatusOr<Planner> Create(const PlannerOptions& options);

  // Brings the values up to date with `percept` (see the file comment for
  // what is cached). INVALID_ARGUMENT for a percept ValidatePercept()
  // rejects; the previous model is then kept.
  absl::StatusOr<PlanReport> Update(const world::Percept& percept);

  // Restricts the model to the disc of `radius` cells around `center`
  // (see the file comment), from the next Update() on.
  void FixRegion(world::Cell center, double radius) {
    region_ = Region{center, radius};
  }

  // True once Update() has succeeded.
  bool has_model() const { return !kind_.empty(); }

  // V(cell, heading), or nullopt when (cell, heading) is not a state of the
  // current model (not perceived, a wall, a body, or no model yet).
  std::optional<double> Value(world::Cell cell, world::Heading heading) const;

  // R(s, a) + γ V(T(s, a)) for step, turn_left, turn_right (indexed by
  // world::Experiment), or nullopt when (cell, heading) is not a state.
  std::optional<std::array<double, world::kExperimentCount>> ActionValues(
      world::Cell cell, world::Heading heading) const;

  // The greedy experiment at (cell, heading), ties broken in the order
  // step, turn_left, turn_right; nullopt when it is not a state.
  std::optional<world::Experiment> Greedy(world::Cell cell,
                                          world::Heading heading) const;

  // Values closer than this are treated as equal by Greedy().
  double tie_tolerance() const;
  // The lower bound new states start from: r_turn / (1 − γ).
  double lower_bound() const { return lower_bound_; }
  const PlannerOptions& options() const { return options_; }

 private:
  // A cell of the model's box, as the planner understands it.
  enum class Kind : uint8_t { kFree, kFood, kBlocked, kFrontier };

  explicit Planner(const PlannerOptions& options);

  // The box of the listed cells grown by one, and each cell's Kind.
  struct Box {
    world::Cell origin;
    int32_t width = 0;
    int32_t height = 0;
    std::vector<Kind> kind;
  };
  Box BuildBox(const world::Percept& percept) const;

  // Rebuilds the tables for `box`, reusing values of cells in both.
  void Rebuild(Box box);
  // Sets the step rewards of the transitions into box cell `b`.
  void RefreshRewardsInto(int64_t b);
  // The step reward and continuation for state index `s` (cell i, heading h).
  void SetStep(int32_t i, int h);
  // Runs sweeps until convergence; the cells in dirty_ are processed first.
  void Iterate(PlanReport& report);

  int64_t BoxIndex(world::Cell c) const;
  // The state index of (cell, heading) in the current model, or -1.
  int64_t StateIndex(world::Cell cell, world::Heading heading) const;
  std::array<double, world::kExperimentCount> Q(int64_t s) const;

  PlannerOptions options_;
  struct Region {
    world::Cell center;
    double radius = 0;
  };
  std::optional<Region> region_;
  double frontier_value_ = 0;
  double lower_bound_ = 0;

  // The current model. Box cells are indexed row-major; standable cells
  // ("states' cells") are numbered 0 … n−1 in row-major order, and the
  // state of cell i and heading h is 4i + h.
  world::Cell origin_;
  int32_t width_ = 0;
  int32_t height_ = 0;
  std::vector<Kind> kind_;            // per box cell
  std::vector<int32_t> cell_of_box_;  // per box cell: standable index or -1
  std::vector<int32_t> box_of_cell_;  // per standable cell: box index
  // Per state: the state a step leads to (itself on a bump, -1 beyond the
  // scope) and the step's reward (for -1: reward plus γ·frontier value).
  std::vector<int32_t> step_to_;
  std::vector<double> step_reward_;
  std::vector<double> value_;   // per state
  std::vector<uint8_t> dirty_;  // per standable cell: needs recomputing
  bool converged_ = true;       // false: the last plan hit max_sweeps
};

}  // namespace umwelt::rl

#endif  // UMWELT_AGENTS_RL_PLANNER_H_
