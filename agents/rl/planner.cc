#include "agents/rl/planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace umwelt::rl {
namespace {

using world::Cell;
using world::CellKind;
using world::Heading;

constexpr int kHeadings = 4;

bool WithinScope(Cell body, Cell c, double scope) {
  const int64_t dx = int64_t{c.x} - body.x;
  const int64_t dy = int64_t{c.y} - body.y;
  // The world's rule, dx² + dy² ≤ δ², evaluated the same way.
  return static_cast<double>(dx * dx + dy * dy) <= scope * scope;
}

std::string CellText(Cell c) { return absl::StrCat("(", c.x, ", ", c.y, ")"); }

// Headings after a left / right turn, indexed by heading, taken once from
// the world so that the planner's move model is the world's.
struct TurnTable {
  std::array<int, kHeadings> left;
  std::array<int, kHeadings> right;
};
const TurnTable& Turns() {
  static const TurnTable table = [] {
    TurnTable t;
    for (int h = 0; h < kHeadings; ++h) {
      t.left[h] = static_cast<int>(world::TurnLeft(static_cast<Heading>(h)));
      t.right[h] = static_cast<int>(world::TurnRight(static_cast<Heading>(h)));
    }
    return t;
  }();
  return table;
}

}  // namespace

absl::Status ValidatePlannerOptions(const PlannerOptions& o) {
  if (!(o.gamma >= 0 && o.gamma < 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("gamma must be in [0, 1), got ", o.gamma));
  }
  if (!(o.epsilon > 0) || !std::isfinite(o.epsilon)) {
    return absl::InvalidArgumentError(
        absl::StrCat("epsilon must be a finite number > 0, got ", o.epsilon));
  }
  if (o.max_sweeps < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_sweeps must be ≥ 1, got ", o.max_sweeps));
  }
  const std::pair<const char*, double> rewards[] = {
      {"rewards.food", o.rewards.food},
      {"rewards.free", o.rewards.free},
      {"rewards.obstacle", o.rewards.obstacle},
      {"rewards.turn", o.rewards.turn}};
  for (const auto& [name, value] : rewards) {
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " must be finite, got ", value));
    }
  }
  if (o.frontier_value.has_value() && !std::isfinite(*o.frontier_value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("frontier_value must be finite, got ", *o.frontier_value));
  }
  return absl::OkStatus();
}

absl::Status ValidatePercept(const world::Percept& p) {
  if (!(p.scope > 0) || !std::isfinite(p.scope)) {
    return absl::InvalidArgumentError(
        absl::StrCat("percept scope must be finite and > 0, got ", p.scope));
  }
  bool own_listed = false;
  for (size_t k = 0; k < p.cells.size(); ++k) {
    const world::PerceivedCell& pc = p.cells[k];
    if (static_cast<uint8_t>(pc.kind) > static_cast<uint8_t>(CellKind::kBody)) {
      return absl::InvalidArgumentError(
          absl::StrCat("percept cell ", CellText(pc.cell), " has unknown kind ",
                       static_cast<int>(pc.kind)));
    }
    if (k > 0) {
      const Cell prev = p.cells[k - 1].cell;
      if (pc.cell.y < prev.y || (pc.cell.y == prev.y && pc.cell.x <= prev.x)) {
        return absl::InvalidArgumentError(
            absl::StrCat("percept cells are not in strict row-major order: ",
                         CellText(pc.cell), " follows ", CellText(prev)));
      }
    }
    if (!WithinScope(p.cell, pc.cell, p.scope)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "percept lists ", CellText(pc.cell), ", beyond its scope ", p.scope,
          " of the body at ", CellText(p.cell)));
    }
    if (pc.cell == p.cell) {
      own_listed = true;
      if (pc.kind == CellKind::kWall) {
        return absl::InvalidArgumentError(
            absl::StrCat("percept shows the body's own cell ", CellText(p.cell),
                         " as a wall"));
      }
    }
  }
  if (!own_listed) {
    return absl::InvalidArgumentError(absl::StrCat(
        "percept does not list the body's own cell ", CellText(p.cell)));
  }
  return absl::OkStatus();
}

absl::StatusOr<Planner> Planner::Create(const PlannerOptions& options) {
  if (absl::Status s = ValidatePlannerOptions(options); !s.ok()) return s;
  return Planner(options);
}

