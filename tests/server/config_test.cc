#include "wire/config.h"

#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"

namespace umwelt::wire {
namespace {

v1::SessionConfig Text(const std::string& text) {
  v1::SessionConfig c;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &c)) << text;
  return c;
}

TEST(ResolveConfig, EmptyConfigGetsThePaperDefaults) {
  auto r = Resolve(v1::SessionConfig(), Limits(), 42);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->config.maze().builtin(), "paper-8x10");
  EXPECT_EQ(r->config.seed(), 42u);
  EXPECT_EQ(r->config.food().initial(), 18u);
  EXPECT_EQ(r->config.food().batch(), 20u);
  EXPECT_EQ(r->config.food().period(), 200u);
  EXPECT_EQ(r->config.tick_limit(), 1000u);
  EXPECT_EQ(r->config.clock().mode(), v1::CLOCK_MODE_LOCKSTEP);
  EXPECT_EQ(r->config.agents(), 1u);
  EXPECT_DOUBLE_EQ(r->config.rewards().food(), 5.0);
  EXPECT_DOUBLE_EQ(r->config.rewards().free(), 0.04);
  EXPECT_DOUBLE_EQ(r->config.rewards().obstacle(), -9.0);
  EXPECT_DOUBLE_EQ(r->config.rewards().turn(), 0.04);
  EXPECT_EQ(r->world.maze->width(), 10);
  EXPECT_EQ(r->world.maze->height(), 8);
  EXPECT_EQ(r->world.tick_limit, 1000u);
}

TEST(ResolveConfig, ExplicitZeroesAreKept) {
  auto r = Resolve(Text("seed: 0 food { initial: 0 batch: 0 }"), Limits(), 42);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->config.seed(), 0u);
  EXPECT_EQ(r->world.food.initial, 0u);
  EXPECT_EQ(r->world.food.batch, 0u);
}

struct BadConfig {
  const char* text;
  absl::StatusCode code;
  const char* message_part;
};

class ResolveConfigErrors : public ::testing::TestWithParam<BadConfig> {};

TEST_P(ResolveConfigErrors, NamesTheField) {
  Limits limits;
  limits.max_tick_limit = 5000;
  limits.max_agents_per_session = 4;
  limits.maze.max_side = 5;
  limits.maze.max_cells = 20;
  auto r = Resolve(Text(GetParam().text), limits, 1);
  ASSERT_FALSE(r.ok()) << GetParam().text;
  EXPECT_EQ(r.status().code(), GetParam().code) << r.status();
  EXPECT_NE(r.status().message().find(GetParam().message_part),
            absl::string_view::npos)
      << r.status();
}

INSTANTIATE_TEST_SUITE_P(
    All, ResolveConfigErrors,
    ::testing::Values(
        BadConfig{"maze { builtin: \"nope\" }",
                  absl::StatusCode::kInvalidArgument, "config.maze.builtin"},
        BadConfig{"maze { text: \"..\\n.x\\n\" }",
                  absl::StatusCode::kInvalidArgument, "line 2, column 2"},
        BadConfig{"food { period: 0 }", absl::StatusCode::kInvalidArgument,
                  "config.food.period"},
        BadConfig{"tick_limit: 0", absl::StatusCode::kInvalidArgument,
                  "config.tick_limit"},
        BadConfig{"tick_limit: 5001", absl::StatusCode::kResourceExhausted,
                  "max_tick_limit=5000"},
        BadConfig{"clock { deadline_ms: 0 }",
                  absl::StatusCode::kInvalidArgument, "deadline_ms"},
        // One rule: over a server limit RESOURCE_EXHAUSTED naming it; at
        // odds with the config itself, or never allowed, INVALID_ARGUMENT.
        BadConfig{"agents: 5", absl::StatusCode::kResourceExhausted,
                  "max_agents_per_session=4"},
        BadConfig{"agents: 3 limits { max_agents: 2 }",
                  absl::StatusCode::kInvalidArgument,
                  "limits.max_agents=2"},
        BadConfig{"agents: 0", absl::StatusCode::kInvalidArgument,
                  "config.agents"},
        BadConfig{"maze { text: \"......\" }",
                  absl::StatusCode::kResourceExhausted, "max_maze_side=5"},
        BadConfig{"maze { generated { width: 5 height: 5 seed: 1 } }",
                  absl::StatusCode::kResourceExhausted, "max_maze_cells=20"},
        BadConfig{"limits { max_agents: 9 }",
                  absl::StatusCode::kResourceExhausted,
                  "max_agents_per_session=4"},
        BadConfig{"rewards { food: inf }", absl::StatusCode::kInvalidArgument,
                  "config.rewards.food"},
        BadConfig{"keyframe_interval: 0", absl::StatusCode::kInvalidArgument,
                  "keyframe_interval"},
        BadConfig{"maze { generated { width: 1 height: 5 seed: 1 } }",
                  absl::StatusCode::kInvalidArgument, "config.maze.generated"},
        BadConfig{"maze { generated { width: 5000 height: 5 seed: 1 } }",
                  absl::StatusCode::kResourceExhausted, "max_maze_side"}));

TEST(ValidateBody, ScopeMustBePositiveAndFinite) {
  v1::BodySpec b;
  EXPECT_TRUE(ValidateBody(b).ok());
  b.mutable_scoped()->set_scope(2);
  EXPECT_TRUE(ValidateBody(b).ok());
  for (double bad :
       {0.0, -1.0, 2e6, std::numeric_limits<double>::quiet_NaN()}) {
    b.mutable_scoped()->set_scope(bad);
    EXPECT_EQ(ValidateBody(b).code(), absl::StatusCode::kInvalidArgument)
        << bad;
  }
}

}  // namespace
}  // namespace umwelt::wire
