// Tests of the RL agent's learning logic (agents/rl): the value-iteration
// planner on hand-built percepts, exploration, re-planning, Q-learning, the
// cost of planning, and the agent against the real world core.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "agents/rl/agent.h"
#include "agents/rl/planner.h"
#include "agents/rl/q_learning.h"
#include "gtest/gtest.h"
#include "world/maze.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::rl {
namespace {

using world::Cell;
using world::CellKind;
using world::Experiment;
using world::Heading;
using world::Percept;

// A small world of its own, independent of the world core: a grid drawn in
// text ('#' wall, '.' free, 'f' food, 'B' another body, and one of ^ > v <
// for the body and its heading), the world's move model, and percepts built
// by the world's rule (every grid cell with dx² + dy² ≤ δ², row-major, the
// body's own cell free). Outside the grid is wall.
class MiniWorld {
 public:
  explicit MiniWorld(std::vector<std::string> rows) : rows_(std::move(rows)) {
    for (int32_t y = 0; y < height(); ++y) {
      for (int32_t x = 0; x < width(); ++x) {
        char& ch = rows_[y][x];
        const std::string headings = "^>v<";
        if (const size_t h = headings.find(ch); h != std::string::npos) {
          cell = Cell{x, y};
          heading = static_cast<Heading>(h);
          ch = '.';
        }
      }
    }
  }

  int32_t width() const { return static_cast<int32_t>(rows_[0].size()); }
  int32_t height() const { return static_cast<int32_t>(rows_.size()); }
  char At(Cell c) const {
    if (c.x < 0 || c.y < 0 || c.x >= width() || c.y >= height()) return '#';
    return rows_[c.y][c.x];
  }
  void Set(Cell c, char ch) { rows_[c.y][c.x] = ch; }

  Percept Perceive(double scope) const {
    Percept p;
    p.scope = scope;
    p.cell = cell;
    p.heading = heading;
    for (int32_t y = 0; y < height(); ++y) {
      for (int32_t x = 0; x < width(); ++x) {
        const int64_t dx = x - cell.x, dy = y - cell.y;
        if (static_cast<double>(dx * dx + dy * dy) > scope * scope) continue;
        const Cell c{x, y};
        CellKind kind = CellKind::kFree;
        if (c == cell) {
          kind = CellKind::kFree;
        } else if (At(c) == '#') {
          kind = CellKind::kWall;
        } else if (At(c) == 'f') {
          kind = CellKind::kFood;
        } else if (At(c) == 'B') {
          kind = CellKind::kBody;
        }
        p.cells.push_back({c, kind});
      }
    }
    return p;
  }

  Result Enact(Experiment e) {
    const world::RewardTable r;
    if (e == Experiment::kTurnLeft) {
      heading = world::TurnLeft(heading);
      return {e, true, r.turn};
    }
    if (e == Experiment::kTurnRight) {
      heading = world::TurnRight(heading);
      return {e, true, r.turn};
    }
    const Cell ahead = world::Ahead(cell, heading);
    if (At(ahead) == '#' || At(ahead) == 'B') return {e, false, r.obstacle};
    cell = ahead;
    if (At(ahead) == 'f') {
      Set(ahead, '.');
      ++food_eaten;
      return {e, true, r.food};
    }
    return {e, true, r.free};
  }

  Cell cell;
  Heading heading = Heading::kEast;
  int food_eaten = 0;

 private:
  std::vector<std::string> rows_;
};

// The fewest ticks from the body's (cell, heading) to entering a food cell,
// by breadth-first search over (cell, heading) with the move model; -1 if
// no food can be reached.
int TicksToFood(const MiniWorld& w) {
  auto key = [&](Cell c, Heading h) {
    return (c.y * w.width() + c.x) * 4 + static_cast<int>(h);
  };
  std::vector<int> dist(static_cast<size_t>(w.width() * w.height() * 4), -1);
  std::deque<std::pair<Cell, Heading>> queue;
  dist[key(w.cell, w.heading)] = 0;
  queue.push_back({w.cell, w.heading});
  while (!queue.empty()) {
    const auto [c, h] = queue.front();
    queue.pop_front();
    const int d = dist[key(c, h)];
    const Cell ahead = world::Ahead(c, h);
    if (w.At(ahead) == 'f') return d + 1;
    std::vector<std::pair<Cell, Heading>> next = {{c, world::TurnLeft(h)},
                                                  {c, world::TurnRight(h)}};
    if (w.At(ahead) == '.') next.push_back({ahead, h});
    for (const auto& [nc, nh] : next) {
      if (dist[key(nc, nh)] < 0) {
        dist[key(nc, nh)] = d + 1;
        queue.push_back({nc, nh});
      }
    }
  }
  return -1;
}

std::unique_ptr<Agent> MakeAgent(const Options& options) {
  absl::StatusOr<std::unique_ptr<Agent>> agent = Agent::Create(options);
  EXPECT_TRUE(agent.ok()) << agent.status();
  return agent.ok() ? *std::move(agent) : nullptr;
}

// Runs `agent` in `w` for at most `ticks` ticks or until it has eaten
// `food` units; returns the experiments chosen.
std::vector<Experiment> Drive(Agent& agent, MiniWorld& w, int ticks,
                              int food = 1 << 30) {
  std::vector<Experiment> chosen;
  std::optional<Result> last;
  for (int t = 0; t < ticks && w.food_eaten < food; ++t) {
    absl::StatusOr<Experiment> e =
        agent.Act(last, w.Perceive(agent.options().scope));
    EXPECT_TRUE(e.ok()) << e.status();
    if (!e.ok()) break;
    chosen.push_back(*e);
    last = w.Enact(*e);
  }
  return chosen;
}

// --- Planner --------------------------------------------------------------

TEST(RlPlannerTest, FindsTheShortestPathToFood) {
  // Two routes to the food; the southern one is shorter in ticks.
  const std::vector<std::string> maze = {
      "#########",  //
      "#>......#",  //
      "#.####..#",  //
      "#.#f....#",  //
      "#.#######",  //
      "#.......#",  //
      "#########",
  };
  MiniWorld w(maze);
  const int optimal = TicksToFood(w);
  ASSERT_GT(optimal, 0);
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 16});
  ASSERT_NE(agent, nullptr);
  const std::vector<Experiment> chosen = Drive(*agent, w, 100, 1);
  EXPECT_EQ(w.food_eaten, 1);
  EXPECT_EQ(static_cast<int>(chosen.size()), optimal);
  EXPECT_EQ(agent->statistics().bumps, 0u);
}

