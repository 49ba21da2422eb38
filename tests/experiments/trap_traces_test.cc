// The report's pair of traces (experiments/trap_traces.h): which runs it
// draws, and the rows it draws them from.
#include "experiments/trap_traces.h"

#include "gtest/gtest.h"

namespace umwelt::experiments {
namespace {

RunTrap MakeRun(uint64_t trial, bool trapped) {
  RunTrap run;
  run.trial = trial;
  if (trapped) run.trap.kind = TrapKind::kStuck;
  return run;
}

TEST(TrapTraces, ThePairIsTheFirstSettingWithBothKindsOfRun) {
  TrapsByPoint traps;
  traps[{0, 2}] = {MakeRun(1, true), MakeRun(2, true)};  // no free run
  traps[{0, 3}] = {MakeRun(3, false), MakeRun(4, true), MakeRun(5, false),
                   MakeRun(6, true)};
  traps[{0.5, 2}] = {MakeRun(7, true), MakeRun(8, false)};
  const auto pair = PickTrapPair(traps);
  ASSERT_TRUE(pair.has_value());
  EXPECT_EQ(pair->alpha, 0);
  EXPECT_EQ(pair->depth, 3);
  EXPECT_EQ(pair->trapped.trial, 4u);
  EXPECT_EQ(pair->free.trial, 3u);
  traps.erase({0, 3});
  traps.erase({0.5, 2});
  EXPECT_FALSE(PickTrapPair(traps).has_value());
}

TEST(TrapTraces, RowsCarryTheEnactionsAndTheirValences) {
  const el::Valences v;
  const auto rows = RowsOfEnactions("SbLRi", v);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].experiment, world::Experiment::kStep);
  EXPECT_TRUE(rows[0].success);
  EXPECT_EQ(rows[0].valence, v.step_ok);
  EXPECT_EQ(rows[1].experiment, world::Experiment::kStep);
  EXPECT_FALSE(rows[1].success);
  EXPECT_EQ(rows[1].valence, v.step_fail);
  EXPECT_EQ(rows[2].experiment, world::Experiment::kTurnLeft);
  EXPECT_EQ(rows[3].experiment, world::Experiment::kTurnRight);
  EXPECT_FALSE(rows[4].experiment.has_value());  // idle
  EXPECT_FALSE(rows[4].valence.has_value());
  EXPECT_EQ(rows[4].tick, 4u);
}

TEST(TrapTraces, NoPairNoSection) {
  TrapsByPoint traps;
  traps[{0, 2}] = {MakeRun(1, true)};
  EXPECT_EQ(TrapTracesSection(traps, "/nonexistent", "/nonexistent", "f/",
                              el::Valences(), "gnuplot"),
            "");
}

TEST(TrapTraces, AMissingRunIsSaidNotDrawn) {
  TrapsByPoint traps;
  traps[{0, 2}] = {MakeRun(1, true), MakeRun(2, false)};
  const std::string md = TrapTracesSection(
      traps, "/nonexistent", "/nonexistent", "f/", el::Valences(), "gnuplot");
  EXPECT_NE(md.find("trace not drawn"), std::string::npos) << md;
  EXPECT_NE(md.find("trial 1, stuck"), std::string::npos) << md;
}

}  // namespace
}  // namespace umwelt::experiments
