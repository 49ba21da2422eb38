#include "world/world.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "world/check.h"
#include "world/state_hash.h"

namespace umwelt::world {
namespace {

std::string CellText(Cell c) { return absl::StrCat("(", c.x, ", ", c.y, ")"); }

absl::Status ValidateConfig(const WorldConfig& config) {
  if (config.maze == nullptr) {
    return absl::InvalidArgumentError("config.maze is required");
  }
  if (config.tick_limit == 0) {
    return absl::InvalidArgumentError("config.tick_limit must be at least 1");
  }
  if (config.food.period == 0) {
    return absl::InvalidArgumentError("config.food.period must be at least 1");
  }
  const std::pair<const char*, double> rewards[] = {
      {"food", config.rewards.food},
      {"free", config.rewards.free},
      {"obstacle", config.rewards.obstacle},
      {"turn", config.rewards.turn},
  };
  for (const auto& [field, value] : rewards) {
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "config.rewards.", field, " must be finite, got ", value));
    }
  }
  return absl::OkStatus();
}

bool ValidHeading(Heading h) { return static_cast<uint8_t>(h) < 4; }

}  // namespace

void Score::Add(const Outcome& outcome) {
  if (outcome.idle) {
    ++idles;
    return;
  }
  reward += outcome.reward;
  if (outcome.experiment == Experiment::kStep)
    ++(outcome.success ? steps : bumps);
  if (outcome.ate_food) ++food;
}

const char* ExperimentName(Experiment e) {
  switch (e) {
    case Experiment::kStep:
      return "step";
    case Experiment::kTurnLeft:
      return "turn_left";
    case Experiment::kTurnRight:
      return "turn_right";
  }
  return "unknown";
}

World::World(WorldConfig config)
    : config_(std::move(config)),
      food_(static_cast<size_t>((config_.maze->cell_count() + 63) / 64), 0),
      occupant_(static_cast<size_t>(config_.maze->cell_count()), -1),
      rng_(config_.seed) {}

absl::StatusOr<std::unique_ptr<World>> World::Create(WorldConfig config) {
  if (absl::Status s = ValidateConfig(config); !s.ok()) return s;
  std::unique_ptr<World> world(new World(std::move(config)));
  const Maze& maze = world->maze();
  for (const Cell& c : maze.initial_food()) world->AddFood(maze.Index(c));
  // The bodies that are about to join stand on the start cells: the initial
  // food avoids them as later food avoids bodies.
  for (const StartCell& s : maze.starts())
    world->occupant_[maze.Index(s.cell)] = 0;
  world->PlaceFood(world->config_.food.initial);
  for (const StartCell& s : maze.starts())
    world->occupant_[maze.Index(s.cell)] = -1;
  return world;
}

absl::StatusOr<std::unique_ptr<World>> World::Restore(
    WorldConfig config, const Snapshot& snapshot) {
  if (absl::Status s = ValidateConfig(config); !s.ok()) return s;
  if (snapshot.tick >= config.tick_limit) {
    return absl::InvalidArgumentError(
        absl::StrCat("snapshot.tick ", snapshot.tick,
                     " is not below the tick limit ", config.tick_limit));
  }
  if (snapshot.rng == Rng::State{}) {
    return absl::InvalidArgumentError(
        "snapshot.rng is all zero, which is not a xoshiro256** state");
  }
  std::unique_ptr<World> world(new World(std::move(config)));
  const Maze& maze = world->maze();
  const std::string grid = absl::StrCat(maze.width(), "x", maze.height());
  for (size_t i = 0; i < snapshot.bodies.size(); ++i) {
    const Body& body = snapshot.bodies[i];
    if (!ValidHeading(body.heading)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "snapshot.bodies[", i, "].heading ", static_cast<int>(body.heading),
          " is not a heading (0-3)"));
    }
    if (!body.active) continue;
    if (!maze.InGrid(body.cell)) {
      return absl::InvalidArgumentError(
          absl::StrCat("snapshot.bodies[", i, "] is outside the ", grid,
                       " grid at ", CellText(body.cell)));
    }
    if (maze.IsWall(body.cell)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "snapshot.bodies[", i, "] is on a wall at ", CellText(body.cell)));
    }
    int32_t& occupant = world->occupant_[maze.Index(body.cell)];
    if (occupant >= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("snapshot.bodies[", i, "] and snapshot.bodies[",
                       occupant, "] are both on ", CellText(body.cell)));
    }
    occupant = static_cast<int32_t>(i);
  }
  for (size_t i = 0; i < snapshot.food.size(); ++i) {
    const Cell c = snapshot.food[i];
    if (!maze.InGrid(c)) {
      return absl::InvalidArgumentError(absl::StrCat("snapshot.food[", i,
                                                     "] is outside the ", grid,
                                                     " grid at ", CellText(c)));
    }
    if (maze.IsWall(c)) {
      return absl::InvalidArgumentError(
          absl::StrCat("snapshot.food[", i, "] is on a wall at ", CellText(c)));
    }
    if (world->FoodAt(maze.Index(c))) {
      return absl::InvalidArgumentError(
          absl::StrCat("snapshot.food[", i, "] repeats ", CellText(c)));
    }
    world->AddFood(maze.Index(c));
  }
  world->tick_ = snapshot.tick;
  world->bodies_ = snapshot.bodies;
  world->rng_ = Rng::FromState(snapshot.rng);
  return world;
}

