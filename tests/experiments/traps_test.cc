// The trap classification (experiments/traps.h) on constructed runs.
#include "experiments/traps.h"

#include <string>

#include "gtest/gtest.h"
#include "world/rng.h"

namespace umwelt::experiments {
namespace {

// `n` turns, left or right at random (seeded): a body that never steps.
std::string RandomTurns(size_t n, uint64_t seed) {
  world::Rng rng(seed);
  std::string out;
  for (size_t i = 0; i < n; ++i) out.push_back(rng.Uniform(2) ? 'L' : 'R');
  return out;
}

std::string Repeat(const std::string& cycle, size_t n) {
  std::string out;
  while (out.size() < n) out += cycle;
  out.resize(n);
  return out;
}

// A walk that goes on reaching new cells and repeats no short cycle: a
// spiral whose arms grow by one cell each time.
std::string Spiral(size_t n) {
  std::string out;
  for (int arm = 1; out.size() < n; ++arm) {
    out += std::string(static_cast<size_t>(arm), 'S') + "L";
  }
  out.resize(n);
  return out;
}

TEST(Traps, ABodyThatNeverStepsAgainIsStuck) {
  // The run of the issue: its only three steps bump (ticks 2, 8 and 9),
  // then it only turns, on its start cell.
  const std::string run = "LRbLRRLLbb" + RandomTurns(990, 1);
  const Trap t = ClassifyTrap(run);
  EXPECT_EQ(t.kind, TrapKind::kStuck);
  EXPECT_EQ(t.from_tick, 0u);
  EXPECT_EQ(t.cells, 1);
  EXPECT_EQ(t.pattern, "~bLR");
  EXPECT_EQ(PatternWords(t.pattern),
            "step_fail | turn_left | turn_right, in no fixed order");
}

TEST(Traps, ABodyThatWalksThenStandsStillIsStuckFromItsLastCells) {
  // Ten ticks among cells 2-5 of a walk, then only turns on cell 5: stuck,
  // trapped from tick 2 (from there it stands on four cells to the end).
  const std::string run = "SSbLSSbbRS" + RandomTurns(990, 1);
  const Trap t = ClassifyTrap(run);
  EXPECT_EQ(t.kind, TrapKind::kStuck);
  EXPECT_EQ(t.from_tick, 2u);
  EXPECT_EQ(t.cells, 4);
  EXPECT_EQ(t.pattern, "~LR");
}

TEST(Traps, AStuckBodyTurningInACycleNamesTheCycle) {
  const Trap t = ClassifyTrap(Spiral(300) + Repeat("LLb", 700));
  EXPECT_EQ(t.kind, TrapKind::kStuck);
  EXPECT_EQ(t.pattern, "LLb");
  EXPECT_EQ(PatternWords(t.pattern), "turn_left, turn_left, step_fail");
}

TEST(Traps, ASquareOfFourCellsIsConfined) {
  const std::string run = Spiral(400) + Repeat("SR", 600);
  const Trap t = ClassifyTrap(run);
  EXPECT_EQ(t.kind, TrapKind::kConfined);
  EXPECT_EQ(t.cells, 4);
  EXPECT_GE(t.from_tick, 396u);
  EXPECT_LE(t.from_tick, 402u);
  EXPECT_EQ(t.pattern, "RS");
  EXPECT_EQ(PatternWords(t.pattern), "turn_right, step");
}

TEST(Traps, ACorridorWalkedToAndFroIsACycle) {
  // Five cells east, turn round, five west, turn round: six cells.
  const std::string run = Spiral(300) + Repeat("SSSSSLL", 700);
  const Trap t = ClassifyTrap(run);
  EXPECT_EQ(t.kind, TrapKind::kCycling);
  EXPECT_EQ(t.cells, 6);
  EXPECT_EQ(t.pattern, "LLSSSSS");
  EXPECT_GE(t.from_tick, 290u);
  EXPECT_LE(t.from_tick, 300u);
}

TEST(Traps, AnExploringRunIsNotTrapped) {
  EXPECT_FALSE(ClassifyTrap(Spiral(1000)).trapped());
  EXPECT_FALSE(ClassifyTrap("").trapped());
  // Stuck for the last 90 ticks only (on at most 4 cells for the last 93):
  // shorter than a trap.
  EXPECT_FALSE(ClassifyTrap(Spiral(910) + RandomTurns(90, 2)).trapped());
  const Trap hundred = ClassifyTrap(Spiral(900) + RandomTurns(100, 2));
  EXPECT_TRUE(hundred.trapped());
  EXPECT_LE(hundred.from_tick, 900u);
  // A shorter trap, when asked for.
  EXPECT_TRUE(ClassifyTrap(Spiral(910) + RandomTurns(90, 2), {.min_ticks = 50})
                  .trapped());
}

TEST(Traps, TheEarliestOfTheTrapsCounts) {
  // Bumping on one cell from tick 0: stuck from the start, its cycle spelt.
  const Trap t = ClassifyTrap(Repeat("LLb", 1000));
  EXPECT_EQ(t.kind, TrapKind::kStuck);
  EXPECT_EQ(t.from_tick, 0u);
  EXPECT_EQ(t.pattern, "LLb");
  EXPECT_EQ(PatternWords("LLb"), "turn_left, turn_left, step_fail");
  EXPECT_STREQ(TrapKindName(t.kind), "stuck");
}

}  // namespace
}  // namespace umwelt::experiments