Planner::Planner(const PlannerOptions& options) : options_(options) {
  const double g = options_.gamma;
  frontier_value_ =
      options_.frontier_value.value_or(options_.rewards.free / (1 - g));
  lower_bound_ = options_.rewards.turn / (1 - g);
}

double Planner::tie_tolerance() const {
  const world::RewardTable& r = options_.rewards;
  const double g = options_.gamma;
  const double scale =
      std::max({std::abs(r.food), std::abs(r.free), std::abs(r.obstacle),
                std::abs(r.turn), std::abs(frontier_value_) * (1 - g)}) /
      (1 - g);
  return 2 * options_.epsilon / (1 - g) + 1e-12 * (1 + scale);
}

Planner::Box Planner::BuildBox(const world::Percept& p) const {
  // The fixed region applies while the body stands in it.
  const bool fixed = region_.has_value() &&
                     WithinScope(region_->center, p.cell, region_->radius);
  const auto outside = [&](Cell c) {
    return fixed && !WithinScope(region_->center, c, region_->radius);
  };
  int32_t min_x = p.cell.x, max_x = p.cell.x;
  int32_t min_y = p.cell.y, max_y = p.cell.y;
  for (const world::PerceivedCell& pc : p.cells) {
    min_x = std::min(min_x, pc.cell.x);
    max_x = std::max(max_x, pc.cell.x);
    min_y = std::min(min_y, pc.cell.y);
    max_y = std::max(max_y, pc.cell.y);
  }
  Box box;
  box.origin = Cell{min_x - 1, min_y - 1};
  box.width = max_x - min_x + 3;
  box.height = max_y - min_y + 3;
  box.kind.resize(static_cast<size_t>(box.width) * box.height);
  // Unlisted cells: a world lists every grid cell within the scope, so an
  // unlisted cell within it is outside the grid, which is wall; beyond the
  // scope the body knows nothing.
  for (int32_t y = 0; y < box.height; ++y) {
    for (int32_t x = 0; x < box.width; ++x) {
      const Cell c{box.origin.x + x, box.origin.y + y};
      box.kind[static_cast<size_t>(y) * box.width + x] =
          WithinScope(p.cell, c, p.scope) || outside(c) ? Kind::kBlocked
                                                        : Kind::kFrontier;
    }
  }
  for (const world::PerceivedCell& pc : p.cells) {
    Kind k = Kind::kBlocked;
    if (pc.cell == p.cell) {
      // The body's own cell is where it stands: free unless it shows food
      // (which the body eats by leaving and coming back).
      k = pc.kind == CellKind::kFood ? Kind::kFood : Kind::kFree;
    } else if (outside(pc.cell)) {
      k = Kind::kBlocked;
    } else if (pc.kind == CellKind::kFree) {
      k = Kind::kFree;
    } else if (pc.kind == CellKind::kFood) {
      k = Kind::kFood;
    }
    const int64_t b = int64_t{pc.cell.y - box.origin.y} * box.width +
                      (pc.cell.x - box.origin.x);
    box.kind[static_cast<size_t>(b)] = k;
  }
  return box;
}

int64_t Planner::BoxIndex(Cell c) const {
  return int64_t{c.y - origin_.y} * width_ + (c.x - origin_.x);
}

int64_t Planner::StateIndex(Cell cell, Heading heading) const {
  if (kind_.empty()) return -1;
  if (cell.x < origin_.x || cell.y < origin_.y ||
      cell.x >= origin_.x + width_ || cell.y >= origin_.y + height_) {
    return -1;
  }
  const int32_t i = cell_of_box_[static_cast<size_t>(BoxIndex(cell))];
  if (i < 0) return -1;
  return int64_t{i} * kHeadings + static_cast<int>(heading);
}

void Planner::SetStep(int32_t i, int h) {
  const int64_t b = box_of_cell_[static_cast<size_t>(i)];
  const Cell here{origin_.x + static_cast<int32_t>(b % width_),
                  origin_.y + static_cast<int32_t>(b / width_)};
  const Cell ahead = world::Ahead(here, static_cast<Heading>(h));
  // Standable cells are listed cells, and the box has a margin of one around
  // them, so `ahead` is always inside the box.
  const int64_t ab = BoxIndex(ahead);
  const size_t s = static_cast<size_t>(i) * kHeadings + h;
  const world::RewardTable& r = options_.rewards;
  switch (kind_[static_cast<size_t>(ab)]) {
    case Kind::kFree:
    case Kind::kFood: {
      const int32_t j = cell_of_box_[static_cast<size_t>(ab)];
      step_to_[s] = j * kHeadings + h;
      step_reward_[s] =
          kind_[static_cast<size_t>(ab)] == Kind::kFood ? r.food : r.free;
      break;
    }
    case Kind::kBlocked:
      step_to_[s] = static_cast<int32_t>(s);
      step_reward_[s] = r.obstacle;
      break;
    case Kind::kFrontier:
      step_to_[s] = -1;
      step_reward_[s] = r.free + options_.gamma * frontier_value_;
      break;
  }
}