std::unique_ptr<World> World::Clone() const {
  return std::unique_ptr<World>(new World(*this));
}

absl::StatusOr<int> World::AddAgent() {
  if (ended()) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot add an agent: the world ended at tick ", tick_));
  }
  const Maze& m = maze();
  Body body;
  bool placed = false;
  for (const StartCell& start : m.starts()) {
    if (occupant_[m.Index(start.cell)] < 0) {
      body.cell = start.cell;
      body.heading = start.heading;
      placed = true;
      break;
    }
  }
  if (!placed) {
    for (const Cell& c : m.free_cells()) {
      const int64_t i = m.Index(c);
      if (occupant_[i] < 0 && !FoodAt(i)) {
        body.cell = c;
        body.heading = Heading::kEast;
        placed = true;
        break;
      }
    }
  }
  if (!placed) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "no cell is left for a new body: every start cell holds a body and "
        "every other free cell a body or food (",
        m.free_cells().size(), " free cells)"));
  }
  const int index = static_cast<int>(bodies_.size());
  occupant_[m.Index(body.cell)] = index;
  bodies_.push_back(body);
  return index;
}

bool World::BodiesStandApart() const {
  int64_t food = 0;
  for (uint64_t word : food_) food += std::popcount(word);
  if (food != food_count_) return false;
  for (size_t i = 0; i < bodies_.size(); ++i) {
    const Body& b = bodies_[i];
    if (!b.active) continue;
    if (maze().IsWall(b.cell) ||
        occupant_[maze().Index(b.cell)] != static_cast<int32_t>(i)) {
      return false;
    }
  }
  return true;
}

absl::Status World::RemoveAgent(int agent) {
  if (agent < 0 || static_cast<size_t>(agent) >= bodies_.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown agent index ", agent, " (", bodies_.size(), " added)"));
  }
  Body& body = bodies_[agent];
  if (!body.active) {
    return absl::InvalidArgumentError(
        absl::StrCat("agent ", agent, " was already removed"));
  }
  body.active = false;
  occupant_[maze().Index(body.cell)] = -1;
  return absl::OkStatus();
}

absl::StatusOr<TickReport> World::Step(
    absl::Span<const std::optional<Experiment>> intents, bool hash) {
  if (ended()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the world has ended: tick ", tick_,
                     " reached the tick limit ", config_.tick_limit));
  }
  if (intents.size() != bodies_.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Step needs one intent per agent ever added (",
                     bodies_.size(), "), got ", intents.size()));
  }
  if (absl::Status s = OrderActiveAgents(intents); !s.ok()) return s;

  TickReport report;
  report.tick = tick_;
  report.outcomes.resize(bodies_.size());
  ApplyIntentsInOrder(intents, &report);
  RecordPlaces(&report);

  const uint64_t next = tick_ + 1;
  PlaceScheduledFood(next, &report);
  tick_ = next;
  UMWELT_DCHECK(BodiesStandApart());
  if (hash) report.state_hash = StateHash();
  report.ended = tick_ == config_.tick_limit;
  return report;
}

