#include "agents/rl/agent.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace umwelt::rl {
namespace {

PlannerOptions ToPlannerOptions(const Options& o) {
  PlannerOptions p;
  p.gamma = o.gamma;
  p.epsilon = o.epsilon;
  p.max_sweeps = o.max_sweeps;
  p.rewards = o.rewards;
  p.frontier_value = o.frontier_value;
  return p;
}

bool Within(world::Cell center, world::Cell c, double radius) {
  const int64_t dx = int64_t{c.x} - center.x;
  const int64_t dy = int64_t{c.y} - center.y;
  return static_cast<double>(dx * dx + dy * dy) <= radius * radius;
}

}  // namespace

const char* TieOrderName(TieOrder ties) {
  switch (ties) {
    case TieOrder::kStepFirst:
      return "step-first";
    case TieOrder::kTurnsFirst:
      return "turns-first";
    case TieOrder::kRandom:
      return "random";
  }
  return "?";
}

const char* ScopeModeName(ScopeMode mode) {
  return mode == ScopeMode::kMoving ? "moving" : "fixed-disc";
}

absl::StatusOr<TieOrder> ParseTieOrder(std::string_view name) {
  for (TieOrder t :
       {TieOrder::kStepFirst, TieOrder::kTurnsFirst, TieOrder::kRandom}) {
    if (name == TieOrderName(t)) return t;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown tie order '", std::string(name),
                   "' (expected step-first, turns-first or random)"));
}

absl::StatusOr<ScopeMode> ParseScopeMode(std::string_view name) {
  for (ScopeMode m : {ScopeMode::kMoving, ScopeMode::kFixedDisc}) {
    if (name == ScopeModeName(m)) return m;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown scope mode '", std::string(name),
                   "' (expected moving or fixed-disc)"));
}

absl::Status ValidateOptions(const Options& o) {
  if (!(o.scope > 0 && o.scope <= 1e6)) {
    return absl::InvalidArgumentError(
        absl::StrCat("scope must be in (0, 1e6], got ", o.scope));
  }
  if (!(o.alpha >= 0 && o.alpha <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("alpha must be in [0, 1], got ", o.alpha));
  }
  if (!(o.learning_rate > 0 && o.learning_rate <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("learning_rate must be in (0, 1], got ", o.learning_rate));
  }
  if (o.algo != Algo::kPlanner && o.algo != Algo::kQ) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown algo ", static_cast<int>(o.algo)));
  }
  if (o.ties != TieOrder::kStepFirst && o.ties != TieOrder::kTurnsFirst &&
      o.ties != TieOrder::kRandom) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown tie order ", static_cast<int>(o.ties)));
  }
  if (o.scope_mode != ScopeMode::kMoving &&
      o.scope_mode != ScopeMode::kFixedDisc) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown scope mode ", static_cast<int>(o.scope_mode)));
  }
  // gamma, epsilon, max_sweeps, rewards, frontier_value.
  return ValidatePlannerOptions(ToPlannerOptions(o));
}

absl::StatusOr<std::unique_ptr<Agent>> Agent::Create(const Options& options) {
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  std::optional<Planner> planner;
  if (options.algo == Algo::kPlanner) {
    absl::StatusOr<Planner> p = Planner::Create(ToPlannerOptions(options));
    if (!p.ok()) return p.status();
    planner.emplace(*std::move(p));
  }
  return std::unique_ptr<Agent>(new Agent(options, std::move(planner)));
}

Agent::Agent(const Options& options, std::optional<Planner> planner)
    : options_(options), rng_(options.seed), planner_(std::move(planner)) {
  if (options_.algo == Algo::kQ) {
    q_.emplace(options_.gamma, options_.learning_rate);
  }
}