TEST(RlPlannerTest, ShortestPathFromEveryStart) {
  // The same check from every standable cell and heading of a maze with
  // pockets and a dead end, so that a wrong move model or a wrong sweep
  // shows somewhere.
  const std::vector<std::string> maze = {
      "##########",  //
      "#....#...#",  //
      "#.##.#.#.#",  //
      "#.#..#.#f#",  //
      "#.#.##.#.#",  //
      "#........#",  //
      "##########",
  };
  int checked = 0;
  for (int32_t y = 0; y < static_cast<int32_t>(maze.size()); ++y) {
    for (int32_t x = 0; x < static_cast<int32_t>(maze[0].size()); ++x) {
      if (maze[y][x] != '.') continue;
      for (int h = 0; h < 4; ++h) {
        std::vector<std::string> rows = maze;
        rows[y][x] = "^>v<"[h];
        MiniWorld w(rows);
        const int optimal = TicksToFood(w);
        std::unique_ptr<Agent> agent = MakeAgent({.scope = 32});
        ASSERT_NE(agent, nullptr);
        const std::vector<Experiment> chosen = Drive(*agent, w, 200, 1);
        ASSERT_EQ(w.food_eaten, 1) << "from (" << x << ", " << y << ") " << h;
        EXPECT_EQ(static_cast<int>(chosen.size()), optimal)
            << "from (" << x << ", " << y << ") heading " << h;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(RlPlannerTest, TurnsTowardFoodBehindIt) {
  // Food right behind the body in a corridor: two turns and a step. Left
  // and right are worth the same; the tie goes to turn_left.
  MiniWorld w({
      "#######",  //
      "#f>...#",  //
      "#######",
  });
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 8});
  ASSERT_NE(agent, nullptr);
  const std::vector<Experiment> chosen = Drive(*agent, w, 20, 1);
  EXPECT_EQ(chosen, (std::vector<Experiment>{Experiment::kTurnLeft,
                                             Experiment::kTurnLeft,
                                             Experiment::kStep}));

  MiniWorld fresh({
      "#######",  //
      "#f>...#",  //
      "#######",
  });
  absl::StatusOr<Planner> planner = Planner::Create({});
  ASSERT_TRUE(planner.ok());
  ASSERT_TRUE(planner->Update(fresh.Perceive(8)).ok());
  const auto q = planner->ActionValues(fresh.cell, fresh.heading);
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR((*q)[1], (*q)[2], planner->tie_tolerance());
  EXPECT_LT((*q)[0], (*q)[1]);
}

TEST(RlPlannerTest, FoodJustOutsideThePerceptIsNotPlannedFor) {
  // Food three cells behind the body. With δ = 3 the body turns round for
  // it; with δ = 2 it does not see it, every action is worth what turning
  // forever is, and it steps on (the first of equal actions).
  const std::vector<std::string> maze = {
      ".........",  //
      ".f..>....",  //
      ".........",
  };
  for (const double scope : {2.0, 3.0}) {
    MiniWorld w(maze);
    absl::StatusOr<Planner> planner = Planner::Create({});
    ASSERT_TRUE(planner.ok());
    const Percept p = w.Perceive(scope);
    ASSERT_TRUE(planner->Update(p).ok());
    const bool sees_food =
        std::any_of(p.cells.begin(), p.cells.end(),
                    [](const auto& c) { return c.kind == CellKind::kFood; });
    ASSERT_EQ(sees_food, scope == 3.0);
    const double v = *planner->Value(w.cell, w.heading);
    if (scope == 2.0) {
      EXPECT_NEAR(v, planner->lower_bound(), planner->tie_tolerance());
      EXPECT_EQ(*planner->Greedy(w.cell, w.heading), Experiment::kStep);
    } else {
      EXPECT_GT(v, planner->lower_bound() + 1);
      EXPECT_NE(*planner->Greedy(w.cell, w.heading), Experiment::kStep);
    }
  }
}

// A step beyond the scope reaches the frontier: r_free, then the frontier
// value forever after. With the paper's rewards the default value equals
// the lower bound, so the value is checked against a frontier value of its
// own as well: treating the frontier as a wall (a bump) or as unknown
// (the lower bound) would fail here.
TEST(RlPlannerTest, AStepBeyondTheScopeIsWorthTheFrontierValue) {
  const std::vector<std::string> maze = {
      ".........",  //
      "....>....",  //
      ".........",
  };
  for (const std::optional<double> frontier :
       {std::optional<double>(), std::optional<double>(10.0),
        std::optional<double>(-50.0)}) {
    MiniWorld w(maze);
    PlannerOptions o;
    o.frontier_value = frontier;
    absl::StatusOr<Planner> planner = Planner::Create(o);
    ASSERT_TRUE(planner.ok());
    ASSERT_TRUE(planner->Update(w.Perceive(2)).ok());
    const double g = o.gamma;
    const world::RewardTable& r = o.rewards;
    const double value = frontier.value_or(r.free / (1 - g));
    // (6, 1) is at the scope's edge; east of it, (7, 1), is in the grid
    // but beyond δ = 2: the frontier.
    const auto q = planner->ActionValues(Cell{6, 1}, Heading::kEast);
    ASSERT_TRUE(q.has_value());
    EXPECT_NEAR((*q)[0], r.free + g * value, planner->tie_tolerance())
        << "frontier value " << value;
    // Not a bump into a wall there.
    const double stay = *planner->Value(Cell{6, 1}, Heading::kEast);
    EXPECT_GT(std::abs((*q)[0] - (r.obstacle + g * stay)),
              planner->tie_tolerance());
    if (frontier == 10.0) {
      // A frontier worth more than the floor draws the body to it.
      EXPECT_GT(*planner->Value(w.cell, w.heading), planner->lower_bound() + 1);
      EXPECT_EQ(*planner->Greedy(Cell{6, 1}, Heading::kEast),
                Experiment::kStep);
    }
    if (frontier == -50.0) {
      // One worth less repels it: at the edge it turns away.
      EXPECT_NE(*planner->Greedy(Cell{6, 1}, Heading::kEast),
                Experiment::kStep);
    }
  }
}

TEST(RlPlannerTest, NeverPlansThroughUnperceivedCells) {
  // The food (2, 0) is within δ = 2 of the body (2, 2), behind a wall; the
  // way round it passes (4, 1), (4, 0), (3, 0), all beyond δ = 2. With
  // δ = 2 no plan may reach the food; with δ = 3 the detour is seen.
  const std::vector<std::string> maze = {
      "..f..",  //
      ".###.",  //
      "..>..",
  };
  MiniWorld w(maze);
  {
    absl::StatusOr<Planner> planner = Planner::Create({});
    ASSERT_TRUE(planner.ok());
    const Percept p = w.Perceive(2);
    ASSERT_TRUE(std::any_of(p.cells.begin(), p.cells.end(), [](const auto& c) {
      return c.kind == CellKind::kFood;
    }));
    ASSERT_TRUE(planner->Update(p).ok());
    EXPECT_FALSE(planner->Value(Cell{4, 1}, Heading::kNorth).has_value());
    // No state anywhere is worth more than turning forever.
    for (const auto& pc : p.cells) {
      for (int h = 0; h < 4; ++h) {
        const std::optional<double> v =
            planner->Value(pc.cell, static_cast<Heading>(h));
        if (v.has_value()) {
          EXPECT_LE(*v, planner->lower_bound() + planner->tie_tolerance())
              << pc.cell.x << "," << pc.cell.y << " heading " << h;
        }
      }
    }
  }
  {
    absl::StatusOr<Planner> planner = Planner::Create({});
    ASSERT_TRUE(planner.ok());
    ASSERT_TRUE(planner->Update(w.Perceive(3)).ok());
    EXPECT_GT(*planner->Value(w.cell, w.heading), planner->lower_bound() + 0.5);
    // The detour starts east.
    EXPECT_EQ(*planner->Greedy(w.cell, w.heading), Experiment::kStep);
  }
}

TEST(RlPlannerTest, StepsOffTheGridAndIntoBodiesAreBumps) {
  // The body faces the grid's edge (not listed, within the scope: wall)
  // with food behind another body: neither is a way forward.
  MiniWorld w({
      "...",  //
      "fB<",  //
      "...",
  });
  absl::StatusOr<Planner> planner = Planner::Create({});
  ASSERT_TRUE(planner.ok());
  ASSERT_TRUE(planner->Update(w.Perceive(2)).ok());
  // Facing west into the body: the step is a bump.
  const auto west = planner->ActionValues(w.cell, Heading::kWest);
  const double v_west = *planner->Value(w.cell, Heading::kWest);
  EXPECT_NEAR((*west)[0], -9 + 0.9 * v_west, 1e-9);
  // Facing east, off the grid: a bump too.
  const auto east = planner->ActionValues(w.cell, Heading::kEast);
  const double v_east = *planner->Value(w.cell, Heading::kEast);
  EXPECT_NEAR((*east)[0], -9 + 0.9 * v_east, 1e-9);
  EXPECT_FALSE(planner->Value(Cell{1, 1}, Heading::kWest).has_value());
}

TEST(RlPlannerTest, RejectsMalformedPercepts) {
  MiniWorld w({"...", ".>.", "..."});
  absl::StatusOr<Planner> planner = Planner::Create({});
  ASSERT_TRUE(planner.ok());
  Percept beyond = w.Perceive(1);
  beyond.cells.push_back({Cell{2, 2}, CellKind::kFree});  // distance √2 > 1
  EXPECT_EQ(planner->Update(beyond).status().code(),
            absl::StatusCode::kInvalidArgument);
  Percept unordered = w.Perceive(2);
  std::swap(unordered.cells[0], unordered.cells[1]);
  EXPECT_EQ(planner->Update(unordered).status().code(),
            absl::StatusCode::kInvalidArgument);
  Percept no_self = w.Perceive(2);
  no_self.cells.erase(no_self.cells.begin() + 4);
  EXPECT_EQ(planner->Update(no_self).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(planner->has_model());
  EXPECT_TRUE(planner->Update(w.Perceive(2)).ok());
  EXPECT_EQ(Planner::Create({.gamma = 1}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(RlPlannerTest, ReplansWhenFoodDisappearsAndOnlyThen) {
  MiniWorld w({
      "#######",  //
      "#>...f#",  //
      "#.....#",  //
      "#######",
  });
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 16});
  ASSERT_NE(agent, nullptr);
  const Percept with_food = w.Perceive(16);
  ASSERT_EQ(*agent->Act(std::nullopt, with_food), Experiment::kStep);
  EXPECT_EQ(agent->statistics().plans, 1u);
  const double before = *agent->planner()->Value(w.cell, w.heading);

  // Same view again (a turn, say, that changed nothing it sees but the
  // heading): no new plan.
  ASSERT_TRUE(agent->Act(Result{Experiment::kStep, false, -9}, with_food).ok());
  EXPECT_EQ(agent->statistics().plans, 1u);
  EXPECT_EQ(agent->statistics().plans_reused, 1u);

  // The food is gone (another body ate it): re-planned, only rewards change.
  w.Set(Cell{5, 1}, '.');
  ASSERT_TRUE(
      agent->Act(Result{Experiment::kStep, false, -9}, w.Perceive(16)).ok());
  EXPECT_EQ(agent->statistics().plans, 2u);
  EXPECT_EQ(agent->statistics().rebuilds, 1u);
  const double after = *agent->planner()->Value(w.cell, w.heading);
  EXPECT_LT(after, before - 1);
  EXPECT_NEAR(after, agent->planner()->lower_bound(),
              agent->planner()->tie_tolerance());

  // The body moves with the whole maze in view: what it sees is the same.
  w.cell = Cell{2, 1};
  ASSERT_TRUE(
      agent->Act(Result{Experiment::kStep, false, -9}, w.Perceive(16)).ok());
  EXPECT_EQ(agent->statistics().plans, 2u);
  EXPECT_EQ(agent->statistics().plans_reused, 2u);

  // New food appears: re-planned, and the warm start gives the values a
  // plan from scratch gives.
  w.Set(Cell{1, 2}, 'f');
  const Percept new_food = w.Perceive(16);
  ASSERT_TRUE(agent->Act(Result{Experiment::kStep, false, -9}, new_food).ok());
  EXPECT_EQ(agent->statistics().plans, 3u);
  EXPECT_EQ(agent->statistics().rebuilds, 1u);
  absl::StatusOr<Planner> cold = Planner::Create({});
  ASSERT_TRUE(cold.ok());
  ASSERT_TRUE(cold->Update(new_food).ok());
  for (int h = 0; h < 4; ++h) {
    EXPECT_NEAR(*agent->planner()->Value(w.cell, static_cast<Heading>(h)),
                *cold->Value(w.cell, static_cast<Heading>(h)), 1e-7);
  }
}

TEST(RlPlannerTest, AnUnfinishedPlanGoesOnAtTheNextUpdate) {
  MiniWorld w({
      "#########",  //
      "#>......#",  //
      "#.#####.#",  //
      "#......f#",  //
      "#########",
  });
  const Percept p = w.Perceive(16);
  absl::StatusOr<Planner> full = Planner::Create({});
  ASSERT_TRUE(full.ok());
  ASSERT_TRUE(full->Update(p).ok());
  absl::StatusOr<Planner> limited = Planner::Create({.max_sweeps = 2});
  ASSERT_TRUE(limited.ok());
  absl::StatusOr<PlanReport> report = limited->Update(p);
  ASSERT_TRUE(report.ok());
  EXPECT_FALSE(report->converged);
  EXPECT_EQ(report->sweeps, 2);
  int updates = 1;
  while (!report->converged && updates < 1000) {
    report = limited->Update(p);
    ASSERT_TRUE(report.ok());
    EXPECT_FALSE(report->replanned);  // the same model, carried on
    ++updates;
  }
  EXPECT_TRUE(report->converged);
  EXPECT_GT(updates, 2);
  EXPECT_NEAR(*limited->Value(w.cell, w.heading),
              *full->Value(w.cell, w.heading), 1e-7);
  // Once converged, an unchanged percept costs nothing.
  report = limited->Update(p);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->sweeps, 0);
}

TEST(RlPlannerTest, SmallScopeReplansAsItMoves) {
  MiniWorld w({
      "..........",  //
      "..........",  //
      ">.........",  //
      "..........",  //
      "..........",
  });
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 2});
  ASSERT_NE(agent, nullptr);
  const std::vector<Experiment> chosen = Drive(*agent, w, 5);
  // Nothing to eat, nothing in the way: it walks, and what it sees changes
  // at every step.
  EXPECT_EQ(chosen, std::vector<Experiment>(5, Experiment::kStep));
  EXPECT_EQ(agent->statistics().plans, 5u);
  EXPECT_EQ(agent->statistics().rebuilds, 5u);
  EXPECT_EQ(agent->statistics().states, 4 * 13);  // δ = 2: 13 cells
}

// --- Exploration ----------------------------------------------------------

TEST(RlAgentTest, AlphaOneIsUniformlyRandom) {
  std::unique_ptr<Agent> agent =
      MakeAgent({.scope = 2, .alpha = 1, .seed = 42});
  ASSERT_NE(agent, nullptr);
  MiniWorld w({"...", ".>.", "..."});
  const Percept p = w.Perceive(2);
  std::array<int, 3> counts{};
  std::optional<Result> last;
  const int n = 30000;
  for (int i = 0; i < n; ++i) {
    absl::StatusOr<Experiment> e = agent->Act(last, p);
    ASSERT_TRUE(e.ok());
    ++counts[static_cast<size_t>(*e)];
    last = Result{*e, true, 0.04};
  }
  double chi2 = 0;
  for (const int c : counts) {
    const double expected = n / 3.0;
    chi2 += (c - expected) * (c - expected) / expected;
  }
  // 2 degrees of freedom: P(χ² > 13.8) = 0.001.
  EXPECT_LT(chi2, 13.8) << counts[0] << " " << counts[1] << " " << counts[2];
  EXPECT_EQ(agent->statistics().random_experiments, static_cast<uint64_t>(n));
  // Planning is skipped for random experiments.
  EXPECT_EQ(agent->statistics().plans + agent->statistics().plans_reused, 0u);
}

TEST(RlAgentTest, AlphaHalfMixesPolicyAndChance) {
  std::unique_ptr<Agent> agent =
      MakeAgent({.scope = 2, .alpha = 0.5, .seed = 3});
  ASSERT_NE(agent, nullptr);
  MiniWorld w({"...", ".>.", "..."});
  const Percept p = w.Perceive(2);
  std::optional<Result> last;
  int steps = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    absl::StatusOr<Experiment> e = agent->Act(last, p);
    ASSERT_TRUE(e.ok());
    steps += *e == Experiment::kStep;
    last = Result{*e, true, 0.04};
  }
  // The policy steps here (all equal, step first): 1/2 + 1/2 · 1/3 = 2/3.
  EXPECT_NEAR(static_cast<double>(steps) / n, 2.0 / 3, 0.02);
  EXPECT_NEAR(static_cast<double>(agent->statistics().random_experiments) / n,
              0.5, 0.02);
}

