#include "world/world.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "world/check.h"

namespace umwelt::world {
namespace {

using Intents = std::vector<std::optional<Experiment>>;
constexpr std::optional<Experiment> kIdle = std::nullopt;
constexpr std::optional<Experiment> kStep = Experiment::kStep;
constexpr std::optional<Experiment> kLeft = Experiment::kTurnLeft;
constexpr std::optional<Experiment> kRight = Experiment::kTurnRight;

std::shared_ptr<const Maze> ParseMaze(std::string_view text) {
  auto maze = Maze::Parse(text);
  EXPECT_TRUE(maze.ok()) << maze.status();
  return maze.ok() ? *maze : nullptr;
}

std::shared_ptr<const Maze> BuiltinMaze(std::string_view name) {
  auto maze = Maze::Builtin(name);
  EXPECT_TRUE(maze.ok()) << maze.status();
  return maze.ok() ? *maze : nullptr;
}

// A world without random food unless asked for, so rule tests see exactly
// the maze's 'f' cells.
WorldConfig Config(std::shared_ptr<const Maze> maze, uint64_t seed = 1,
                   uint32_t initial_food = 0, uint32_t batch = 0) {
  WorldConfig config;
  config.maze = std::move(maze);
  config.seed = seed;
  config.food.initial = initial_food;
  config.food.batch = batch;
  return config;
}

std::unique_ptr<World> MustCreate(WorldConfig config) {
  auto world = World::Create(std::move(config));
  EXPECT_TRUE(world.ok()) << world.status();
  return world.ok() ? std::move(*world) : nullptr;
}

// A world on `maze_text` with `agents` bodies added.
std::unique_ptr<World> WorldWith(std::string_view maze_text, int agents,
                                 uint64_t seed = 1) {
  auto world = MustCreate(Config(ParseMaze(maze_text), seed));
  if (world == nullptr) return nullptr;
  for (int i = 0; i < agents; ++i) {
    auto agent = world->AddAgent();
    EXPECT_TRUE(agent.ok()) << agent.status();
  }
  return world;
}

TickReport MustStep(World& world, const Intents& intents) {
  auto report = world.Step(intents);
  EXPECT_TRUE(report.ok()) << report.status();
  return report.ok() ? *std::move(report) : TickReport{};
}

TEST(WorldRules, StepIntoWallFails) {
  auto world = WorldWith("S#\n..\n", 1);
  ASSERT_NE(world, nullptr);
  const TickReport report = MustStep(*world, {kStep});
  const Outcome& o = report.outcomes[0];
  EXPECT_FALSE(o.idle);
  EXPECT_EQ(o.experiment, Experiment::kStep);
  EXPECT_FALSE(o.success);
  EXPECT_EQ(o.cell, (Cell{0, 0}));
  EXPECT_EQ(o.heading, Heading::kEast);
  EXPECT_EQ(o.reward, -9.0);
  const Body& body = world->bodies()[0];
  EXPECT_EQ(body.cell, (Cell{0, 0}));
  EXPECT_EQ(body.score.bumps, 1u);
  EXPECT_EQ(body.score.steps, 0u);
}

TEST(WorldRules, StepOffGridFails) {
  // Facing north on row 0, west on column 0, east on the last column,
  // south on the last row: outside the grid is wall.
  for (std::string_view text :
       {"^.\n..\n", "<.\n..\n", ".S\n..\n", "..\n.v\n"}) {
    auto world = WorldWith(text, 1);
    ASSERT_NE(world, nullptr);
    const Cell before = world->bodies()[0].cell;
    const TickReport report = MustStep(*world, {kStep});
    EXPECT_FALSE(report.outcomes[0].success) << text;
    EXPECT_EQ(world->bodies()[0].cell, before) << text;
    EXPECT_EQ(world->bodies()[0].score.bumps, 1u) << text;
  }
  // And the same step from a cell inside succeeds.
  auto world = WorldWith(".v\n..\n", 1);
  ASSERT_NE(world, nullptr);
  EXPECT_TRUE(MustStep(*world, {kStep}).outcomes[0].success);
  EXPECT_EQ(world->bodies()[0].cell, (Cell{1, 1}));
}

TEST(WorldRules, StepIntoBodyFails) {
  // Agent 0 at (0,0) faces agent 1 at (1,0), which stays put.
  auto world = WorldWith("SS.\n", 2);
  ASSERT_NE(world, nullptr);
  const TickReport report = MustStep(*world, {kStep, kLeft});
  EXPECT_FALSE(report.outcomes[0].success);
  EXPECT_EQ(report.outcomes[0].reward, -9.0);
  EXPECT_EQ(world->bodies()[0].cell, (Cell{0, 0}));
  EXPECT_EQ(world->bodies()[0].score.bumps, 1u);
  EXPECT_EQ(world->BodyAt({1, 0}), 1);
}

TEST(WorldRules, StepIntoCellVacatedEarlierInTheTick) {
  // Both step east: agent 0 succeeds exactly when agent 1 moved first.
  int vacated = 0, held = 0;
  for (uint64_t seed = 0; seed < 32; ++seed) {
    auto world = WorldWith("SS.\n", 2, seed);
    ASSERT_NE(world, nullptr);
    const TickReport report = MustStep(*world, {kStep, kStep});
    EXPECT_TRUE(report.outcomes[1].success);
    const bool one_first = report.outcomes[1].order < report.outcomes[0].order;
    EXPECT_EQ(report.outcomes[0].success, one_first) << "seed " << seed;
    (one_first ? vacated : held)++;
  }
  EXPECT_GT(vacated, 0);
  EXPECT_GT(held, 0);
}

TEST(WorldRules, TurnLeftThenRightRestoresHeading) {
  for (std::string_view text : {"^\n", "S\n", "v\n", "<\n"}) {
    auto world = WorldWith(text, 1);
    ASSERT_NE(world, nullptr);
    const Heading start = world->bodies()[0].heading;
    TickReport left = MustStep(*world, {kLeft});
    EXPECT_TRUE(left.outcomes[0].success);
    EXPECT_EQ(left.outcomes[0].heading, TurnLeft(start));
    EXPECT_NE(left.outcomes[0].heading, start);
    TickReport right = MustStep(*world, {kRight});
    EXPECT_TRUE(right.outcomes[0].success);
    EXPECT_EQ(world->bodies()[0].heading, start) << text;
    EXPECT_EQ(world->bodies()[0].cell, (Cell{0, 0}));
    for (int i = 0; i < 4; ++i) MustStep(*world, {kRight});
    EXPECT_EQ(world->bodies()[0].heading, start) << text;
    // Turns are not steps, bumps or idles.
    EXPECT_EQ(world->bodies()[0].score.steps, 0u);
    EXPECT_EQ(world->bodies()[0].score.bumps, 0u);
    EXPECT_EQ(world->bodies()[0].score.idles, 0u);
  }
}

TEST(WorldRules, EatingFoodOnEntry) {
  auto world = WorldWith("Sf.\n", 1);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->HasFood({1, 0}));
  const TickReport eat = MustStep(*world, {kStep});
  EXPECT_TRUE(eat.outcomes[0].success);
  EXPECT_TRUE(eat.outcomes[0].ate_food);
  EXPECT_EQ(eat.outcomes[0].reward, 5.0);
  EXPECT_EQ(eat.food_eaten, (std::vector<Cell>{Cell{1, 0}}));
  EXPECT_FALSE(world->HasFood({1, 0}));
  EXPECT_TRUE(world->Food().empty());
  EXPECT_EQ(world->bodies()[0].score.food, 1u);
  // The next cell is empty: no food, the free reward.
  const TickReport walk = MustStep(*world, {kStep});
  EXPECT_TRUE(walk.outcomes[0].success);
  EXPECT_FALSE(walk.outcomes[0].ate_food);
  EXPECT_TRUE(walk.food_eaten.empty());
  EXPECT_EQ(walk.outcomes[0].reward, 0.04);
  EXPECT_EQ(world->bodies()[0].score.food, 1u);
  EXPECT_EQ(world->bodies()[0].score.steps, 2u);
}

TEST(WorldRules, FoodScheduleInitialAndBatches) {
  // The open maze has 80 free cells and no body: 18, then +20 at the end
  // of ticks 199, 399 and 599, and only the 2 cells left at 799; none at
  // the end of tick 999, the last.
  WorldConfig config;
  config.maze = BuiltinMaze("open-8x10");
  config.seed = 2024;
  ASSERT_EQ(config.food.initial, 18u);
  ASSERT_EQ(config.food.batch, 20u);
  ASSERT_EQ(config.food.period, 200u);
  ASSERT_EQ(config.tick_limit, 1000u);
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  EXPECT_EQ(world->Food().size(), 18u);
  size_t expected_food = 18;
  for (uint64_t t = 0; t < 1000; ++t) {
    const TickReport report = MustStep(*world, {});
    size_t added = 0;
    if (t == 199 || t == 399 || t == 599) added = 20;
    if (t == 799) added = 2;
    EXPECT_EQ(report.food_added.size(), added) << "tick " << t;
    expected_food += added;
    EXPECT_EQ(world->Food().size(), expected_food) << "tick " << t;
    // Nothing is eaten here, so what was placed is what lies there.
    EXPECT_EQ(world->food_placed(), expected_food) << "tick " << t;
  }
  EXPECT_TRUE(world->ended());
  // Fewer than the schedule's 18 + 4 × 20 = 98: the maze ran out of room.
  EXPECT_EQ(world->food_placed(), 80u);

  // The paper's maze: 18 at S_0 and a batch of 20 at the end of tick 199.
  config.maze = BuiltinMaze("paper-8x10");
  auto paper = MustCreate(config);
  ASSERT_NE(paper, nullptr);
  EXPECT_EQ(paper->Food().size(), 18u);
  for (uint64_t t = 0; t < 200; ++t) {
    EXPECT_EQ(MustStep(*paper, {}).food_added.size(), t == 199 ? 20u : 0u);
  }
  EXPECT_EQ(paper->Food().size(), 38u);

  // The maze's 'f' cells come on top of the random initial food, and a
  // small maze takes fewer than asked for.
  WorldConfig small;
  small.maze = ParseMaze("f..\n...\n...\n");
  small.food.initial = 4;
  small.food.batch = 100;
  small.food.period = 3;
  small.tick_limit = 5;
  auto tiny = MustCreate(small);
  ASSERT_NE(tiny, nullptr);
  EXPECT_EQ(tiny->Food().size(), 5u);
  MustStep(*tiny, {});
  MustStep(*tiny, {});
  EXPECT_EQ(MustStep(*tiny, {}).food_added.size(), 4u);  // end of tick 2
  EXPECT_EQ(tiny->Food().size(), 9u);
  EXPECT_TRUE(MustStep(*tiny, {}).food_added.empty());
  EXPECT_EQ(tiny->food_placed(), 9u);
}

TEST(WorldRules, FoodPlacementIsPartialFisherYates) {
  // Placement follows world.h exactly: candidates in reading order, then
  // for k = 0 .. n-1 swap candidate k with candidate k + Uniform(count - k).
  auto maze = ParseMaze(
      "S..#....\n"
      ".f.#.##.\n"
      "........\n");
  ASSERT_NE(maze, nullptr);
  auto world = MustCreate(Config(maze, 77, 0, 6));
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->AddAgent().ok());
  WorldConfig config = world->config();
  config.food.period = 1;
  auto restored = World::Restore(config, world->TakeSnapshot());
  ASSERT_TRUE(restored.ok()) << restored.status();
  World& w = **restored;

