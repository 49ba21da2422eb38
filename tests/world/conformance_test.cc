// The world's conformance suite, after OpenSpiel's: seeded random play on
// every kind of maze, checked tick by tick against the rules' invariants,
// run twice for identical hashes, and continued from a Clone() and from a
// Snapshot -> Restore round trip, which must not change a single hash.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "world/maze.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::world {
namespace {

using Intents = std::vector<std::optional<Experiment>>;

constexpr uint64_t kTicks = 3000;

// A hand-written maze with several start cells (every heading), food at
// tick 0 and walls touching the border.
constexpr std::string_view kParsedMaze =
    "; conformance maze\n"
    "S...#.f....<\n"
    ".##.#.###.#.\n"
    ".#f...#f..#.\n"
    ".#.####.#.#.\n"
    "^...f...#..v\n"
    "###.#.#...##\n";

struct MazeCase {
  std::string name;
  int agents;
};

void PrintTo(const MazeCase& c, std::ostream* os) {
  *os << c.name << " with " << c.agents << " agents";
}

std::shared_ptr<const Maze> MakeMaze(const std::string& name) {
  absl::StatusOr<std::shared_ptr<const Maze>> maze;
  if (name == "parsed") {
    maze = Maze::Parse(kParsedMaze, "parsed");
  } else if (name == "generated_32x32") {
    maze = Maze::Generate(32, 32, 11);
  } else if (name == "generated_100x60") {
    maze = Maze::Generate(100, 60, 12, 0.3);
  } else {
    std::string builtin = name;
    std::replace(builtin.begin(), builtin.end(), '_', '-');
    maze = Maze::Builtin(builtin);
  }
  EXPECT_TRUE(maze.ok()) << name << ": " << maze.status();
  return maze.ok() ? *maze : nullptr;
}

// Seeded random play: now and then an agent joins or leaves, and every
// body gets an intent, mostly steps. Copyable, so that a clone of the world
// can be driven exactly like the original.
class RandomPlayer {
 public:
  explicit RandomPlayer(uint64_t seed) : rng_(seed) {}

  Intents Next(World& world) {
    if (rng_.Bernoulli(0.004)) {
      absl::StatusOr<int> agent = world.AddAgent();
      if (!agent.ok()) {
        EXPECT_EQ(agent.status().code(), absl::StatusCode::kResourceExhausted);
      }
    }
    if (rng_.Bernoulli(0.004)) {
      std::vector<int> active;
      for (size_t i = 0; i < world.bodies().size(); ++i) {
        if (world.bodies()[i].active) active.push_back(static_cast<int>(i));
      }
      if (active.size() > 1) {
        EXPECT_TRUE(
            world.RemoveAgent(active[rng_.Uniform(active.size())]).ok());
      }
    }
    Intents intents(world.bodies().size());
    for (auto& intent : intents) {
      const uint64_t r = rng_.Uniform(16);
      if (r == 0) {
        intent = std::nullopt;
      } else if (r < 10) {
        intent = Experiment::kStep;
      } else if (r < 13) {
        intent = Experiment::kTurnLeft;
      } else {
        intent = Experiment::kTurnRight;
      }
    }
    return intents;
  }

