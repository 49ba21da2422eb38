#include "client/world_view.h"

#include <string>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"

namespace umwelt::client {
namespace {

using testing::AddBody;
using testing::AddEvent;
using ::testing::HasSubstr;
using testing::MakeKeyframe;
using testing::MakeTick;

// 5 columns, 3 rows; the 'f' of the text is the maze's initial food, which
// a view takes from the keyframe's food list, not from the text.
constexpr char kMaze[] =
    "S...f\n"
    ".#.#.\n"
    ".....\n";

v1::Keyframe StartFrame() {
  v1::Keyframe kf = MakeKeyframe(kMaze, 0, {{2, 0}, {0, 2}});
  AddBody(&kf, "agent-1", 0, 0, v1::HEADING_EAST);
  AddBody(&kf, "agent-2", 4, 2, v1::HEADING_WEST);
  return kf;
}

TEST(WorldView, ResetTakesTheKeyframeState) {
  WorldView view;
  EXPECT_FALSE(view.synced());
  ASSERT_TRUE(view.Reset(StartFrame()).ok());
  EXPECT_TRUE(view.synced());
  EXPECT_EQ(view.session_id(), "s-test");
  EXPECT_EQ(view.tick(), 0u);
  EXPECT_EQ(view.status(), v1::EPISODE_STATUS_RUNNING);
  EXPECT_EQ(view.width(), 5);
  EXPECT_EQ(view.height(), 3);
  EXPECT_TRUE(view.IsWall({1, 1}));
  EXPECT_TRUE(view.IsWall({-1, 0}));
  EXPECT_FALSE(view.IsWall({4, 0}));
  EXPECT_EQ(view.food_count(), 2);
  EXPECT_TRUE(view.HasFood({2, 0}));
  EXPECT_TRUE(view.HasFood({0, 2}));
  EXPECT_FALSE(view.HasFood({4, 0}));  // 'f' in the text only
  ASSERT_EQ(view.bodies().size(), 2u);
  EXPECT_EQ(view.BodyAt({4, 2}), 1);
  EXPECT_EQ(view.BodyAt({1, 0}), -1);
}

TEST(WorldView, ApplyMovesBodiesEatsAndAddsFoodAndTakesScores) {
  WorldView view;
  ASSERT_TRUE(view.Reset(StartFrame()).ok());

  v1::Tick t0 = MakeTick(0);
  AddEvent(&t0, "agent-1", v1::EXPERIMENT_TYPE_STEP, true, 1, 0,
           v1::HEADING_EAST, 0, 0, 1);
  AddEvent(&t0, "agent-2", v1::EXPERIMENT_TYPE_TURN_RIGHT, true, 4, 2,
           v1::HEADING_NORTH);
  ASSERT_TRUE(view.Apply(t0).ok());

  v1::Tick t1 = MakeTick(1);
  AddEvent(&t1, "agent-1", v1::EXPERIMENT_TYPE_STEP, true, 2, 0,
           v1::HEADING_EAST, 1, 0, 2)
      ->set_ate_food(true);
  AddEvent(&t1, "agent-2", v1::EXPERIMENT_TYPE_STEP, true, 4, 1,
           v1::HEADING_NORTH, 0, 0, 1);
  t1.add_food_eaten()->set_x(2);
  v1::Position* added = t1.add_food_added();
  added->set_x(3);
  added->set_y(2);
  ASSERT_TRUE(view.Apply(t1).ok());

  EXPECT_EQ(view.tick(), 2u);
  EXPECT_FALSE(view.HasFood({2, 0}));
  EXPECT_TRUE(view.HasFood({3, 2}));
  EXPECT_TRUE(view.HasFood({0, 2}));
  EXPECT_EQ(view.food_count(), 2);
  const BodyView& a = view.bodies()[0];
  EXPECT_EQ(a.cell, (world::Cell{2, 0}));
  EXPECT_EQ(a.heading, v1::HEADING_EAST);
  EXPECT_EQ(a.score.food(), 1u);
  EXPECT_EQ(a.score.steps(), 2u);
  EXPECT_TRUE(a.has_event);
  EXPECT_TRUE(a.event.ate_food());
  const BodyView& b = view.bodies()[1];
  EXPECT_EQ(b.cell, (world::Cell{4, 1}));
  EXPECT_EQ(b.heading, v1::HEADING_NORTH);
  EXPECT_EQ(b.score.steps(), 1u);

  // The keyframe the server would send now agrees with the view.
  v1::Keyframe now = MakeKeyframe(kMaze, 2, {{0, 2}, {3, 2}});
  AddBody(&now, "agent-1", 2, 0, v1::HEADING_EAST);
  AddBody(&now, "agent-2", 4, 1, v1::HEADING_NORTH);
  *now.mutable_bodies(0)->mutable_score() = a.score;
  *now.mutable_bodies(1)->mutable_score() = b.score;
  EXPECT_TRUE(view.Differences(now).empty());

  // Re-synced on it, the view keeps what each body just did.
  ASSERT_TRUE(view.Reset(now).ok());
  EXPECT_TRUE(view.bodies()[0].has_event);
  EXPECT_TRUE(view.bodies()[0].event.ate_food());
  // Not so for a keyframe of another tick.
  now.set_tick(7);
  ASSERT_TRUE(view.Reset(now).ok());
  EXPECT_FALSE(view.bodies()[0].has_event);
}

TEST(WorldView, DifferencesNameWhatDisagrees) {
  WorldView view;
  ASSERT_TRUE(view.Reset(StartFrame()).ok());
  v1::Keyframe other = MakeKeyframe(kMaze, 1, {{2, 0}});
  AddBody(&other, "agent-1", 1, 0, v1::HEADING_EAST);
  AddBody(&other, "agent-2", 4, 2, v1::HEADING_WEST);
  other.mutable_bodies(1)->mutable_score()->set_bumps(3);
  AddBody(&other, "agent-3", 2, 2, v1::HEADING_WEST);  // joined: no difference
  const auto diffs = view.Differences(other);
  ASSERT_EQ(diffs.size(), 4u);
  EXPECT_THAT(diffs[0], HasSubstr("tick 1"));
  EXPECT_THAT(diffs[1], HasSubstr("food at (0,2)"));
  EXPECT_THAT(diffs[2], HasSubstr("agent-1: the keyframe has (1,0) E"));
  EXPECT_THAT(diffs[3], HasSubstr("agent-2: the keyframe's score"));
}

TEST(WorldView, MissingTicksAreReportedButApplied) {
  WorldView view;
  ASSERT_TRUE(view.Reset(StartFrame()).ok());
  v1::Tick t3 = MakeTick(3);
  AddEvent(&t3, "agent-1", v1::EXPERIMENT_TYPE_STEP, true, 1, 0,
           v1::HEADING_EAST);
  AddEvent(&t3, "agent-2", v1::EXPERIMENT_TYPE_UNSPECIFIED, false, 4, 2,
           v1::HEADING_WEST);
  absl::Status s = view.Apply(t3);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("tick 3 arrived when tick 0 was expected: 3 tick(s) "
                        "missing"));
  EXPECT_EQ(view.tick(), 4u);
  EXPECT_EQ(view.bodies()[0].cell, (world::Cell{1, 0}));
}

TEST(WorldView, RepeatedOrEarlyTicksAreIgnored) {
  WorldView view;
  v1::Tick t0 = MakeTick(0);
  AddEvent(&t0, "agent-1", v1::EXPERIMENT_TYPE_STEP, true, 1, 0,
           v1::HEADING_EAST);
  EXPECT_EQ(view.Apply(t0).code(), absl::StatusCode::kFailedPrecondition);

  ASSERT_TRUE(view.Reset(StartFrame()).ok());
  AddEvent(&t0, "agent-2", v1::EXPERIMENT_TYPE_STEP, true, 3, 2,
           v1::HEADING_WEST);
  ASSERT_TRUE(view.Apply(t0).ok());
  v1::Tick again = t0;
  again.mutable_events(0)->mutable_position()->set_x(2);
  EXPECT_EQ(view.Apply(again).code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(view.bodies()[0].cell, (world::Cell{1, 0}));
  EXPECT_EQ(view.tick(), 1u);

  v1::Tick foreign = MakeTick(1);
  foreign.set_session_id("s-other");
  EXPECT_EQ(view.Apply(foreign).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(view.tick(), 1u);
}

TEST(WorldView, AbsentAgentsLeftAndNewOnesJoined) {
  WorldView view;
  ASSERT_TRUE(view.Reset(StartFrame()).ok());
  v1::Tick t0 = MakeTick(0);
  AddEvent(&t0, "agent-1", v1::EXPERIMENT_TYPE_TURN_LEFT, true, 0, 0,
           v1::HEADING_NORTH);
  AddEvent(&t0, "agent-3", v1::EXPERIMENT_TYPE_STEP, false, 2, 2,
           v1::HEADING_EAST, 0, 1, 0);
  ASSERT_TRUE(view.Apply(t0).ok());
  ASSERT_EQ(view.bodies().size(), 3u);
  EXPECT_FALSE(view.bodies()[1].active);  // agent-2 had no event: it left
  EXPECT_EQ(view.BodyAt({4, 2}), -1);
  EXPECT_EQ(view.bodies()[2].agent_id, "agent-3");
  EXPECT_EQ(view.bodies()[2].score.bumps(), 1u);
  EXPECT_EQ(view.BodyAt({2, 2}), 2);
}

TEST(WorldView, BadKeyframesAreRefusedAndLeaveTheView) {
  WorldView view;
  ASSERT_TRUE(view.Reset(StartFrame()).ok());

  v1::Keyframe bad_maze = StartFrame();
  bad_maze.set_maze_text("S.x\n");
  absl::Status s = view.Reset(bad_maze);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("maze line 1, column 3"));

  v1::Keyframe bad_size = StartFrame();
  bad_size.set_width(6);
  EXPECT_EQ(view.Reset(bad_size).code(), absl::StatusCode::kInvalidArgument);

  v1::Keyframe food_on_wall = StartFrame();
  food_on_wall.mutable_food(0)->set_x(1);
  food_on_wall.mutable_food(0)->set_y(1);
  EXPECT_EQ(view.Reset(food_on_wall).code(),
            absl::StatusCode::kInvalidArgument);

  v1::Keyframe body_outside = StartFrame();
  body_outside.mutable_bodies(0)->mutable_position()->set_x(9);
  EXPECT_EQ(view.Reset(body_outside).code(),
            absl::StatusCode::kInvalidArgument);

  EXPECT_EQ(view.width(), 5);
  EXPECT_EQ(view.food_count(), 2);
  EXPECT_EQ(view.bodies()[0].cell, (world::Cell{0, 0}));
}

// The view built from a real server's ticks is the state of its keyframes.
TEST(WorldView, FollowsARealSessionToItsFinalKeyframe) {
  service::ServerConfig config;
  testing::TestServer server(config);
  v1::SessionConfig session;
  session.set_seed(3);
  session.set_tick_limit(40);
  session.set_keyframe_interval(8);
  session.mutable_food()->set_period(5);
  session.mutable_food()->set_batch(2);
  session.mutable_maze()->set_builtin("open-8x10");
  session.mutable_clock()->set_deadline_ms(3600000);
  const std::string id = server.Create(session).session_id();
  const v1::JoinResponse agent = server.Join(id);
  uint64_t tick = agent.next_tick(), seq = 0;
  // A walk that eats food: step, and turn right at the walls.
  int food = 0;
  for (int i = 0; i < 40; ++i) {
    auto r = server.Experiment(agent, &tick, &seq, v1::EXPERIMENT_TYPE_STEP);
    ASSERT_TRUE(r.ok()) << r.status();
    if (!r->success() && i + 1 < 40) {
      auto turn =
          server.Experiment(agent, &tick, &seq, v1::EXPERIMENT_TYPE_TURN_RIGHT);
      ASSERT_TRUE(turn.ok()) << turn.status();
      ++i;
    }
  }
  const auto messages = server.StreamAll(id, 0);
  ASSERT_GE(messages.size(), 3u);
  ASSERT_TRUE(messages.front().has_keyframe());
  ASSERT_TRUE(messages.back().has_end());

  WorldView view;
  int keyframes = 0, ticks = 0;
  for (const auto& m : messages) {
    if (m.has_keyframe()) {
      if (view.synced()) {
        EXPECT_TRUE(view.Differences(m.keyframe()).empty())
            << "at keyframe " << m.keyframe().tick() << ": "
            << view.Differences(m.keyframe())[0];
      }
      ASSERT_TRUE(view.Reset(m.keyframe()).ok());
      ++keyframes;
    } else if (m.has_tick()) {
      ASSERT_TRUE(view.Apply(m.tick()).ok());
      ++ticks;
      food += m.tick().food_eaten_size();
    }
  }
  EXPECT_EQ(ticks, 40);
  EXPECT_EQ(keyframes, 1 + 40 / 8);
  EXPECT_EQ(view.tick(), 40u);
  EXPECT_EQ(view.status(), v1::EPISODE_STATUS_TRUNCATED);
  const v1::SessionInfo info = server.Get(id);
  ASSERT_EQ(info.agents_size(), 1);
  EXPECT_EQ(view.bodies()[0].score.steps(), info.agents(0).score().steps());
  EXPECT_EQ(view.bodies()[0].score.food(), info.agents(0).score().food());
  EXPECT_EQ(static_cast<int>(info.agents(0).score().food()), food);
}

}  // namespace
}  // namespace umwelt::client