  std::vector<Cell> candidates;
  for (const Cell& c : maze->free_cells()) {
    if (!w.HasFood(c) && w.BodyAt(c) < 0) candidates.push_back(c);
  }
  Rng rng = w.rng();
  for (size_t k = 0; k < 6; ++k) {
    std::swap(candidates[k],
              candidates[k + rng.Uniform(candidates.size() - k)]);
  }
  candidates.resize(6);
  const TickReport report = MustStep(w, {kIdle});
  EXPECT_EQ(report.food_added, candidates);
  EXPECT_EQ(w.rng(), rng);
}

// The food placed at a tick's end lands on free cells that held neither
// food nor a body at that moment, once each.
TEST(WorldRules, FoodNeverOnWallFoodOrBody) {
  WorldConfig config;
  config.maze = BuiltinMaze("paper-8x10");
  config.seed = 9;
  config.food.period = 7;
  config.food.batch = 6;
  config.tick_limit = 600;
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(world->AddAgent().ok());
  for (const Cell& c : world->Food()) EXPECT_FALSE(world->maze().IsWall(c));
  Rng play(123);
  bool saw_shortfall = false;
  for (uint64_t t = 0; t < config.tick_limit; ++t) {
    std::set<int64_t> before;
    for (const Cell& c : world->Food()) before.insert(world->maze().Index(c));
    Intents intents;
    for (size_t i = 0; i < 4; ++i) {
      const uint64_t r = play.Uniform(4);
      intents.push_back(r == 0 ? kLeft : r == 1 ? kRight : kStep);
    }
    const TickReport report = MustStep(*world, intents);
    for (const Cell& c : report.food_eaten) {
      EXPECT_EQ(before.erase(world->maze().Index(c)), 1u);
    }
    std::set<int64_t> added;
    for (const Cell& c : report.food_added) {
      EXPECT_FALSE(world->maze().IsWall(c)) << "tick " << t;
      EXPECT_EQ(before.count(world->maze().Index(c)), 0u) << "tick " << t;
      EXPECT_EQ(world->BodyAt(c), -1) << "tick " << t;
      EXPECT_TRUE(added.insert(world->maze().Index(c)).second) << "tick " << t;
    }
    if ((t + 1) % 7 == 0) {
      // Candidates: free cells minus food minus bodies not on food.
      int64_t room = static_cast<int64_t>(world->maze().free_cells().size()) -
                     static_cast<int64_t>(before.size());
      for (const Body& b : world->bodies()) {
        if (before.count(world->maze().Index(b.cell)) == 0) --room;
      }
      EXPECT_EQ(static_cast<int64_t>(report.food_added.size()),
                std::min<int64_t>(6, room))
          << "tick " << t;
      saw_shortfall |= report.food_added.size() < 6;
    } else {
      EXPECT_TRUE(report.food_added.empty());
    }
    EXPECT_EQ(world->Food().size(), before.size() + added.size());
  }
  EXPECT_TRUE(saw_shortfall);
}