absl::Status World::OrderActiveAgents(
    absl::Span<const std::optional<Experiment>> intents) {
  order_.clear();
  for (size_t i = 0; i < bodies_.size(); ++i) {
    if (!bodies_[i].active) continue;
    const std::optional<Experiment>& intent = intents[i];
    if (intent.has_value() &&
        static_cast<uint8_t>(*intent) >= kExperimentCount) {
      return absl::InvalidArgumentError(absl::StrCat("agent ", i, "'s intent ",
                                                     static_cast<int>(*intent),
                                                     " is not an experiment"));
    }
    order_.push_back(static_cast<int32_t>(i));
  }
  rng_.Shuffle(order_);
  return absl::OkStatus();
}

void World::ApplyIntentsInOrder(
    absl::Span<const std::optional<Experiment>> intents, TickReport* report) {
  for (uint32_t position = 0; position < order_.size(); ++position) {
    const int32_t agent = order_[position];
    Body& body = bodies_[agent];
    Outcome& outcome = report->outcomes[agent];
    outcome.order = position;
    const std::optional<Experiment>& intent = intents[agent];
    if (intent.has_value()) {
      outcome.idle = false;
      outcome.experiment = *intent;
      ApplyExperiment(agent, *intent, &outcome, report);
    }
    body.score.Add(outcome);
  }
}

void World::ApplyExperiment(int32_t agent, Experiment experiment,
                            Outcome* outcome, TickReport* report) {
  Body& body = bodies_[agent];
  switch (experiment) {
    case Experiment::kStep:
      StepAhead(agent, outcome, report);
      break;
    case Experiment::kTurnLeft:
      body.heading = TurnLeft(body.heading);
      outcome->success = true;
      outcome->reward = config_.rewards.turn;
      break;
    case Experiment::kTurnRight:
      body.heading = TurnRight(body.heading);
      outcome->success = true;
      outcome->reward = config_.rewards.turn;
      break;
  }
}

void World::StepAhead(int32_t agent, Outcome* outcome, TickReport* report) {
  const Maze& m = maze();
  Body& body = bodies_[agent];
  const Cell target = Ahead(body.cell, body.heading);
  if (m.IsWall(target) || occupant_[m.Index(target)] >= 0) {
    outcome->reward = config_.rewards.obstacle;
    return;
  }
  const int64_t to = m.Index(target);
  occupant_[m.Index(body.cell)] = -1;
  occupant_[to] = agent;
  body.cell = target;
  outcome->success = true;
  EatOnArrival(&body, outcome, report);
}

void World::EatOnArrival(Body* body, Outcome* outcome, TickReport* report) {
  const int64_t here = maze().Index(body->cell);
  if (FoodAt(here)) {
    RemoveFood(here);
    outcome->ate_food = true;
    outcome->reward = config_.rewards.food;
    report->food_eaten.push_back(body->cell);
  } else {
    outcome->reward = config_.rewards.free;
  }
}

void World::RecordPlaces(TickReport* report) const {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    report->outcomes[i].cell = bodies_[i].cell;
    report->outcomes[i].heading = bodies_[i].heading;
  }
}

void World::PlaceScheduledFood(uint64_t next, TickReport* report) {
  if (next % config_.food.period == 0 && next < config_.tick_limit) {
    report->food_added = PlaceFood(config_.food.batch);
  }
}