 private:
  Rng rng_;
};

// Checks one transition against the rules: `before` is the world just
// before Step() (after any joins and leaves), `report` what Step() said.
void CheckTransition(const World& before, const Intents& intents,
                     const TickReport& report, const World& after) {
  const Maze& maze = after.maze();
  ASSERT_EQ(report.tick, before.tick());
  ASSERT_EQ(after.tick(), before.tick() + 1);
  EXPECT_EQ(report.state_hash, after.StateHash());
  EXPECT_EQ(report.ended, after.tick() == after.config().tick_limit);
  ASSERT_EQ(report.outcomes.size(), before.bodies().size());
  ASSERT_EQ(after.bodies().size(), before.bodies().size());
  const RewardTable& rewards = after.config().rewards;

  std::vector<bool> order_seen;
  size_t ate = 0;
  for (size_t i = 0; i < after.bodies().size(); ++i) {
    const Body& was = before.bodies()[i];
    const Body& is = after.bodies()[i];
    const Outcome& o = report.outcomes[i];
    EXPECT_EQ(o.cell, is.cell);
    EXPECT_EQ(o.heading, is.heading);
    EXPECT_EQ(is.active, was.active);
    if (!was.active) {
      EXPECT_TRUE(o.idle);
      EXPECT_EQ(is, was);
      continue;
    }
    order_seen.resize(std::max<size_t>(order_seen.size(), o.order + 1));
    EXPECT_FALSE(order_seen[o.order]) << "order " << o.order << " twice";
    order_seen[o.order] = true;

    // Scores move by exactly what the outcome says.
    Score expected = was.score;
    expected.reward += o.reward;
    if (!intents[i].has_value()) {
      EXPECT_TRUE(o.idle);
      EXPECT_EQ(o.reward, 0.0);
      EXPECT_EQ(is.cell, was.cell);
      EXPECT_EQ(is.heading, was.heading);
      ++expected.idles;
    } else {
      EXPECT_FALSE(o.idle);
      EXPECT_EQ(o.experiment, *intents[i]);
      switch (*intents[i]) {
        case Experiment::kStep:
          EXPECT_EQ(is.heading, was.heading);
          if (o.success) {
            EXPECT_EQ(is.cell, Ahead(was.cell, was.heading));
            ++expected.steps;
            if (o.ate_food) {
              ++expected.food;
              ++ate;
              EXPECT_EQ(o.reward, rewards.food);
              EXPECT_TRUE(before.HasFood(is.cell));
            } else {
              EXPECT_EQ(o.reward, rewards.free);
              EXPECT_FALSE(before.HasFood(is.cell));
            }
          } else {
            EXPECT_EQ(is.cell, was.cell);
            EXPECT_FALSE(o.ate_food);
            EXPECT_EQ(o.reward, rewards.obstacle);
            // The cell ahead was a wall or held a body at some point of
            // the tick: before it, or after it (a body that moved in).
            const Cell ahead = Ahead(was.cell, was.heading);
            EXPECT_TRUE(maze.IsWall(ahead) || before.BodyAt(ahead) >= 0 ||
                        after.BodyAt(ahead) >= 0);
            ++expected.bumps;
          }
          break;
        case Experiment::kTurnLeft:
        case Experiment::kTurnRight:
          EXPECT_TRUE(o.success);
          EXPECT_EQ(is.cell, was.cell);
          EXPECT_EQ(is.heading, *intents[i] == Experiment::kTurnLeft
                                    ? TurnLeft(was.heading)
                                    : TurnRight(was.heading));
          EXPECT_EQ(o.reward, rewards.turn);
          break;
      }
    }
    EXPECT_EQ(is.score, expected) << "agent " << i;
  }
  for (size_t k = 0; k < order_seen.size(); ++k) EXPECT_TRUE(order_seen[k]);

  // No two bodies on a cell, no body on a wall, the occupancy consistent.
  int active = 0;
  for (size_t i = 0; i < after.bodies().size(); ++i) {
    const Body& b = after.bodies()[i];
    if (!b.active) continue;
    ++active;
    EXPECT_TRUE(maze.InGrid(b.cell));
    EXPECT_FALSE(maze.IsWall(b.cell));
    EXPECT_EQ(after.BodyAt(b.cell), static_cast<int>(i));
  }
  EXPECT_EQ(static_cast<int>(order_seen.size()), active);

  // Food: never on a wall; eaten where a body entered; added on empty cells.
  EXPECT_EQ(report.food_eaten.size(), ate);
  for (const Cell& c : report.food_eaten) {
    EXPECT_TRUE(before.HasFood(c));
    EXPECT_FALSE(after.HasFood(c) &&
                 std::find(report.food_added.begin(), report.food_added.end(),
                           c) == report.food_added.end());
  }
  for (const Cell& c : report.food_added) {
    EXPECT_FALSE(maze.IsWall(c));
    EXPECT_EQ(after.BodyAt(c), -1);
    EXPECT_TRUE(after.HasFood(c));
  }
  const std::vector<Cell> food = after.Food();
  for (const Cell& c : food) EXPECT_FALSE(maze.IsWall(c));
  EXPECT_EQ(food.size(), before.Food().size() - report.food_eaten.size() +
                             report.food_added.size());
}

// The hash of S_0 and of every state after it, for `ticks` ticks of play.
std::vector<uint64_t> Play(const std::shared_ptr<const Maze>& maze, int agents,
                           uint64_t world_seed, uint64_t play_seed, bool check,
                           uint64_t ticks = kTicks) {
  WorldConfig config;
  config.maze = maze;
  config.seed = world_seed;
  config.tick_limit = ticks;
  auto created = World::Create(config);
  EXPECT_TRUE(created.ok()) << created.status();
  if (!created.ok()) return {};
  World& world = **created;
  for (int i = 0; i < agents; ++i) EXPECT_TRUE(world.AddAgent().ok());
  RandomPlayer player(play_seed);
  std::vector<uint64_t> hashes = {world.StateHash()};
  while (!world.ended()) {
    const Intents intents = player.Next(world);
    std::unique_ptr<World> before = check ? world.Clone() : nullptr;
    auto report = world.Step(intents);
    EXPECT_TRUE(report.ok()) << report.status();
    if (!report.ok()) break;
    if (check) {
      CheckTransition(*before, intents, *report, world);
      if (::testing::Test::HasFailure()) {
        ADD_FAILURE() << "first failure at tick " << report->tick;
        break;
      }
    }
    hashes.push_back(report->state_hash);
  }
  EXPECT_EQ(world.Step(Intents(world.bodies().size())).status().code(),
            absl::StatusCode::kFailedPrecondition);
  return hashes;
}

class WorldConformance : public ::testing::TestWithParam<MazeCase> {
 protected:
  void SetUp() override {
    maze_ = MakeMaze(GetParam().name);
    ASSERT_NE(maze_, nullptr);
  }
  // Seeds that differ per case, so that cases do not mirror each other.
  uint64_t Seed(uint64_t stream) const {
    return DeriveSeed(Fnv1a64(GetParam().name) + GetParam().agents, stream);
  }
  std::shared_ptr<const Maze> maze_;
};

TEST_P(WorldConformance, RandomPlayIsDeterministicAndKeepsTheRules) {
  const std::vector<uint64_t> first =
      Play(maze_, GetParam().agents, Seed(0), Seed(1), /*check=*/true);
  ASSERT_EQ(first.size(), kTicks + 1);
  const std::vector<uint64_t> second =
      Play(maze_, GetParam().agents, Seed(0), Seed(1), /*check=*/false);
  EXPECT_EQ(first, second);
}

// Continues a copy of the world made at a random tick (by `fork`) next to
// the original, with the same intents; every hash must agree.
template <typename Fork>
void ExpectForkContinuesIdentically(const std::shared_ptr<const Maze>& maze,
                                    int agents, uint64_t seed, Fork fork) {
  WorldConfig config;
  config.maze = maze;
  config.seed = seed;
  config.tick_limit = kTicks;
  auto created = World::Create(config);
  ASSERT_TRUE(created.ok()) << created.status();
  World& world = **created;
  for (int i = 0; i < agents; ++i) ASSERT_TRUE(world.AddAgent().ok());
  Rng pick(seed);
  const uint64_t fork_tick = 1 + pick.Uniform(kTicks - 2);
  RandomPlayer player(seed ^ 1);
  while (world.tick() < fork_tick) {
    ASSERT_TRUE(world.Step(player.Next(world)).ok());
  }
  std::unique_ptr<World> copy = fork(world);
  ASSERT_NE(copy, nullptr);
  ASSERT_EQ(copy->StateHash(), world.StateHash());
  RandomPlayer copy_player = player;
  while (!world.ended()) {
    auto a = world.Step(player.Next(world));
    auto b = copy->Step(copy_player.Next(*copy));
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->state_hash, b->state_hash) << "tick " << a->tick;
    ASSERT_EQ(a->food_added, b->food_added);
    ASSERT_EQ(a->food_eaten, b->food_eaten);
  }
  EXPECT_TRUE(copy->ended());
  EXPECT_EQ(copy->bodies(), world.bodies());
}

