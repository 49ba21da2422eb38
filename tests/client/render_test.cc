#include "client/render.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"
#include "wire/convert.h"

namespace umwelt::client {
namespace {

using testing::AddBody;
using testing::AddEvent;
using testing::MakeKeyframe;
using testing::MakeTick;

constexpr char kMaze[] =
    "S...f\n"
    ".#.#.\n";

TEST(Render, FrameOfAKnownState) {
  v1::Keyframe kf = MakeKeyframe(kMaze, 2, {{3, 0}, {0, 1}});
  AddBody(&kf, "agent-1", 1, 0, v1::HEADING_EAST);
  AddBody(&kf, "agent-2", 4, 1, v1::HEADING_NORTH);
  WorldView view;
  ASSERT_TRUE(view.Reset(kf).ok());
  v1::Tick t = MakeTick(2);
  AddEvent(&t, "agent-1", v1::EXPERIMENT_TYPE_STEP, false, 1, 0,
           v1::HEADING_EAST, 0, 1, 1);
  AddEvent(&t, "agent-2", v1::EXPERIMENT_TYPE_STEP, true, 4, 0,
           v1::HEADING_NORTH, 1, 0, 2)
      ->set_ate_food(false);
  AddEvent(&t, "agent-3", v1::EXPERIMENT_TYPE_UNSPECIFIED, false, 2, 1,
           v1::HEADING_SOUTH);
  ASSERT_TRUE(view.Apply(t).ok());

  RenderOptions options;
  options.tick_limit = 10;
  EXPECT_EQ(RenderFrame(view, options),
            "session s-test  tick 3/10  RUNNING  food 2\n"
            "#######\n"
            "#.>.*2#\n"
            "#*#3#.#\n"
            "#######\n"
            "> agent-1  (1,0) E  food 0  bumps 1  steps 1  idles 0  step fail\n"
            "2 agent-2  (4,0) N  food 1  bumps 0  steps 2  idles 0  step ok\n"
            "3 agent-3  (2,1) S  food 0  bumps 0  steps 0  idles 0  idle "
            "(lagging)\n"
            "# wall  . free  * food  ^ > v < agent-1 facing N E S W  2-9 a-z "
            "agents 2-35\n");
}

TEST(Render, FrameWithoutLegendOrLimit) {
  v1::Keyframe kf = MakeKeyframe("S.\n", 0, {});
  AddBody(&kf, "agent-1", 0, 0, v1::HEADING_WEST);
  kf.mutable_bodies(0)->mutable_spec()->mutable_scoped()->set_scope(2);
  kf.mutable_bodies(0)->mutable_score()->set_reward(-8.96);
  WorldView view;
  ASSERT_TRUE(view.Reset(kf).ok());
  RenderOptions options;
  options.legend = false;
  EXPECT_EQ(RenderFrame(view, options),
            "session s-test  tick 0  RUNNING  food 0\n"
            "####\n"
            "#<.#\n"
            "####\n"
            "< agent-1  (0,0) W  food 0  bumps 0  steps 0  idles 0  reward "
            "-8.96\n");
}

TEST(Render, LargeMazeIsDrawnThroughAWindowAroundTheFirstBody) {
  std::string maze;
  for (int y = 0; y < 20; ++y) {
    maze.append(30, '.');
    maze.push_back('\n');
  }
  v1::Keyframe kf = MakeKeyframe(maze, 0, {{26, 15}});
  AddBody(&kf, "agent-1", 25, 15, v1::HEADING_SOUTH);
  WorldView view;
  ASSERT_TRUE(view.Reset(kf).ok());
  RenderOptions options;
  options.max_columns = 6;
  options.max_rows = 4;
  options.legend = false;
  EXPECT_EQ(RenderFrame(view, options),
            "session s-test  tick 0  RUNNING  food 1  (columns 22-27 of 30, "
            "rows 13-16 of 20)\n"
            "########\n"
            "#......#\n"
            "#......#\n"
            "#...v*.#\n"
            "#......#\n"
            "########\n"
            "v agent-1  (25,15) S  food 0  bumps 0  steps 0  idles 0\n");
}

TEST(Render, LeftBodiesAreListedNotDrawn) {
  v1::Keyframe kf = MakeKeyframe("S..\n", 5, {});
  AddBody(&kf, "agent-1", 0, 0, v1::HEADING_EAST);
  AddBody(&kf, "agent-2", 2, 0, v1::HEADING_EAST);
  kf.mutable_bodies(1)->set_active(false);
  kf.mutable_bodies(1)->mutable_score()->set_food(4);
  WorldView view;
  ASSERT_TRUE(view.Reset(kf).ok());
  RenderOptions options;
  options.legend = false;
  EXPECT_EQ(RenderFrame(view, options),
            "session s-test  tick 5  RUNNING  food 0\n"
            "#####\n"
            "#>..#\n"
            "#####\n"
            "> agent-1  (0,0) E  food 0  bumps 0  steps 0  idles 0\n"
            "- agent-2  left  food 4  bumps 0  steps 0  idles 0\n");
}

TEST(Render, ViewWithoutKeyframe) {
  EXPECT_EQ(RenderFrame(WorldView(), {}), "waiting for the first keyframe\n");
}

TEST(Render, BodySymbols) {
  EXPECT_EQ(BodySymbol(0, v1::HEADING_NORTH), '^');
  EXPECT_EQ(BodySymbol(0, v1::HEADING_EAST), '>');
  EXPECT_EQ(BodySymbol(0, v1::HEADING_SOUTH), 'v');
  EXPECT_EQ(BodySymbol(0, v1::HEADING_WEST), '<');
  EXPECT_EQ(BodySymbol(1, v1::HEADING_WEST), '2');
  EXPECT_EQ(BodySymbol(8, v1::HEADING_WEST), '9');
  EXPECT_EQ(BodySymbol(9, v1::HEADING_WEST), 'a');
  EXPECT_EQ(BodySymbol(34, v1::HEADING_WEST), 'z');
  EXPECT_EQ(BodySymbol(35, v1::HEADING_WEST), '@');
}

TEST(Render, TickLine) {
  v1::Tick t = MakeTick(12);
  AddEvent(&t, "agent-1", v1::EXPERIMENT_TYPE_STEP, true, 3, 4,
           v1::HEADING_EAST, 2, 1, 5)
      ->set_ate_food(true);
  v1::AgentEvent* scoped =
      AddEvent(&t, "agent-2", v1::EXPERIMENT_TYPE_TURN_LEFT, true, 0, 1,
               v1::HEADING_NORTH);
  scoped->set_reward(0.04);
  t.mutable_scores(1)->set_reward(1.5);
  v1::AgentEvent* idle =
      AddEvent(&t, "agent-3", v1::EXPERIMENT_TYPE_UNSPECIFIED, false, 7, 7,
               v1::HEADING_WEST);
  idle->set_idle(true);
  t.mutable_scores(2)->set_idles(4);
  t.add_food_added();
  t.add_food_added();
  EXPECT_EQ(FormatTickLine(t),
            "tick 12 agent-1 step ok (3,4) E food=2 bumps=1 steps=5 idles=0 "
            "ate | agent-2 turn_left ok (0,1) N food=0 bumps=0 steps=0 "
            "idles=0 reward=1.5 | agent-3 idle (7,7) W food=0 bumps=0 steps=0 "
            "idles=4 food_added=2");

  v1::Tick last = MakeTick(999);
  AddEvent(&last, "agent-1", v1::EXPERIMENT_TYPE_STEP, false, 0, 0,
           v1::HEADING_SOUTH, 9, 3, 700);
  last.set_status(v1::EPISODE_STATUS_TRUNCATED);
  EXPECT_EQ(FormatTickLine(last),
            "tick 999 agent-1 step fail (0,0) S food=9 bumps=3 steps=700 "
            "idles=0 TRUNCATED");
}

TEST(Render, KeyframeLine) {
  v1::Keyframe kf = MakeKeyframe(kMaze, 0, {{3, 0}});
  AddBody(&kf, "agent-1", 1, 0, v1::HEADING_EAST);
  AddBody(&kf, "agent-2", 2, 0, v1::HEADING_EAST);
  EXPECT_EQ(FormatKeyframeLine(kf), "keyframe 0 RUNNING 5x2 food=1 agents=2");
  kf.mutable_bodies(0)->set_active(false);
  kf.set_status(v1::EPISODE_STATUS_WAITING);
  EXPECT_EQ(FormatKeyframeLine(kf),
            "keyframe 0 WAITING 5x2 food=1 agents=1 left=1");
}

TEST(Render, Names) {
  EXPECT_EQ(wire::EpisodeStatusName(v1::EPISODE_STATUS_TRUNCATED), "TRUNCATED");
  EXPECT_EQ(wire::EpisodeStatusName(v1::EPISODE_STATUS_UNSPECIFIED),
            "UNSPECIFIED");
  EXPECT_EQ(ExperimentName(v1::EXPERIMENT_TYPE_TURN_RIGHT), "turn_right");
  EXPECT_STREQ(HeadingLetter(v1::HEADING_SOUTH), "S");
}

}  // namespace
}  // namespace umwelt::client