void Planner::Rebuild(Box box) {
  // Keep the old model for the warm start.
  const Cell old_origin = origin_;
  const int32_t old_width = width_;
  const int32_t old_height = height_;
  std::vector<int32_t> old_cell_of_box = std::move(cell_of_box_);
  std::vector<double> old_value = std::move(value_);

  origin_ = box.origin;
  width_ = box.width;
  height_ = box.height;
  kind_ = std::move(box.kind);
  cell_of_box_.assign(kind_.size(), -1);
  box_of_cell_.clear();
  for (size_t b = 0; b < kind_.size(); ++b) {
    if (kind_[b] == Kind::kFree || kind_[b] == Kind::kFood) {
      cell_of_box_[b] = static_cast<int32_t>(box_of_cell_.size());
      box_of_cell_.push_back(static_cast<int32_t>(b));
    }
  }
  const size_t n = box_of_cell_.size();
  step_to_.assign(n * kHeadings, -1);
  step_reward_.assign(n * kHeadings, 0);
  value_.assign(n * kHeadings, lower_bound_);
  dirty_.assign(n, 1);
  for (size_t i = 0; i < n; ++i) {
    const int64_t b = box_of_cell_[i];
    const int32_t ax =
        origin_.x + static_cast<int32_t>(b % width_) - old_origin.x;
    const int32_t ay =
        origin_.y + static_cast<int32_t>(b / width_) - old_origin.y;
    if (ax >= 0 && ay >= 0 && ax < old_width && ay < old_height) {
      const int32_t j =
          old_cell_of_box[static_cast<size_t>(int64_t{ay} * old_width + ax)];
      if (j >= 0) {
        std::copy_n(old_value.begin() + int64_t{j} * kHeadings, kHeadings,
                    value_.begin() + static_cast<int64_t>(i) * kHeadings);
      }
    }
    for (int h = 0; h < kHeadings; ++h) SetStep(static_cast<int32_t>(i), h);
  }
}

void Planner::RefreshRewardsInto(int64_t b) {
  // The transitions into box cell b are the steps of its four neighbours
  // facing it.
  const Cell c{origin_.x + static_cast<int32_t>(b % width_),
               origin_.y + static_cast<int32_t>(b / width_)};
  for (int h = 0; h < kHeadings; ++h) {
    const Cell from = world::Ahead(c, static_cast<Heading>(h));
    if (from.x < origin_.x || from.y < origin_.y ||
        from.x >= origin_.x + width_ || from.y >= origin_.y + height_) {
      continue;
    }
    const int32_t i = cell_of_box_[static_cast<size_t>(BoxIndex(from))];
    if (i < 0) continue;
    // Facing c from `from` is the opposite of h.
    SetStep(i, (h + 2) % kHeadings);
    dirty_[static_cast<size_t>(i)] = 1;
  }
}

std::array<double, world::kExperimentCount> Planner::Q(int64_t s) const {
  const TurnTable& turns = Turns();
  const int64_t base = s - s % kHeadings;
  const int h = static_cast<int>(s % kHeadings);
  const double g = options_.gamma;
  const size_t us = static_cast<size_t>(s);
  const int32_t to = step_to_[us];
  const double step =
      step_reward_[us] + (to >= 0 ? g * value_[static_cast<size_t>(to)] : 0.0);
  const double turn = options_.rewards.turn;
  return {step, turn + g * value_[static_cast<size_t>(base + turns.left[h])],
          turn + g * value_[static_cast<size_t>(base + turns.right[h])]};
}

