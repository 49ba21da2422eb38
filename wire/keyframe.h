// The one conversion between a world's state (world::Snapshot, a World)
// and a v1::Keyframe: live sessions make keyframes of their world, forks
// restore a world from one, and the replay verifier does both.
#ifndef UMWELT_WIRE_KEYFRAME_H_
#define UMWELT_WIRE_KEYFRAME_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "umwelt/v1/world.pb.h"
#include "world/world.h"

namespace umwelt::wire {

// The world's state in `kf`: the tick, each body's cell, heading, active
// flag and score (with reward_sum as the world's sum of its rewards; a
// keyframe older than that field gives score.reward), the food and the
// RNG's words. INVALID_ARGUMENT naming `field` (e.g. "state":
// "state.bodies[2].heading: …", "state.rng_state has 3 words…") for an
// unknown heading or an RNG state of other than 4 words. The bodies' ids
// and specs are the caller's to check.
absl::StatusOr<world::Snapshot> SnapshotOf(const v1::Keyframe& kf,
                                           absl::string_view field);

// The world's part of a keyframe of `world`: tick, `maze_text` (the
// maze's canonical text, World::maze().ToText()), size, food, RNG words,
// and `hash` as state_hash (World::StateHash() when not given). The
// bodies (AddBody), session id and status are the caller's.
void FillKeyframe(const world::World& world, const std::string& maze_text,
                  std::optional<uint64_t> hash, v1::Keyframe* kf);

// Body `index` of `world`, which agent `agent_id` plays with `spec`, added
// to `kf`: its cell, heading, active flag, score (its reward as the body's
// kind receives it, wire/body_kind.h) and the world's reward sum.
void AddBody(const world::World& world, int index, const std::string& agent_id,
             const v1::BodySpec& spec, v1::Keyframe* kf);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_KEYFRAME_H_
