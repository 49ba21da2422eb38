#include "agents/rl/agent.h"

#include <algorithm>
#include <chrono>
#include <cmath>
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

}  // namespace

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
    if (q_.has_value()) {
      q_->Learn(*last_place_, r.experiment, r.reward, here);
      stats_.q_states = q_->size();
    }
  }

  world::Experiment choice = world::Experiment::kStep;
  if (rng_.Bernoulli(options_.alpha)) {
    choice = static_cast<world::Experiment>(
        rng_.Uniform(static_cast<uint64_t>(world::kExperimentCount)));
    ++stats_.random_experiments;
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
    choice = planner_->Greedy(percept.cell, percept.heading)
                 .value_or(world::Experiment::kStep);
  } else {
    choice = q_->Greedy(here);
  }

  last_place_ = here;
  last_experiment_ = choice;
  ++stats_.decisions;
  return choice;
}

}  // namespace umwelt::rl