absl::StatusOr<world::Experiment> Agent::Act(
    const std::optional<Result>& previous, const world::Percept& percept) {
  // Check everything before changing anything.
  if (absl::Status s = ValidatePercept(percept); !s.ok()) return s;
  if (percept.scope != options_.scope) {
    return absl::InvalidArgumentError(
        absl::StrCat("percept scope ", percept.scope,
                     " is not the agent's scope ", options_.scope));
  }
  if (previous.has_value()) {
    if (!last_experiment_.has_value()) {
      return absl::FailedPreconditionError(
          "a result was given, but the agent has not chosen an experiment "
          "yet");
    }
    if (previous->experiment != *last_experiment_) {
      return absl::FailedPreconditionError(absl::StrCat(
          "the result is for ", world::ExperimentName(previous->experiment),
          ", but the agent chose ", world::ExperimentName(*last_experiment_)));
    }
  }
  if (!std::isfinite(previous.has_value() ? previous->reward : 0.0)) {
    return absl::InvalidArgumentError("the result's reward is not finite");
  }

  if (!start_.has_value()) {
    start_ = percept.cell;
    if (planner_.has_value() && options_.scope_mode == ScopeMode::kFixedDisc) {
      planner_->FixRegion(*start_, options_.scope);
    }
  }
  const Place here{percept.cell, percept.heading};
  if (previous.has_value()) {
    const Result& r = *previous;
    ++stats_.results;
    stats_.total_reward += r.reward;
    if (r.experiment == world::Experiment::kStep) {
      if (r.success) {
        ++stats_.steps;
        if (r.reward == options_.rewards.food) ++stats_.food_eaten;
      } else {
        ++stats_.bumps;
      }
    }
    if (q_.has_value()) q_->Learn(*last_place_, r.experiment, r.reward, here);
  }
  if (q_.has_value()) {
    q_->LearnWithin(InScope(percept), options_.rewards);
    stats_.q_states = q_->size();
  }

  world::Experiment choice = world::Experiment::kStep;
  Choice how;
  if (rng_.Bernoulli(options_.alpha)) {
    choice = static_cast<world::Experiment>(
        rng_.Uniform(static_cast<uint64_t>(world::kExperimentCount)));
    ++stats_.random_experiments;
    how.exploring = true;
  } else if (planner_.has_value()) {
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<PlanReport> report = planner_->Update(percept);
    stats_.planning_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::steady_clock::now() - start)
                              .count();
    // The percept was validated above, so Update cannot fail on it.
    if (!report.ok()) return report.status();
    if (report->replanned) {
      ++stats_.plans;
      if (report->rebuilt) ++stats_.rebuilds;
      if (!report->converged) ++stats_.unconverged_plans;
    } else {
      ++stats_.plans_reused;
    }
    stats_.sweeps += static_cast<uint64_t>(report->sweeps);
    stats_.backups += static_cast<uint64_t>(report->backups);
    stats_.states = report->states;
    stats_.max_states = std::max(stats_.max_states, report->states);
    // The body's own cell is always a state (ValidatePercept).
    const auto values = planner_->ActionValues(percept.cell, percept.heading);
    if (values.has_value()) {
      choice = BreakTies(*values, planner_->tie_tolerance());
      how.value = (*values)[static_cast<size_t>(choice)];
    }
  } else {
    // Q entries are equal only when learning made them so: exact ties.
    const auto q = q_->Get(here);
    choice = BreakTies(q, 0.0);
    how.value = q[static_cast<size_t>(choice)];
  }
  how.experiment = choice;
  last_choice_ = how;

  last_place_ = here;
  last_experiment_ = choice;
  ++stats_.decisions;
  return choice;
}

const world::Percept& Agent::InScope(const world::Percept& percept) {
  if (options_.scope_mode != ScopeMode::kFixedDisc ||
      !Within(*start_, percept.cell, options_.scope)) {
    return percept;
  }
  in_scope_.scope = percept.scope;
  in_scope_.cell = percept.cell;
  in_scope_.heading = percept.heading;
  in_scope_.cells.clear();
  for (const world::PerceivedCell& c : percept.cells) {
    if (Within(*start_, c.cell, options_.scope)) in_scope_.cells.push_back(c);
  }
  return in_scope_;
}

world::Experiment Agent::BreakTies(
    const std::array<double, world::kExperimentCount>& q, double tolerance) {
  const double best = std::max({q[0], q[1], q[2]});
  std::array<world::Experiment, world::kExperimentCount> tied;
  size_t n = 0;
  for (int a = 0; a < world::kExperimentCount; ++a) {
    if (q[static_cast<size_t>(a)] >= best - tolerance) {
      tied[n++] = static_cast<world::Experiment>(a);
    }
  }
  if (n == 1) return tied[0];
  switch (options_.ties) {
    case TieOrder::kStepFirst:
      return tied[0];
    case TieOrder::kTurnsFirst:
      // The turns come after the step in experiment order.
      return tied[0] == world::Experiment::kStep ? tied[1] : tied[0];
    case TieOrder::kRandom:
      return tied[static_cast<size_t>(rng_.Uniform(n))];
  }
  return tied[0];
}

}  // namespace umwelt::rl