TEST(WorldRules, RewardTable) {
  const RewardTable paper;
  EXPECT_EQ(paper.food, 5.0);
  EXPECT_EQ(paper.free, 0.04);
  EXPECT_EQ(paper.obstacle, -9.0);
  EXPECT_EQ(paper.turn, 0.04);

  WorldConfig config = Config(ParseMaze("Sf.#\n"));
  config.rewards = {1.5, 0.25, -2.0, -0.125};
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->AddAgent().ok());
  // food, free, obstacle, left, right, idle
  const Intents script[] = {{kStep}, {kStep},  {kStep},
                            {kLeft}, {kRight}, {kIdle}};
  const double expected[] = {1.5, 0.25, -2.0, -0.125, -0.125, 0.0};
  double total = 0;
  for (size_t i = 0; i < 6; ++i) {
    const TickReport report = MustStep(*world, script[i]);
    EXPECT_EQ(report.outcomes[0].reward, expected[i]) << "tick " << i;
    total += expected[i];
    EXPECT_EQ(world->bodies()[0].score.reward, total) << "tick " << i;
  }
  const Score& score = world->bodies()[0].score;
  EXPECT_EQ(score.food, 1u);
  EXPECT_EQ(score.steps, 2u);
  EXPECT_EQ(score.bumps, 1u);
  EXPECT_EQ(score.idles, 1u);
}

