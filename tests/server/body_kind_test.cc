// What depends on a body's kind (wire/body_kind.h), and the keyframe
// conversion (wire/keyframe.h): the one place the session, the replay
// verifier and the in-process trials share.
#include "wire/body_kind.h"

#include <memory>
#include <optional>

#include "absl/strings/match.h"
#include "gtest/gtest.h"
#include "wire/convert.h"
#include "wire/keyframe.h"
#include "world/maze.h"
#include "world/world.h"

namespace umwelt::wire {
namespace {

std::unique_ptr<world::World> PaperWorld(int bodies) {
  world::WorldConfig config;
  config.maze = *world::Maze::Builtin("paper-8x10");
  config.seed = 3;
  auto w = world::World::Create(config);
  EXPECT_TRUE(w.ok()) << w.status();
  for (int i = 0; i < bodies; ++i) EXPECT_TRUE((*w)->AddAgent().ok());
  return *std::move(w);
}

v1::BodySpec Scoped(double scope, bool packed = false) {
  v1::BodySpec body;
  body.mutable_scoped()->set_scope(scope);
  body.mutable_scoped()->set_packed_percept(packed);
  return body;
}

v1::BodySpec Enactive() {
  v1::BodySpec body;
  body.mutable_enactive();
  return body;
}

TEST(BodyKind, AnEnactiveBodyIsToldOnlyItsResult) {
  auto world = PaperWorld(1);
  const std::optional<world::Experiment> step[] = {world::Experiment::kStep};
  auto report = world->Step(step);
  ASSERT_TRUE(report.ok());
  v1::Result result;
  FillResult(*world, 0, Enactive(), report->outcomes[0], &result);
  EXPECT_EQ(result.experiment(), v1::EXPERIMENT_TYPE_STEP);
  EXPECT_EQ(result.success(), report->outcomes[0].success);
  EXPECT_FALSE(result.has_percept());
  EXPECT_FALSE(result.has_reward());
  v1::JoinResponse join;
  DescribeBody(*world, 0, Enactive(), &join);
  EXPECT_FALSE(join.has_percept());
  EXPECT_FALSE(join.body().has_percept());
  EXPECT_FALSE(join.body().has_reward());
  EXPECT_EQ(join.body().experiments_size(), 3);
}

TEST(BodyKind, AScopedBodyPerceivesItsScopeAndIsRewarded) {
  auto world = PaperWorld(1);
  const std::optional<world::Experiment> step[] = {world::Experiment::kStep};
  auto report = world->Step(step);
  ASSERT_TRUE(report.ok());
  for (bool packed : {false, true}) {
    v1::Result result;
    FillResult(*world, 0, Scoped(2, packed), report->outcomes[0], &result);
    ASSERT_TRUE(result.has_percept());
    EXPECT_EQ(result.percept().has_packed(), packed);
    EXPECT_EQ(result.reward(), report->outcomes[0].reward);
    auto percept = FromProto(result.percept());
    ASSERT_TRUE(percept.ok());
    EXPECT_EQ(percept->cell.x, world->bodies()[0].cell.x);
    EXPECT_EQ(percept->cell.y, world->bodies()[0].cell.y);
  }
  v1::JoinResponse join;
  DescribeBody(*world, 0, Scoped(4), &join);
  EXPECT_TRUE(join.has_percept());
  EXPECT_TRUE(join.body().has_percept() && join.body().has_reward());
}

TEST(BodyKind, RewardsNamesAndSameness) {
  EXPECT_FALSE(ReceivesReward(Enactive()));
  EXPECT_TRUE(ReceivesReward(Scoped(3)));
  EXPECT_FALSE(ReceivesReward(v1::BodySpec()));  // empty: enactive
  v1::AgentScore score;
  score.set_reward(1.5);
  ApplyRewardRule(Enactive(), &score);
  EXPECT_EQ(score.reward(), 0);
  score.set_reward(1.5);
  ApplyRewardRule(Scoped(3), &score);
  EXPECT_EQ(score.reward(), 1.5);
  EXPECT_EQ(BodyName(Enactive()), "enactive body");
  EXPECT_EQ(BodyName(Scoped(4), BodyText::kShort), "scoped 4");
  EXPECT_EQ(BodyName(Scoped(4)), "scoped body, scope 4");
  EXPECT_EQ(BodyName(Enactive(), BodyText::kExplained),
            "enactive body (perceives only its results; no reward)");
  EXPECT_TRUE(SameBody(Scoped(4), Scoped(4, /*packed=*/true)));
  EXPECT_FALSE(SameBody(Scoped(4), Scoped(5)));
  EXPECT_FALSE(SameBody(Scoped(4), Enactive()));
  EXPECT_TRUE(SameBody(Enactive(), v1::BodySpec()));
}

// A keyframe of a world restores a world with the same state hash; an
// enactive body's score.reward is 0 while its reward_sum is the world's.
TEST(Keyframe, RoundTripsTheWorldAndKeepsTheRewardSum) {
  auto world = PaperWorld(2);
  for (int t = 0; t < 40; ++t) {
    const auto e =
        t % 4 == 3 ? world::Experiment::kTurnLeft : world::Experiment::kStep;
    const std::optional<world::Experiment> intents[] = {e, e};
    ASSERT_TRUE(world->Step(intents).ok());
  }
  v1::Keyframe kf;
  FillKeyframe(*world, world->maze().ToText(), std::nullopt, &kf);
  AddBody(*world, 0, "agent-1", Enactive(), &kf);
  AddBody(*world, 1, "agent-2", Scoped(3), &kf);
  EXPECT_EQ(kf.state_hash(), world->StateHash());
  EXPECT_EQ(kf.bodies(0).score().reward(), 0);
  EXPECT_EQ(kf.bodies(0).reward_sum(), world->bodies()[0].score.reward);
  EXPECT_EQ(kf.bodies(1).score().reward(), world->bodies()[1].score.reward);
  EXPECT_EQ(kf.bodies(1).score().agent_id(), "agent-2");

  auto snap = SnapshotOf(kf, "state");
  ASSERT_TRUE(snap.ok()) << snap.status();
  auto restored = world::World::Restore(world->config(), *snap);
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ((*restored)->StateHash(), world->StateHash());
}

TEST(Keyframe, ABadKeyframeIsRefusedNamingTheField) {
  auto world = PaperWorld(1);
  v1::Keyframe kf;
  FillKeyframe(*world, world->maze().ToText(), std::nullopt, &kf);
  AddBody(*world, 0, "agent-1", Enactive(), &kf);
  v1::Keyframe no_heading = kf;
  no_heading.mutable_bodies(0)->set_heading(v1::HEADING_UNSPECIFIED);
  EXPECT_TRUE(absl::StartsWith(
      SnapshotOf(no_heading, "initial_state").status().message(),
      "initial_state.bodies[0].heading: "));
  v1::Keyframe short_rng = kf;
  short_rng.mutable_rng_state()->RemoveLast();
  EXPECT_EQ(SnapshotOf(short_rng, "state").status().message(),
            "state.rng_state has 3 words; the world's RNG state is 4");
}

}  // namespace
}  // namespace umwelt::wire