TEST_P(WorldConformance, CloneContinuesIdentically) {
  ExpectForkContinuesIdentically(
      maze_, GetParam().agents, Seed(2),
      [](const World& world) { return world.Clone(); });
}

TEST_P(WorldConformance, SnapshotRestoreContinuesIdentically) {
  ExpectForkContinuesIdentically(
      maze_, GetParam().agents, Seed(3),
      [](const World& world) -> std::unique_ptr<World> {
        auto restored = World::Restore(world.config(), world.TakeSnapshot());
        EXPECT_TRUE(restored.ok()) << restored.status();
        return restored.ok() ? std::move(*restored) : nullptr;
      });
}

TEST_P(WorldConformance, DifferentSeedsGiveDifferentHashes) {
  // Long enough for several food batches.
  const uint64_t ticks = 500;
  const std::vector<uint64_t> a =
      Play(maze_, GetParam().agents, Seed(4), Seed(5), false, ticks);
  const std::vector<uint64_t> b =
      Play(maze_, GetParam().agents, Seed(4) + 1, Seed(5), false, ticks);
  ASSERT_EQ(a.size(), b.size());
  // The world RNG is part of the state, so every state differs.
  for (size_t t = 0; t < a.size(); ++t) {
    ASSERT_NE(a[t], b[t]) << "S_" << t;
  }
  // Another player on the same world diverges too.
  const std::vector<uint64_t> c =
      Play(maze_, GetParam().agents, Seed(4), Seed(6), false, ticks);
  EXPECT_EQ(a.front(), c.front());
  EXPECT_NE(a.back(), c.back());
}

INSTANTIATE_TEST_SUITE_P(
    Mazes, WorldConformance,
    ::testing::Values(MazeCase{"paper_8x10", 1}, MazeCase{"paper_8x10", 4},
                      MazeCase{"open_8x10", 2}, MazeCase{"open_8x10", 3},
                      MazeCase{"parsed", 1}, MazeCase{"parsed", 4},
                      MazeCase{"generated_32x32", 2},
                      MazeCase{"generated_32x32", 4},
                      MazeCase{"generated_100x60", 1},
                      MazeCase{"generated_100x60", 3}),
    [](const ::testing::TestParamInfo<MazeCase>& info) {
      return info.param.name + "_" + std::to_string(info.param.agents) +
             "_agents";
    });

}  // namespace
}  // namespace umwelt::world