TEST(WorldRules, IdleCountsAndNoReward) {
  auto world = WorldWith("S.\n..\n", 2);
  ASSERT_NE(world, nullptr);
  for (int t = 0; t < 3; ++t) {
    const TickReport report = MustStep(*world, {kIdle, kRight});
    const Outcome& idle = report.outcomes[0];
    EXPECT_TRUE(idle.idle);
    EXPECT_FALSE(idle.success);
    EXPECT_FALSE(idle.ate_food);
    EXPECT_EQ(idle.reward, 0.0);
    EXPECT_EQ(idle.cell, (Cell{0, 0}));
    EXPECT_LT(idle.order, 2u);  // an idle body still has its place in order
    EXPECT_NE(idle.order, report.outcomes[1].order);
    EXPECT_FALSE(report.outcomes[1].idle);
  }
  const Score& score = world->bodies()[0].score;
  EXPECT_EQ(score.idles, 3u);
  EXPECT_EQ(score.reward, 0.0);
  EXPECT_EQ(score.steps + score.bumps + score.food, 0u);
  EXPECT_EQ(world->bodies()[0].heading, Heading::kEast);
  EXPECT_EQ(world->bodies()[1].score.idles, 0u);
}

TEST(WorldRules, ResolutionOrderIsSeededShuffle) {
  // Two bodies step into the middle cell: the first in the seeded order
  // gets it, the other bumps into it.
  int wins[2] = {0, 0};
  for (uint64_t seed = 0; seed < 64; ++seed) {
    int winner = -1;
    for (int run = 0; run < 2; ++run) {
      auto world = WorldWith("S.<\n", 2, seed);
      ASSERT_NE(world, nullptr);
      Rng rng = world->rng();
      std::vector<int> order = {0, 1};
      rng.Shuffle(order);
      const TickReport report = MustStep(*world, {kStep, kStep});
      const int first = order[0];
      EXPECT_TRUE(report.outcomes[first].success);
      EXPECT_FALSE(report.outcomes[1 - first].success);
      EXPECT_EQ(report.outcomes[first].order, 0u);
      EXPECT_EQ(report.outcomes[1 - first].order, 1u);
      EXPECT_EQ(world->BodyAt({1, 0}), first);
      EXPECT_EQ(world->rng(), rng);
      if (run == 0) winner = first;
      EXPECT_EQ(first, winner) << "seed " << seed << " is not deterministic";
    }
    ++wins[winner];
  }
  EXPECT_GT(wins[0], 10);
  EXPECT_GT(wins[1], 10);

  // With a removed body the shuffle is of the active indices, ascending.
  auto world = WorldWith("S...\n....\n", 5, 3);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->RemoveAgent(1).ok());
  for (int t = 0; t < 20; ++t) {
    Rng rng = world->rng();
    std::vector<int> order = {0, 2, 3, 4};
    rng.Shuffle(order);
    const TickReport report =
        MustStep(*world, {kRight, kStep, kStep, kIdle, kLeft});
    for (uint32_t k = 0; k < order.size(); ++k) {
      EXPECT_EQ(report.outcomes[order[k]].order, k);
    }
    EXPECT_TRUE(report.outcomes[1].idle);
  }
}