TEST(RlAgentTest, AlphaZeroIsDeterministicWhateverTheSeed) {
  const std::vector<std::string> maze = {
      "##########",  //
      "#>...#..f#",  //
      "#.##.#.#.#",  //
      "#.#f.#.#.#",  //
      "#.#.##...#",  //
      "#...f....#",  //
      "##########",
  };
  std::vector<std::vector<Experiment>> runs;
  for (const uint64_t seed : {1u, 2u, 1u}) {
    MiniWorld w(maze);
    std::unique_ptr<Agent> agent = MakeAgent({.scope = 3, .seed = seed});
    ASSERT_NE(agent, nullptr);
    runs.push_back(Drive(*agent, w, 200));
    EXPECT_EQ(agent->statistics().random_experiments, 0u);
  }
  EXPECT_EQ(runs[0], runs[1]);
  EXPECT_EQ(runs[0], runs[2]);
}

TEST(RlAgentTest, SameSeedSameRandomChoices) {
  std::vector<std::vector<Experiment>> runs;
  for (const uint64_t seed : {9u, 9u, 10u}) {
    MiniWorld w({"#####", "#>..#", "#..f#", "#####"});
    std::unique_ptr<Agent> agent =
        MakeAgent({.scope = 2, .alpha = 0.5, .seed = seed});
    ASSERT_NE(agent, nullptr);
    runs.push_back(Drive(*agent, w, 100));
  }
  EXPECT_EQ(runs[0], runs[1]);
  EXPECT_NE(runs[0], runs[2]);
}

