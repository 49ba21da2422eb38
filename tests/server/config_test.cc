#include "wire/config.h"

#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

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
                  absl::StatusCode::kInvalidArgument, "limits.max_agents=2"},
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

// wire/convert: every cell kind both ways; what a kind or heading the
// protocol does not define becomes.
TEST(Convert, CellKindsRoundTrip) {
  for (auto k : {world::CellKind::kFree, world::CellKind::kWall,
                 world::CellKind::kFood, world::CellKind::kBody}) {
    EXPECT_EQ(FromProto(ToProto(k)), k) << static_cast<int>(k);
  }
  EXPECT_EQ(ToProto(world::CellKind::kFree), v1::CELL_KIND_FREE);
  EXPECT_EQ(ToProto(world::CellKind::kWall), v1::CELL_KIND_WALL);
  EXPECT_EQ(ToProto(world::CellKind::kFood), v1::CELL_KIND_FOOD);
  EXPECT_EQ(ToProto(world::CellKind::kBody), v1::CELL_KIND_BODY);
  // Unspecified or unknown (a newer peer's kind): read as free floor.
  EXPECT_EQ(FromProto(v1::CELL_KIND_UNSPECIFIED), world::CellKind::kFree);
  EXPECT_EQ(FromProto(static_cast<v1::CellKind>(99)), world::CellKind::kFree);
}

TEST(Convert, HeadingsAndExperiments) {
  for (auto h : {world::Heading::kNorth, world::Heading::kEast,
                 world::Heading::kSouth, world::Heading::kWest}) {
    auto back = FromProto(ToProto(h));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, h);
  }
  EXPECT_EQ(FromProto(v1::HEADING_UNSPECIFIED).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto unknown = FromProto(static_cast<v1::Heading>(9));
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("heading 9"), std::string::npos);
  for (auto e : {world::Experiment::kStep, world::Experiment::kTurnLeft,
                 world::Experiment::kTurnRight}) {
    auto back = FromProto(ToProto(e));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, e);
  }
  EXPECT_NE(FromProto(v1::EXPERIMENT_TYPE_UNSPECIFIED)
                .status()
                .message()
                .find("UNSPECIFIED"),
            std::string::npos);
  EXPECT_NE(FromProto(static_cast<v1::ExperimentType>(42))
                .status()
                .message()
                .find("42"),
            std::string::npos);
  EXPECT_EQ(EpisodeStatusName(v1::EPISODE_STATUS_RUNNING), "RUNNING");
  EXPECT_EQ(EpisodeStatusName(static_cast<v1::EpisodeStatus>(77)), "status 77");
}

TEST(Convert, PerceptRoundTripAndHeadingDefault) {
  world::Percept p;
  p.scope = 2.5;
  p.cell = {3, 4};
  p.heading = world::Heading::kSouth;
  p.cells = {{{2, 4}, world::CellKind::kWall},
             {{3, 4}, world::CellKind::kFree},
             {{4, 4}, world::CellKind::kFood},
             {{3, 5}, world::CellKind::kBody}};
  v1::Percept wire;
  ToProto(p, &wire);
  world::Percept back = *FromProto(wire);
  EXPECT_EQ(back.scope, p.scope);
  EXPECT_EQ(back.cell, p.cell);
  EXPECT_EQ(back.heading, p.heading);
  ASSERT_EQ(back.cells.size(), p.cells.size());
  for (size_t i = 0; i < p.cells.size(); ++i) {
    EXPECT_EQ(back.cells[i].cell, p.cells[i].cell) << i;
    EXPECT_EQ(back.cells[i].kind, p.cells[i].kind) << i;
  }
  // Packed, the same cells come back, in the same order.
  v1::Percept packed;
  ToProto(p, &packed, /*packed=*/true);
  EXPECT_EQ(packed.cells_size(), 0);
  EXPECT_EQ(packed.packed().width(), 3u);
  EXPECT_EQ(packed.packed().height(), 2u);
  world::Percept unpacked = *FromProto(packed);
  ASSERT_EQ(unpacked.cells.size(), p.cells.size());
  for (size_t i = 0; i < p.cells.size(); ++i) {
    EXPECT_EQ(unpacked.cells[i].cell, p.cells[i].cell) << i;
    EXPECT_EQ(unpacked.cells[i].kind, p.cells[i].kind) << i;
  }
  // A box whose bytes do not fit, or hold no cell kind, is refused.
  v1::Percept torn = packed;
  torn.mutable_packed()->mutable_kinds()->pop_back();
  EXPECT_TRUE(absl::IsInvalidArgument(FromProto(torn).status()));
  v1::Percept odd = packed;
  (*odd.mutable_packed()->mutable_kinds())[0] = 77;
  EXPECT_TRUE(absl::IsInvalidArgument(FromProto(odd).status()));
  // A percept refilled with fewer cells keeps none of the old ones.
  p.cells.resize(1);
  ToProto(p, &wire);
  EXPECT_EQ(FromProto(wire)->cells.size(), 1u);
  // A percept without a heading (or with an unknown one) faces east.
  v1::Percept bare;
  EXPECT_EQ(FromProto(bare)->heading, world::Heading::kEast);
  bare.set_heading(static_cast<v1::Heading>(9));
  EXPECT_EQ(FromProto(bare)->heading, world::Heading::kEast);
}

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