Percept World::Perceive(int agent, double scope) const {
  Percept percept;
  percept.scope = scope;
  if (agent < 0 || static_cast<size_t>(agent) >= bodies_.size()) {
    return percept;
  }
  const Body& body = bodies_[agent];
  percept.cell = body.cell;
  percept.heading = body.heading;
  if (!body.active || !(scope >= 0)) return percept;

  const Maze& m = maze();
  const double scope2 = scope * scope;
  // The farthest row or column offset worth looking at; a scope beyond the
  // grid is clipped to it.
  const int64_t side = std::max(m.width(), m.height());
  const int64_t reach =
      scope >= static_cast<double>(side) ? side : static_cast<int64_t>(scope);
  const int64_t y0 = std::max<int64_t>(0, body.cell.y - reach);
  const int64_t y1 = std::min<int64_t>(m.height() - 1, body.cell.y + reach);
  const int64_t x0 = std::max<int64_t>(0, body.cell.x - reach);
  const int64_t x1 = std::min<int64_t>(m.width() - 1, body.cell.x + reach);
  percept.cells.reserve(static_cast<size_t>((y1 - y0 + 1) * (x1 - x0 + 1)));
  for (int64_t y = y0; y <= y1; ++y) {
    const int64_t dy = y - body.cell.y;
    for (int64_t x = x0; x <= x1; ++x) {
      const int64_t dx = x - body.cell.x;
      if (static_cast<double>(dx * dx + dy * dy) > scope2) continue;
      const Cell c{static_cast<int32_t>(x), static_cast<int32_t>(y)};
      const int64_t i = m.Index(c);
      CellKind kind = CellKind::kFree;
      if (dx == 0 && dy == 0) {
        kind = CellKind::kFree;
      } else if (m.IsWall(c)) {
        kind = CellKind::kWall;
      } else if (occupant_[i] >= 0) {
        kind = CellKind::kBody;
      } else if (FoodAt(i)) {
        kind = CellKind::kFood;
      }
      percept.cells.push_back({c, kind});
    }
  }
  return percept;
}

uint64_t World::StateHash() const {
  StateHasher h(maze().Fingerprint(), tick_, bodies_.size());
  for (const Body& body : bodies_) h.AddBody(body);
  h.AddFood(food_, static_cast<uint64_t>(food_count_));
  return h.Finish(rng_.state());
}

Snapshot World::TakeSnapshot() const {
  Snapshot snapshot;
  snapshot.tick = tick_;
  snapshot.bodies = bodies_;
  snapshot.food = Food();
  snapshot.rng = rng_.state();
  return snapshot;
}

bool World::HasFood(Cell c) const {
  return maze().InGrid(c) && FoodAt(maze().Index(c));
}

std::vector<Cell> World::Food() const {
  std::vector<Cell> cells;
  cells.reserve(static_cast<size_t>(food_count_));
  for (size_t w = 0; w < food_.size(); ++w) {
    for (uint64_t bits = food_[w]; bits != 0; bits &= bits - 1) {
      cells.push_back(
          maze().CellAt(static_cast<int64_t>(w * 64 + std::countr_zero(bits))));
    }
  }
  return cells;
}

int World::BodyAt(Cell c) const {
  return maze().InGrid(c) ? occupant_[maze().Index(c)] : -1;
}

void World::AddFood(int64_t index) {
  if (FoodAt(index)) return;
  food_[static_cast<size_t>(index) >> 6] |= uint64_t{1} << (index & 63);
  ++food_count_;
  ++food_placed_;
}

void World::RemoveFood(int64_t index) {
  if (!FoodAt(index)) return;
  food_[static_cast<size_t>(index) >> 6] &= ~(uint64_t{1} << (index & 63));
  --food_count_;
}

std::vector<Cell> World::PlaceFood(uint32_t n) {
  const Maze& m = maze();
  std::vector<Cell> candidates;
  candidates.reserve(m.free_cells().size());
  for (const Cell& c : m.free_cells()) {
    const int64_t i = m.Index(c);
    if (!FoodAt(i) && occupant_[i] < 0) candidates.push_back(c);
  }
  const size_t count = candidates.size();
  const size_t placed = std::min<size_t>(n, count);
  for (size_t k = 0; k < placed; ++k) {
    const size_t j = k + static_cast<size_t>(rng_.Uniform(count - k));
    std::swap(candidates[k], candidates[j]);
    AddFood(m.Index(candidates[k]));
  }
  candidates.resize(placed);
  return candidates;
}

}  // namespace umwelt::world