// --- The agent's contract ---------------------------------------------------

TEST(RlAgentTest, ValidatesOptionsAndInputs) {
  EXPECT_EQ(Agent::Create({.scope = 0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Agent::Create({.alpha = 1.5}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Agent::Create({.gamma = -0.1}).status().code(),
            absl::StatusCode::kInvalidArgument);
  Options nan_food;
  nan_food.rewards.food = std::nan("");
  EXPECT_EQ(Agent::Create(nan_food).status().code(),
            absl::StatusCode::kInvalidArgument);

  std::unique_ptr<Agent> agent = MakeAgent({.scope = 2});
  ASSERT_NE(agent, nullptr);
  MiniWorld w({"...", ".>.", "..."});
  // A result before any experiment.
  EXPECT_EQ(agent->Act(Result{}, w.Perceive(2)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  // A percept of another scope.
  EXPECT_EQ(agent->Act(std::nullopt, w.Perceive(3)).status().code(),
            absl::StatusCode::kInvalidArgument);
  absl::StatusOr<Experiment> e = agent->Act(std::nullopt, w.Perceive(2));
  ASSERT_TRUE(e.ok());
  ASSERT_EQ(*e, Experiment::kStep);
  // A result for an experiment it did not choose.
  EXPECT_EQ(
      agent->Act(Result{Experiment::kTurnRight, true, 0.04}, w.Perceive(2))
          .status()
          .code(),
      absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(agent->statistics().decisions, 1u);
  EXPECT_EQ(agent->statistics().results, 0u);
}

TEST(RlAgentTest, CountsFoodBumpsAndReward) {
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 2});
  ASSERT_NE(agent, nullptr);
  MiniWorld w({"...", ".>.", "..."});
  const Percept p = w.Perceive(2);
  ASSERT_TRUE(agent->Act(std::nullopt, p).ok());  // step
  ASSERT_TRUE(agent->Act(Result{Experiment::kStep, true, 5}, p).ok());
  ASSERT_TRUE(agent->Act(Result{Experiment::kStep, false, -9}, p).ok());
  ASSERT_TRUE(agent->Act(Result{Experiment::kStep, true, 0.04}, p).ok());
  const Statistics& s = agent->statistics();
  EXPECT_EQ(s.results, 3u);
  EXPECT_EQ(s.food_eaten, 1u);
  EXPECT_EQ(s.bumps, 1u);
  EXPECT_EQ(s.steps, 2u);
  EXPECT_DOUBLE_EQ(s.total_reward, 5 - 9 + 0.04);
}

// --- Q-learning -----------------------------------------------------------

// A corridor with food at its east end; the body starts near the west end
// facing west, away from the food. Each time it eats, it is put back at the
// start and the food comes back: an episodic task inside a continuing agent.
// Returns the length in ticks of each episode.
std::vector<int> RunCorridor(Agent& agent, int ticks) {
  const std::vector<std::string> start = {"..<....f"};
  MiniWorld w(start);
  std::vector<int> episodes;
  std::optional<Result> last;
  int episode_start = 0;
  for (int t = 0; t < ticks; ++t) {
    absl::StatusOr<Experiment> e = agent.Act(last, w.Perceive(1));
    EXPECT_TRUE(e.ok()) << e.status();
    if (!e.ok()) break;
    last = w.Enact(*e);
    if (w.food_eaten > 0) {
      episodes.push_back(t + 1 - episode_start);
      episode_start = t + 1;
      w = MiniWorld(start);
    }
  }
  return episodes;
}

double Mean(const std::vector<int>& v, size_t from, size_t to) {
  double sum = 0;
  for (size_t i = from; i < to; ++i) sum += v[i];
  return sum / static_cast<double>(to - from);
}

// Ticks the greedy policy of `q` takes from the corridor's start to the
// food, at most `limit`.
int GreedyTicks(const QLearner& q, int limit) {
  MiniWorld w({"..<....f"});
  int t = 0;
  while (w.food_eaten == 0 && t < limit) {
    w.Enact(q.Greedy(Place{w.cell, w.heading}));
    ++t;
  }
  return t;
}

TEST(RlQLearningTest, ImprovesInACorridor) {
  // The optimum is 7 ticks (two turns, five steps). At first the table
  // knows nothing: the body walks west, bumps, and comes back, or turns in
  // place (+0.04 a tick) until chance takes it east. Q-learning can get
  // stuck in such a loop, so the claim is about most of ten seeds.
  int optimal = 0;
  double first = 0, last = 0;
  int learned = 0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    std::unique_ptr<Agent> agent = MakeAgent({.scope = 1,
                                              .alpha = 0.1,
                                              .seed = seed,
                                              .algo = Algo::kQ,
                                              .learning_rate = 0.5});
    ASSERT_NE(agent, nullptr);
    const std::vector<int> episodes = RunCorridor(*agent, 4000);
    EXPECT_EQ(agent->statistics().plans, 0u);
    const QLearner* q = agent->q_learner();
    ASSERT_NE(q, nullptr);
    optimal += GreedyTicks(*q, 100) == 7;
    if (episodes.size() < 25) continue;
    ++learned;
    first += Mean(episodes, 0, 5);
    last += Mean(episodes, episodes.size() - 20, episodes.size());
  }
  ASSERT_GE(learned, 8);
  first /= learned;
  last /= learned;
  // Its greedy policy is now the shortest way, for most seeds; an empty
  // table's is not (it bumps into the west wall for ever).
  EXPECT_GE(optimal, 8);
  EXPECT_GT(GreedyTicks(QLearner(0.9, 0.5), 100), 7);
  // Episodes got shorter: from the first five to the last twenty (which
  // still include the random experiments).
  EXPECT_LT(last * 1.3, first) << first << " then " << last;
  EXPECT_LT(last, 10.5) << last;
}

TEST(RlQLearningTest, UpdateRule) {
  QLearner q(0.9, 0.5);
  const Place a{Cell{0, 0}, Heading::kEast};
  const Place b{Cell{1, 0}, Heading::kEast};
  q.Learn(b, Experiment::kStep, 5, a);  // Q(b, step) = 0.5 · 5
  EXPECT_DOUBLE_EQ(q.Get(b)[0], 2.5);
  q.Learn(a, Experiment::kStep, 0.04, b);  // 0.5 · (0.04 + 0.9 · 2.5)
  EXPECT_DOUBLE_EQ(q.Get(a)[0], 0.5 * (0.04 + 0.9 * 2.5));
  EXPECT_EQ(q.Greedy(a), Experiment::kStep);
  q.Learn(a, Experiment::kTurnRight, 10, a);
  EXPECT_EQ(q.Greedy(a), Experiment::kTurnRight);
  EXPECT_EQ(q.size(), 2u);
}

// Q-learning within S_δ: what the percept shows is learned from at once, so
// the scope matters; a wider one sees the food and values the way to it.
TEST(RlQLearningTest, LearnsWithinTheScopeFromWhatItSees) {
  const world::RewardTable rewards;
  for (double scope : {1.0, 4.0}) {
    SCOPED_TRACE(scope);
    MiniWorld w({">...f.."});
    QLearner q(0.9, 0.5);
    for (int i = 0; i < 30; ++i) q.LearnWithin(w.Perceive(scope), rewards);
    const QLearner::Values here = q.Get({Cell{0, 0}, Heading::kEast});
    if (scope == 1) {
      // It sees its neighbour only: stepping east and turning are worth
      // about the same, and the food 4 cells away is unknown.
      EXPECT_NEAR(here[0], here[1], 0.1);
      EXPECT_EQ(q.Get({Cell{3, 0}, Heading::kEast})[0], 0);
    } else {
      EXPECT_GT(here[0], here[1] + 1.0);
      // The step into the food cell is worth at least the food's reward.
      EXPECT_GT(q.Get({Cell{3, 0}, Heading::kEast})[0], 5);
    }
    // Nothing beyond the scope was updated.
    EXPECT_EQ(q.Get({Cell{5, 0}, Heading::kEast}), QLearner::Values{});
  }
}

// --- Open choices -----------------------------------------------------------

// With nothing rewarding in view a step and a turn are worth the same
// (0.04 a tick either way): the tie order decides.
TEST(RlChoicesTest, TieOrderDecidesWithNothingInView) {
  MiniWorld w({"......", "..>...", "......"});
  std::unique_ptr<Agent> step_first = MakeAgent({.scope = 1.5});
  std::unique_ptr<Agent> turns_first =
      MakeAgent({.scope = 1.5, .ties = TieOrder::kTurnsFirst});
  ASSERT_TRUE(step_first && turns_first);
  const Percept p = w.Perceive(1.5);
  EXPECT_EQ(*step_first->Act(std::nullopt, p), Experiment::kStep);
  EXPECT_EQ(*turns_first->Act(std::nullopt, p), Experiment::kTurnLeft);
  const auto q = step_first->planner()->ActionValues(w.cell, w.heading);
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR((*q)[0], (*q)[1], step_first->planner()->tie_tolerance());

  // Turns first, with nothing in view, turns in place for ever.
  MiniWorld floor({"......", "..>...", "......"});
  std::unique_ptr<Agent> turner =
      MakeAgent({.scope = 1.5, .ties = TieOrder::kTurnsFirst});
  for (Experiment e : Drive(*turner, floor, 50)) {
    EXPECT_NE(e, Experiment::kStep);
  }
  EXPECT_EQ(floor.cell, (Cell{2, 1}));

  // Random ties draw among the tied; food in view is no tie.
  std::array<int, 3> chosen{};
  for (uint64_t seed = 0; seed < 90; ++seed) {
    std::unique_ptr<Agent> agent =
        MakeAgent({.scope = 1.5, .seed = seed, .ties = TieOrder::kRandom});
    ++chosen[static_cast<int>(*agent->Act(std::nullopt, p))];
  }
  for (int count : chosen) EXPECT_GT(count, 15);
  MiniWorld fed({"......", "..>f..", "......"});
  for (uint64_t seed = 0; seed < 20; ++seed) {
    std::unique_ptr<Agent> agent =
        MakeAgent({.scope = 1.5, .seed = seed, .ties = TieOrder::kRandom});
    EXPECT_EQ(*agent->Act(std::nullopt, fed.Perceive(1.5)), Experiment::kStep);
  }
}

// A fixed disc keeps the agent's plans within δ of its start: food it can
// see beyond the disc is not planned for, where the moving scope goes and
// eats it.
TEST(RlChoicesTest, FixedDiscStaysAroundTheStart) {
  for (ScopeMode mode : {ScopeMode::kMoving, ScopeMode::kFixedDisc}) {
    SCOPED_TRACE(ScopeModeName(mode));
    MiniWorld w({">.......f."});
    std::unique_ptr<Agent> agent = MakeAgent({.scope = 3, .scope_mode = mode});
    ASSERT_NE(agent, nullptr);
    int farthest = 0;
    std::optional<Result> last;
    for (int t = 0; t < 60; ++t) {
      absl::StatusOr<Experiment> e = agent->Act(last, w.Perceive(3));
      ASSERT_TRUE(e.ok()) << e.status();
      last = w.Enact(*e);
      farthest = std::max(farthest, w.cell.x);
    }
    if (mode == ScopeMode::kMoving) {
      EXPECT_EQ(w.food_eaten, 1);
    } else {
      EXPECT_EQ(w.food_eaten, 0);
      EXPECT_LE(farthest, 3);
    }
  }
}

TEST(RlChoicesTest, NamesParseBack) {
  for (TieOrder t :
       {TieOrder::kStepFirst, TieOrder::kTurnsFirst, TieOrder::kRandom}) {
    EXPECT_EQ(*ParseTieOrder(TieOrderName(t)), t);
  }
  for (ScopeMode m : {ScopeMode::kMoving, ScopeMode::kFixedDisc}) {
    EXPECT_EQ(*ParseScopeMode(ScopeModeName(m)), m);
  }
  EXPECT_EQ(std::string(ParseTieOrder("left").status().message()),
            "unknown tie order 'left' (expected step-first, turns-first or "
            "random)");
  EXPECT_FALSE(ParseScopeMode("").ok());
}

// --- Cost -----------------------------------------------------------------

// A w × h open floor with `food` units at seeded places, the body in the
// middle facing east.
MiniWorld OpenFloor(int32_t width, int32_t height, int food, uint64_t seed) {
  std::vector<std::string> rows(static_cast<size_t>(height),
                                std::string(static_cast<size_t>(width), '.'));
  rows[height / 2][width / 2] = '>';
  world::Rng rng(seed);
  for (int k = 0; k < food;) {
    const auto x = static_cast<size_t>(rng.Uniform(width));
    const auto y = static_cast<size_t>(rng.Uniform(height));
    if (rows[y][x] == '.') {
      rows[y][x] = 'f';
      ++k;
    }
  }
  return MiniWorld(rows);
}

TEST(RlPlanningCostTest, BoundedOnA64By64OpenPercept) {
  MiniWorld w = OpenFloor(64, 64, 20, 11);
  std::unique_ptr<Agent> agent = MakeAgent({.scope = 128});
  ASSERT_NE(agent, nullptr);
  const auto start = std::chrono::steady_clock::now();
  std::optional<Result> last;
  int eaten_before_last_tick = 0;
  for (int t = 0; t < 200; ++t) {
    eaten_before_last_tick = w.food_eaten;
    absl::StatusOr<Experiment> e = agent->Act(last, w.Perceive(128));
    ASSERT_TRUE(e.ok());
    last = w.Enact(*e);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  const Statistics& s = agent->statistics();
  RecordProperty("plans", std::to_string(s.plans));
  RecordProperty("sweeps", std::to_string(s.sweeps));
  RecordProperty("backups", std::to_string(s.backups));
  RecordProperty("seconds", std::to_string(seconds));
  EXPECT_GE(w.food_eaten, 3);
  EXPECT_EQ(s.states, 64 * 64 * 4);
  EXPECT_EQ(s.unconverged_plans, 0u);
  // Re-planned once at the start and once per food eaten, never otherwise.
  EXPECT_EQ(s.plans, 1u + static_cast<uint64_t>(eaten_before_last_tick));
  EXPECT_EQ(s.rebuilds, 1u);
  // Iteration bounds, independent of the build: at γ = 0.9 and ε = 1e-9
  // Jacobi value iteration needs up to ~240 sweeps a plan. Gauss–Seidel
  // with warm starts takes about 25 here, and recomputing only the cells
  // whose successors changed costs about 9 full sweeps' worth of backups a
  // plan.
  EXPECT_LE(s.sweeps, 100u * s.plans);
  EXPECT_LE(s.backups, 20u * static_cast<uint64_t>(s.states) * s.plans);
  // Loose enough for an AddressSanitizer Debug build.
  EXPECT_LT(seconds, 20.0);
}

// --- With the world core ----------------------------------------------------

// Food eaten by one agent alone in the paper maze for 1000 ticks.
uint64_t FoodInPaperMaze(double scope, double alpha, uint64_t seed,
                         Algo algo = Algo::kPlanner) {
  absl::StatusOr<std::shared_ptr<const world::Maze>> maze =
      world::Maze::Builtin("paper-8x10");
  EXPECT_TRUE(maze.ok()) << maze.status();
  if (!maze.ok()) return 0;
  world::WorldConfig config;
  config.maze = *maze;
  config.seed = seed;
  absl::StatusOr<std::unique_ptr<world::World>> w =
      world::World::Create(config);
  EXPECT_TRUE(w.ok()) << w.status();
  if (!w.ok()) return 0;
  absl::StatusOr<int> id = (*w)->AddAgent();
  EXPECT_TRUE(id.ok()) << id.status();
  if (!id.ok()) return 0;
  std::unique_ptr<Agent> agent = MakeAgent({.scope = scope,
                                            .alpha = alpha,
                                            .seed = world::DeriveSeed(seed, 1),
                                            .algo = algo});
  if (agent == nullptr) return 0;
  std::optional<Result> last;
  while (!(*w)->ended()) {
    absl::StatusOr<Experiment> e = agent->Act(last, (*w)->Perceive(*id, scope));
    EXPECT_TRUE(e.ok()) << e.status();
    if (!e.ok()) return 0;
    const std::optional<Experiment> intents[] = {*e};
    absl::StatusOr<world::TickReport> report = (*w)->Step(intents);
    EXPECT_TRUE(report.ok()) << report.status();
    if (!report.ok()) return 0;
    const world::Outcome& o = report->outcomes[static_cast<size_t>(*id)];
    last = Result{o.experiment, o.success, o.reward};
  }
  // Hand over the last tick's result too (the experiment it returns is
  // never enacted), so that the agent's totals are complete.
  EXPECT_TRUE(agent->Act(last, (*w)->Perceive(*id, scope)).ok());
  const world::Score& score = (*w)->bodies()[static_cast<size_t>(*id)].score;
  // The agent's own count agrees with the world's.
  EXPECT_EQ(agent->statistics().food_eaten, score.food);
  EXPECT_EQ(agent->statistics().bumps, score.bumps);
  EXPECT_NEAR(agent->statistics().total_reward, score.reward, 1e-6);
  return score.food;
}

TEST(RlWithWorldTest, WholeMazeScopeEatsMoreThanScopeTwo) {
  double wide = 0, narrow = 0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    wide += static_cast<double>(FoodInPaperMaze(2048, 0, seed));
    narrow += static_cast<double>(FoodInPaperMaze(2, 0, seed));
  }
  wide /= 10;
  narrow /= 10;
  RecordProperty("mean_food_scope_2048", std::to_string(wide));
  RecordProperty("mean_food_scope_2", std::to_string(narrow));
  EXPECT_GT(wide, narrow) << "δ=2048: " << wide << ", δ=2: " << narrow;
  // 98 units are placed in a trial (18, then 20 at ticks 200, 400, 600 and
  // 800); a planner that sees them all should eat nearly all of them.
  EXPECT_GT(wide, 95) << wide;
}

// Q-learning within S_δ: the scope changes what it eats.
TEST(RlWithWorldTest, QLearningDependsOnTheScope) {
  double wide = 0, narrow = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    wide += static_cast<double>(FoodInPaperMaze(2048, 0.1, seed, Algo::kQ));
    narrow += static_cast<double>(FoodInPaperMaze(2, 0.1, seed, Algo::kQ));
  }
  RecordProperty("q_food_scope_2048", std::to_string(wide / 5));
  RecordProperty("q_food_scope_2", std::to_string(narrow / 5));
  EXPECT_GT(wide, narrow) << "δ=2048: " << wide / 5 << ", δ=2: " << narrow / 5;
}

}  // namespace
}  // namespace umwelt::rl