void Planner::Iterate(PlanReport& report) {
  const int64_t n = static_cast<int64_t>(box_of_cell_.size());
  const double eps = options_.epsilon;
  report.converged = false;
  for (int32_t sweep = 0; sweep < options_.max_sweeps; ++sweep) {
    const bool forward = sweep % 2 == 0;
    double max_delta = 0;
    int64_t processed = 0;
    for (int64_t k = 0; k < n; ++k) {
      const int64_t i = forward ? k : n - 1 - k;
      if (!dirty_[static_cast<size_t>(i)]) continue;
      dirty_[static_cast<size_t>(i)] = 0;
      ++processed;
      bool changed = false;
      for (int h = 0; h < kHeadings; ++h) {
        const int64_t s = i * kHeadings + h;
        const std::array<double, world::kExperimentCount> q = Q(s);
        const double v = std::max({q[0], q[1], q[2]});
        double& old = value_[static_cast<size_t>(s)];
        if (v != old) {
          max_delta = std::max(max_delta, std::abs(v - old));
          old = v;
          changed = true;
        }
      }
      if (!changed) continue;
      // Who depends on cell i: its own headings (turns) and the neighbours
      // that can step into it.
      dirty_[static_cast<size_t>(i)] = 1;
      const int64_t b = box_of_cell_[static_cast<size_t>(i)];
      for (const int64_t nb : {b - 1, b + 1, b - width_, b + width_}) {
        const int32_t j = cell_of_box_[static_cast<size_t>(nb)];
        if (j >= 0) dirty_[static_cast<size_t>(j)] = 1;
      }
    }
    if (processed == 0) {
      report.converged = true;
      break;
    }
    ++report.sweeps;
    report.backups += processed * kHeadings;
    if (max_delta < eps) {
      report.converged = true;
      break;
    }
  }
}

absl::StatusOr<PlanReport> Planner::Update(const world::Percept& percept) {
  if (absl::Status s = ValidatePercept(percept); !s.ok()) return s;
  Box box = BuildBox(percept);
  PlanReport report;
  const bool same_geometry = !kind_.empty() && box.origin == origin_ &&
                             box.width == width_ && box.height == height_;
  if (same_geometry && box.kind == kind_) {
    report.states = static_cast<int64_t>(value_.size());
    // Nothing it sees has changed: the values stand, or an unfinished plan
    // goes on.
    if (!converged_) {
      Iterate(report);
      converged_ = report.converged;
    }
    return report;
  }
  report.replanned = true;
  bool only_food_changed = same_geometry;
  if (same_geometry) {
    for (size_t b = 0; b < kind_.size() && only_food_changed; ++b) {
      const bool was_standable =
          kind_[b] == Kind::kFree || kind_[b] == Kind::kFood;
      const bool is_standable =
          box.kind[b] == Kind::kFree || box.kind[b] == Kind::kFood;
      if (was_standable != is_standable ||
          (!is_standable && kind_[b] != box.kind[b])) {
        only_food_changed = false;
      }
    }
  }
  if (only_food_changed) {
    for (size_t b = 0; b < kind_.size(); ++b) {
      if (kind_[b] != box.kind[b]) {
        kind_[b] = box.kind[b];
        RefreshRewardsInto(static_cast<int64_t>(b));
      }
    }
  } else {
    report.rebuilt = true;
    Rebuild(std::move(box));
  }
  report.states = static_cast<int64_t>(value_.size());
  Iterate(report);
  converged_ = report.converged;
  return report;
}

std::optional<double> Planner::Value(Cell cell, Heading heading) const {
  const int64_t s = StateIndex(cell, heading);
  if (s < 0) return std::nullopt;
  return value_[static_cast<size_t>(s)];
}

std::optional<std::array<double, world::kExperimentCount>>
Planner::ActionValues(Cell cell, Heading heading) const {
  const int64_t s = StateIndex(cell, heading);
  if (s < 0) return std::nullopt;
  return Q(s);
}

std::optional<world::Experiment> Planner::Greedy(Cell cell,
                                                 Heading heading) const {
  const std::optional<std::array<double, world::kExperimentCount>> q =
      ActionValues(cell, heading);
  if (!q.has_value()) return std::nullopt;
  const double best = std::max({(*q)[0], (*q)[1], (*q)[2]});
  const double tol = tie_tolerance();
  for (int a = 0; a < world::kExperimentCount; ++a) {
    if ((*q)[a] >= best - tol) return static_cast<world::Experiment>(a);
  }
  return world::Experiment::kStep;  // not reached: best is one of them
}

}  // namespace umwelt::rl