TEST(WorldRules, StepAfterEndFails) {
  WorldConfig config = Config(ParseMaze("S.\n"));
  config.tick_limit = 3;
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->AddAgent().ok());
  EXPECT_FALSE(MustStep(*world, {kLeft}).ended);
  EXPECT_FALSE(MustStep(*world, {kLeft}).ended);
  const TickReport last = MustStep(*world, {kLeft});
  EXPECT_EQ(last.tick, 2u);
  EXPECT_TRUE(last.ended);
  EXPECT_TRUE(world->ended());
  EXPECT_EQ(world->tick(), 3u);
  const uint64_t hash = world->StateHash();
  auto after = world->Step(Intents{kStep});
  ASSERT_FALSE(after.ok());
  EXPECT_EQ(after.status().code(), absl::StatusCode::kFailedPrecondition);
  // Even a malformed request: the end is checked first.
  EXPECT_EQ(world->Step(Intents{}).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(world->AddAgent().status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(world->StateHash(), hash);
}

TEST(WorldRules, StepRejectsMalformedIntents) {
  auto world = WorldWith("S..\n", 1);
  ASSERT_NE(world, nullptr);
  const uint64_t hash = world->StateHash();
  EXPECT_EQ(world->Step(Intents{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(world->Step(Intents{kStep, kStep}).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto bad = world->Step(Intents{static_cast<Experiment>(7)});
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(world->StateHash(), hash);
  EXPECT_EQ(world->tick(), 0u);
}

TEST(WorldRules, AddAgentTakesStartCellsThenFreeCells) {
  auto world = WorldWith("S.v\n.f.\n", 0);
  ASSERT_NE(world, nullptr);
  const std::pair<Cell, Heading> expected[] = {
      {{0, 0}, Heading::kEast},   // start 1
      {{2, 0}, Heading::kSouth},  // start 2
      {{1, 0}, Heading::kEast},   // first free cell without body or food
      {{0, 1}, Heading::kEast},  {{2, 1}, Heading::kEast},  // (1, 1) holds food
  };
  for (int i = 0; i < 5; ++i) {
    auto agent = world->AddAgent();
    ASSERT_TRUE(agent.ok()) << agent.status();
    EXPECT_EQ(*agent, i);
    EXPECT_EQ(world->bodies()[i].cell, expected[i].first) << i;
    EXPECT_EQ(world->bodies()[i].heading, expected[i].second) << i;
    EXPECT_TRUE(world->bodies()[i].active);
    EXPECT_EQ(world->BodyAt(expected[i].first), i);
  }
  auto full = world->AddAgent();
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(full.status().code(), absl::StatusCode::kResourceExhausted);
  // A freed start cell is taken again; indices are never reused.
  ASSERT_TRUE(world->RemoveAgent(1).ok());
  auto again = world->AddAgent();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(*again, 5);
  EXPECT_EQ(world->bodies()[5].cell, (Cell{2, 0}));
  EXPECT_EQ(world->bodies()[5].heading, Heading::kSouth);
  EXPECT_EQ(world->bodies().size(), 6u);
}

TEST(WorldRules, InitialFoodAvoidsStartCells) {
  // Random initial food asks for more than the maze holds: every free cell
  // gets food but the start cell, where the body will stand.
  WorldConfig config = Config(ParseMaze("S..\n"), 1, 10);
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  EXPECT_FALSE(world->HasFood({0, 0}));
  EXPECT_EQ(world->Food().size(), 2u);
}

TEST(WorldRules, AddAgentOnStartCellKeepsItsFood) {
  // A start cell marked with food keeps it under the body ('f' is placed,
  // not drawn; the start is the implicit first free cell).
  WorldConfig config = Config(ParseMaze("f.\n"), 1, 10);
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->HasFood({0, 0}));
  ASSERT_TRUE(world->AddAgent().ok());
  EXPECT_EQ(world->bodies()[0].cell, (Cell{0, 0}));
  EXPECT_TRUE(world->HasFood({0, 0}));
  EXPECT_EQ(world->Food().size(), 2u);
  // No other start cell and no free cell without food: exhausted.
  EXPECT_EQ(world->AddAgent().status().code(),
            absl::StatusCode::kResourceExhausted);
  // It perceives its own cell as free.
  const Percept p = world->Perceive(0, 1);
  ASSERT_EQ(p.cells.size(), 2u);
  EXPECT_EQ(p.cells[0].kind, CellKind::kFree);
  EXPECT_EQ(p.cells[1].kind, CellKind::kFood);
}

TEST(WorldRules, RemoveAgentFreesTheCell) {
  auto world = WorldWith("SS.\n", 2);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->RemoveAgent(1).ok());
  EXPECT_FALSE(world->bodies()[1].active);
  EXPECT_EQ(world->BodyAt({1, 0}), -1);
  const Score before = world->bodies()[1].score;
  // Agent 0 can now step into the removed body's cell; the removed
  // agent's intent is ignored and not counted.
  const TickReport report = MustStep(*world, {kStep, kStep});
  EXPECT_TRUE(report.outcomes[0].success);
  EXPECT_EQ(report.outcomes[0].order, 0u);
  EXPECT_TRUE(report.outcomes[1].idle);
  EXPECT_EQ(report.outcomes[1].cell, (Cell{1, 0}));
  EXPECT_EQ(world->bodies()[1].score, before);
  EXPECT_EQ(world->BodyAt({1, 0}), 0);
  EXPECT_TRUE(world->Perceive(1, 5).cells.empty());

  EXPECT_EQ(world->RemoveAgent(1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(world->RemoveAgent(2).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(world->RemoveAgent(-1).code(), absl::StatusCode::kInvalidArgument);
}

TEST(WorldRules, PerceiveScopeGeometry) {
  auto world = WorldWith(
      ".......\n"
      ".......\n"
      ".......\n"
      "...S...\n"
      ".......\n"
      ".......\n"
      ".......\n",
      1);
  ASSERT_NE(world, nullptr);
  const std::pair<double, size_t> counts[] = {
      {0, 1},  {0.5, 1},  {1, 5},  {1.4, 5},  {1.5, 9},
      {2, 13}, {2.3, 21}, {3, 29}, {4.3, 49}, {1e9, 49}};
  for (auto [scope, count] : counts) {
    const Percept p = world->Perceive(0, scope);
    EXPECT_EQ(p.scope, scope);
    EXPECT_EQ(p.cell, (Cell{3, 3}));
    EXPECT_EQ(p.heading, Heading::kEast);
    EXPECT_EQ(p.cells.size(), count) << "scope " << scope;
    // Row-major, each within the scope.
    for (size_t i = 0; i < p.cells.size(); ++i) {
      const int dx = p.cells[i].cell.x - 3, dy = p.cells[i].cell.y - 3;
      EXPECT_LE(dx * dx + dy * dy, scope * scope);
      if (i > 0) {
        const Cell a = p.cells[i - 1].cell, b = p.cells[i].cell;
        EXPECT_TRUE(a.y < b.y || (a.y == b.y && a.x < b.x));
      }
    }
  }
  EXPECT_TRUE(world->Perceive(0, -1).cells.empty());
  EXPECT_TRUE(world->Perceive(0, std::numeric_limits<double>::quiet_NaN())
                  .cells.empty());
  EXPECT_TRUE(world->Perceive(7, 3).cells.empty());

  // At a corner only in-grid cells are listed, the exact set and order.
  auto corner = WorldWith("S...\n....\n....\n", 1);
  ASSERT_NE(corner, nullptr);
  const Percept p = corner->Perceive(0, 2);
  std::vector<Cell> cells;
  for (const PerceivedCell& c : p.cells) cells.push_back(c.cell);
  const std::vector<Cell> expected = {{0, 0}, {1, 0}, {2, 0},
                                      {0, 1}, {1, 1}, {0, 2}};
  EXPECT_EQ(cells, expected);
}

TEST(WorldRules, PerceiveCellKinds) {
  // Agent 0 at (1,1) facing east; agent 1 at (2,1); food at (1,0); walls.
  auto world = WorldWith(
      "#f.\n"
      ".SS\n"
      "...\n",
      2);
  ASSERT_NE(world, nullptr);
  const Percept p = world->Perceive(0, 1);
  ASSERT_EQ(p.cells.size(), 5u);
  const std::pair<Cell, CellKind> expected[] = {{{1, 0}, CellKind::kFood},
                                                {{0, 1}, CellKind::kFree},
                                                {{1, 1}, CellKind::kFree},
                                                {{2, 1}, CellKind::kBody},
                                                {{1, 2}, CellKind::kFree}};
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(p.cells[i].cell, expected[i].first) << i;
    EXPECT_EQ(p.cells[i].kind, expected[i].second) << i;
  }
  const Percept wide = world->Perceive(0, 1.5);
  ASSERT_EQ(wide.cells.size(), 9u);
  EXPECT_EQ(wide.cells[0].kind, CellKind::kWall);  // (0, 0)
}

TEST(WorldRules, CreateValidatesConfig) {
  auto maze = ParseMaze("S.\n");
  auto code_of = [](WorldConfig config) {
    return World::Create(std::move(config)).status();
  };
  WorldConfig no_maze;
  EXPECT_EQ(std::string(code_of(no_maze).message()), "config.maze is required");
  WorldConfig zero_limit = Config(maze);
  zero_limit.tick_limit = 0;
  EXPECT_EQ(code_of(zero_limit).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(code_of(zero_limit).message()).find("tick_limit"),
            std::string::npos);
  WorldConfig zero_period = Config(maze);
  zero_period.food.period = 0;
  EXPECT_NE(std::string(code_of(zero_period).message()).find("food.period"),
            std::string::npos);
  for (double bad : {std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::quiet_NaN()}) {
    WorldConfig rewards = Config(maze);
    rewards.rewards.turn = bad;
    EXPECT_EQ(code_of(rewards).code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(code_of(rewards).message()).find("rewards.turn"),
              std::string::npos);
  }
}

// Re-encodes the state exactly as world.h documents, independently of
// World::StateHash.
uint64_t ReferenceHash(const World& w) {
  std::string bytes;
  auto put = [&bytes](uint64_t v, int n) {
    for (int i = 0; i < n; ++i)
      bytes.push_back(static_cast<char>(v >> (8 * i)));
  };
  put(w.maze().Fingerprint(), 8);
  put(w.tick(), 8);
  put(w.bodies().size(), 8);
  for (const Body& b : w.bodies()) {
    put(b.active ? 1 : 0, 1);
    put(static_cast<uint32_t>(b.cell.x), 4);
    put(static_cast<uint32_t>(b.cell.y), 4);
    put(static_cast<uint8_t>(b.heading), 1);
    put(b.score.food, 8);
    put(b.score.bumps, 8);
    put(b.score.steps, 8);
    put(b.score.idles, 8);
    uint64_t bits;
    std::memcpy(&bits, &b.score.reward, 8);
    put(bits, 8);
  }
  const std::vector<Cell> food = w.Food();
  put(food.size(), 8);
  for (const Cell& c : food) put(static_cast<uint64_t>(w.maze().Index(c)), 8);
  for (uint64_t word : w.rng().state()) put(word, 8);
  return Fnv1a64(bytes);
}

TEST(WorldState, HashFollowsTheDocumentedEncoding) {
  WorldConfig config;
  config.maze = BuiltinMaze("paper-8x10");
  config.seed = 5;
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  EXPECT_EQ(world->StateHash(), ReferenceHash(*world));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(world->AddAgent().ok());
  EXPECT_EQ(world->StateHash(), ReferenceHash(*world));
  ASSERT_TRUE(world->RemoveAgent(2).ok());
  Rng play(1);
  for (int t = 0; t < 300; ++t) {
    Intents intents;
    for (int i = 0; i < 3; ++i) {
      const uint64_t r = play.Uniform(5);
      intents.push_back(r == 0   ? kIdle
                        : r == 1 ? kLeft
                        : r == 2 ? kRight
                                 : kStep);
    }
    const TickReport report = MustStep(*world, intents);
    EXPECT_EQ(report.state_hash, ReferenceHash(*world)) << "tick " << t;
  }
  // Wide and negative fields: a removed body keeps any cell a snapshot
  // gives it, and scores can be large.
  Snapshot odd = world->TakeSnapshot();
  odd.bodies[2].cell = {-3, 70000};
  odd.bodies[2].score.steps = 0x0102030405060708ULL;
  odd.bodies[2].score.reward = -1e300;
  auto restored = World::Restore(world->config(), odd);
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ((*restored)->StateHash(), ReferenceHash(**restored));
  EXPECT_NE((*restored)->StateHash(), world->StateHash());
  // A wider maze, where food cells sit beyond the first 64-cell words.
  WorldConfig big;
  big.maze = *Maze::Generate(37, 23, 4);
  big.seed = 8;
  auto wide = MustCreate(big);
  ASSERT_NE(wide, nullptr);
  EXPECT_EQ(wide->StateHash(), ReferenceHash(*wide));
}

TEST(WorldState, HashSeesEveryPart) {
  auto a = WorldWith("S..\n...\n", 1);
  ASSERT_NE(a, nullptr);
  std::set<uint64_t> hashes = {a->StateHash()};
  MustStep(*a, {kLeft});  // tick and heading
  hashes.insert(a->StateHash());
  auto b = WorldWith("S..\n...\n", 1, 2);  // rng
  hashes.insert(b->StateHash());
  auto c = WorldWith("S..\n..f\n", 1);  // maze
  hashes.insert(c->StateHash());
  auto d = WorldWith("S..\n...\n", 2);  // bodies
  hashes.insert(d->StateHash());
  EXPECT_EQ(hashes.size(), 5u);
}

TEST(WorldState, SnapshotRestoreRoundTrip) {
  WorldConfig config;
  config.maze = BuiltinMaze("paper-8x10");
  config.seed = 42;
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(world->AddAgent().ok());
  ASSERT_TRUE(world->RemoveAgent(1).ok());
  for (int t = 0; t < 250; ++t)
    MustStep(*world, {kStep, kStep, t % 3 ? kStep : kLeft});
  const Snapshot snapshot = world->TakeSnapshot();
  EXPECT_EQ(snapshot.tick, 250u);
  EXPECT_EQ(snapshot.bodies, world->bodies());
  EXPECT_EQ(snapshot.food, world->Food());
  EXPECT_EQ(snapshot.rng, world->rng().state());
  auto restored = World::Restore(config, snapshot);
  ASSERT_TRUE(restored.ok()) << restored.status();
  World& r = **restored;
  EXPECT_EQ(r.StateHash(), world->StateHash());
  EXPECT_EQ(r.tick(), 250u);
  EXPECT_EQ(r.bodies(), world->bodies());
  EXPECT_EQ(r.Food(), world->Food());
  for (const Body& b : r.bodies()) {
    if (b.active) {
      EXPECT_GE(r.BodyAt(b.cell), 0);
    }
  }
  EXPECT_NE(r.BodyAt(world->bodies()[1].cell), 1);  // removed
  for (int t = 0; t < 300; ++t) {
    const Intents intents = {t % 2 ? kStep : kRight, kStep, kStep};
    EXPECT_EQ(MustStep(r, intents).state_hash,
              MustStep(*world, intents).state_hash);
  }
  // Food given in any order restores the same state.
  Snapshot reversed = world->TakeSnapshot();
  std::reverse(reversed.food.begin(), reversed.food.end());
  auto again = World::Restore(config, reversed);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ((*again)->StateHash(), world->StateHash());
}

TEST(WorldState, RestoreValidation) {
  WorldConfig config = Config(ParseMaze("S.#\n...\n"));
  config.tick_limit = 100;
  auto world = MustCreate(config);
  ASSERT_NE(world, nullptr);
  ASSERT_TRUE(world->AddAgent().ok());
  ASSERT_TRUE(world->AddAgent().ok());
  const Snapshot good = world->TakeSnapshot();
  ASSERT_TRUE(World::Restore(config, good).ok());

  auto expect = [&](const Snapshot& s, const WorldConfig& c,
                    const std::string& message) {
    auto r = World::Restore(c, s);
    ASSERT_FALSE(r.ok()) << message;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(std::string(r.status().message()), message);
  };
  Snapshot s = good;
  s.bodies[1].cell = {2, 0};
  expect(s, config, "snapshot.bodies[1] is on a wall at (2, 0)");
  s = good;
  s.bodies[0].cell = {3, 1};
  expect(s, config, "snapshot.bodies[0] is outside the 3x2 grid at (3, 1)");
  s = good;
  s.bodies[1].cell = s.bodies[0].cell;
  expect(s, config,
         "snapshot.bodies[1] and snapshot.bodies[0] are both on (0, 0)");
  s = good;
  s.bodies[0].heading = static_cast<Heading>(4);
  expect(s, config, "snapshot.bodies[0].heading 4 is not a heading (0-3)");
  s = good;
  s.food = {{2, 0}};
  expect(s, config, "snapshot.food[0] is on a wall at (2, 0)");
  s = good;
  s.food = {{0, -1}};
  expect(s, config, "snapshot.food[0] is outside the 3x2 grid at (0, -1)");
  s = good;
  s.food = {{1, 1}, {1, 1}};
  expect(s, config, "snapshot.food[1] repeats (1, 1)");
  s = good;
  s.tick = 100;
  expect(s, config, "snapshot.tick 100 is not below the tick limit 100");
  s = good;
  s.rng = {};
  expect(s, config,
         "snapshot.rng is all zero, which is not a xoshiro256** state");
  WorldConfig no_maze = config;
  no_maze.maze = nullptr;
  expect(good, no_maze, "config.maze is required");

  // A removed body's cell is no longer checked against the others.
  s = good;
  s.bodies[1].active = false;
  s.bodies[1].cell = s.bodies[0].cell;
  auto removed = World::Restore(config, s);
  ASSERT_TRUE(removed.ok()) << removed.status();
  EXPECT_EQ((*removed)->BodyAt(s.bodies[0].cell), 0);
  // Food under a body is a valid state (a start cell keeps its food).
  s = good;
  s.food = {good.bodies[0].cell};
  EXPECT_TRUE(World::Restore(config, s).ok());
}

TEST(WorldState, CloneIsIndependent) {
  auto world = WorldWith("S...\n....\n", 2, 6);
  ASSERT_NE(world, nullptr);
  MustStep(*world, {kStep, kLeft});
  std::unique_ptr<World> clone = world->Clone();
  EXPECT_EQ(clone->StateHash(), world->StateHash());
  const uint64_t hash = world->StateHash();
  MustStep(*clone, {kStep, kStep});
  ASSERT_TRUE(clone->AddAgent().ok());
  EXPECT_EQ(world->StateHash(), hash);
  EXPECT_EQ(world->bodies().size(), 2u);
  EXPECT_EQ(world->tick(), 1u);
  EXPECT_NE(clone->StateHash(), hash);
}

TEST(WorldNames, Experiments) {
  EXPECT_STREQ(ExperimentName(Experiment::kStep), "step");
  EXPECT_STREQ(ExperimentName(Experiment::kTurnLeft), "turn_left");
  EXPECT_STREQ(ExperimentName(Experiment::kTurnRight), "turn_right");
}

// The invariant checks fail loudly where they are on (debug, sanitizer
// and fuzzing builds) and cost nothing where they are not.
TEST(InvariantChecks, AFailedCheckAbortsNamingTheCondition) {
  if (!UMWELT_CHECKS_ON) GTEST_SKIP() << "checks are off in this build";
  const int one = 1;
  EXPECT_DEATH(UMWELT_DCHECK(one == 2), "check failed: one == 2");
  UMWELT_DCHECK(one == 1);
}

}  // namespace
}  // namespace umwelt::world
