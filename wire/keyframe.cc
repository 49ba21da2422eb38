#include "wire/keyframe.h"

#include "absl/strings/str_cat.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

namespace umwelt::wire {

absl::StatusOr<world::Snapshot> SnapshotOf(const v1::Keyframe& kf,
                                           absl::string_view field) {
  world::Snapshot snap;
  snap.tick = kf.tick();
  for (int i = 0; i < kf.bodies_size(); ++i) {
    const v1::BodyState& b = kf.bodies(i);
    auto heading = FromProto(b.heading());
    if (!heading.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ".bodies[", i, "].heading: ", heading.status().message()));
    }
    world::Body body;
    body.cell = FromProto(b.position());
    body.heading = *heading;
    body.active = b.active();
    body.score = {b.score().food(), b.score().bumps(), b.score().steps(),
                  b.score().idles(),
                  b.has_reward_sum() ? b.reward_sum() : b.score().reward()};
    snap.bodies.push_back(body);
  }
  for (const auto& p : kf.food()) snap.food.push_back(FromProto(p));
  if (kf.rng_state_size() != 4) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".rng_state has ", kf.rng_state_size(),
                     " words; the world's RNG state is 4"));
  }
  for (int i = 0; i < 4; ++i) snap.rng[i] = kf.rng_state(i);
  return snap;
}

void FillKeyframe(const world::World& world, const std::string& maze_text,
                  std::optional<uint64_t> hash, v1::Keyframe* kf) {
  kf->set_tick(world.tick());
  kf->set_maze_text(maze_text);
  kf->set_width(static_cast<uint32_t>(world.maze().width()));
  kf->set_height(static_cast<uint32_t>(world.maze().height()));
  for (const auto& c : world.Food()) *kf->add_food() = ToProto(c);
  for (uint64_t w : world.rng().state()) kf->add_rng_state(w);
  kf->set_state_hash(hash ? *hash : world.StateHash());
}

void AddBody(const world::World& world, int index, const std::string& agent_id,
             const v1::BodySpec& spec, v1::Keyframe* kf) {
  const world::Body& b = world.bodies()[static_cast<size_t>(index)];
  v1::BodyState* bs = kf->add_bodies();
  bs->set_agent_id(agent_id);
  *bs->mutable_position() = ToProto(b.cell);
  bs->set_heading(ToProto(b.heading));
  bs->mutable_score()->set_agent_id(agent_id);
  ToProto(b.score, bs->mutable_score());
  ApplyRewardRule(spec, bs->mutable_score());
  bs->set_reward_sum(b.score.reward);  // the hash covers it for every body
  bs->set_active(b.active);
  *bs->mutable_spec() = spec;
}

}  // namespace umwelt::wire
