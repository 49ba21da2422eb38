// Re-simulates a recorded session with the world core, from its header
// and its input log, checking every recorded state hash: the heart of
// `umwelt verify`, and of `umwelt fork` (the state at any tick).
//
//   auto sim = Resimulator::Create(reader->header());
//   while (reader->Next(&entry)) {
//     if (auto s = (*sim)->Apply(entry); !s.ok()) return s;
//     if ((*sim)->divergence()) break;
//   }
//
// Not thread-safe. Owns its world.
#ifndef UMWELT_SERVER_RECORD_RESIMULATOR_H_
#define UMWELT_SERVER_RECORD_RESIMULATOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "umwelt/v1/recording.pb.h"
#include "world/world.h"

namespace umwelt::record {

class Resimulator {
 public:
  // The first state: S_0 from the header's config, or the header's
  // initial_state for a forked session. INVALID_ARGUMENT when the config
  // does not resolve (for example a maze this build does not know) or the
  // initial state does not fit it.
  static absl::StatusOr<std::unique_ptr<Resimulator>> Create(
      const v1::RecordingHeader& header);

  // Applies the next entry: joins and leaves change the bodies, TickInputs
  // are held for their tick, a Tick steps the world and compares state
  // hashes, a Keyframe compares its hash with the state. A hash that
  // differs sets divergence() (the first one only) and is not an error.
  // DATA_LOSS for entries that do not fit the recording so far (inputs for
  // another tick, a tick without its inputs, an unknown agent).
  absl::Status Apply(const v1::RecordingEntry& entry);

  struct Divergence {
    uint64_t tick = 0;
    std::string what;
  };
  const std::optional<Divergence>& divergence() const { return divergence_; }

  // The open tick of the re-simulated world.
  uint64_t tick() const { return world_->tick(); }
  // Ticks stepped and compared so far.
  uint64_t ticks_checked() const { return ticks_checked_; }
  const world::World& world() const { return *world_; }

  // The current state as ForkSessionRequest.state wants it, as a live
  // keyframe has it: bodies agent-1, agent-2, … with their specs, scores
  // (reward 0 for enactive bodies) and reward_sum, the world's own sum for
  // every body (the state hash covers it).
  v1::Keyframe State() const;

 private:
  struct Agent {
    std::string id;
    v1::BodySpec body;
  };
  Resimulator() = default;
  absl::StatusOr<int> Find(const std::string& agent_id) const;
  // Apply, by kind of entry.
  absl::Status ApplyJoined(const v1::RecordedAgent& agent);
  absl::Status ApplyLeft(const std::string& agent_id);
  absl::Status ApplyInputs(const v1::TickInputs& inputs);
  absl::Status ApplyTick(const v1::Tick& tick);
  absl::Status ApplyKeyframe(const v1::Keyframe& keyframe);

  std::unique_ptr<world::World> world_;
  std::vector<Agent> agents_;
  std::optional<uint64_t> inputs_tick_;
  std::vector<std::optional<world::Experiment>> intents_;
  std::optional<Divergence> divergence_;
  uint64_t ticks_checked_ = 0;
};

}  // namespace umwelt::record

#endif  // UMWELT_SERVER_RECORD_RESIMULATOR_H_
