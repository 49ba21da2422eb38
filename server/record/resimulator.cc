#include "server/record/resimulator.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "wire/config.h"
#include "wire/convert.h"
#include "wire/keyframe.h"

namespace umwelt::record {
namespace {

// The recording server's limits may exceed the defaults; re-simulation
// accepts whatever a server can be configured to allow.
wire::Limits WideLimits() {
  wire::Limits l;
  l.max_agents_per_session = 1 << 20;
  l.max_watchers_per_session = 1 << 20;
  l.maze.max_side = 1 << 16;
  l.maze.max_cells = int64_t{1} << 28;
  l.max_tick_limit = uint64_t{1} << 40;
  return l;
}

std::string Hex(uint64_t v) { return absl::StrFormat("%016x", v); }

}  // namespace

absl::StatusOr<std::unique_ptr<Resimulator>> Resimulator::Create(
    const v1::RecordingHeader& header) {
  if (!header.config().has_seed()) {
    return absl::InvalidArgumentError(
        "the recording's config has no seed; it cannot be re-simulated");
  }
  auto resolved = wire::Resolve(header.config(), WideLimits(), 0);
  if (!resolved.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the recording's config does not resolve: ",
                     resolved.status().message()));
  }
  std::unique_ptr<Resimulator> r(new Resimulator());
  if (!header.has_initial_state()) {
    auto world = world::World::Create(resolved->world);
    if (!world.ok()) return world.status();
    r->world_ = *std::move(world);
    return r;
  }
  const v1::Keyframe& state = header.initial_state();
  auto snap = wire::SnapshotOf(state, "initial_state");
  if (!snap.ok()) return snap.status();
  for (const v1::BodyState& b : state.bodies()) {
    r->agents_.push_back({b.agent_id(), b.spec()});
  }
  auto world = world::World::Restore(resolved->world, *snap);
  if (!world.ok()) return world.status();
  r->world_ = *std::move(world);
  return r;
}

absl::StatusOr<int> Resimulator::Find(const std::string& agent_id) const {
  for (size_t i = 0; i < agents_.size(); ++i) {
    if (agents_[i].id == agent_id) return static_cast<int>(i);
  }
  return absl::DataLossError(
      absl::StrCat("the recording names agent '", agent_id,
                   "', which has not joined at tick ", world_->tick()));
}

absl::Status Resimulator::Apply(const v1::RecordingEntry& entry) {
  switch (entry.entry_case()) {
    case v1::RecordingEntry::kJoined:
      return ApplyJoined(entry.joined().agent());
    case v1::RecordingEntry::kLeft:
      return ApplyLeft(entry.left().agent_id());
    case v1::RecordingEntry::kInputs:
      return ApplyInputs(entry.inputs());
    case v1::RecordingEntry::kTick:
      return ApplyTick(entry.tick());
    case v1::RecordingEntry::kKeyframe:
      return ApplyKeyframe(entry.keyframe());
    case v1::RecordingEntry::kEnd:
      return absl::OkStatus();
    case v1::RecordingEntry::ENTRY_NOT_SET:
      break;
  }
  return absl::DataLossError("an empty recording entry");
}

absl::Status Resimulator::ApplyJoined(const v1::RecordedAgent& a) {
  const uint64_t t = world_->tick();
  const std::string expected = absl::StrCat("agent-", agents_.size() + 1);
  if (a.agent_id() != expected) {
    return absl::DataLossError(absl::StrCat("tick ", t, ": agent '",
                                            a.agent_id(), "' joined where ",
                                            expected, " was next"));
  }
  auto index = world_->AddAgent();
  if (!index.ok()) {
    return absl::DataLossError(absl::StrCat(
        "tick ", t, ": ", a.agent_id(),
        " cannot join the re-simulated world: ", index.status().message()));
  }
  agents_.push_back({a.agent_id(), a.body()});
  intents_.resize(agents_.size());
  return absl::OkStatus();
}

absl::Status Resimulator::ApplyLeft(const std::string& agent_id) {
  auto i = Find(agent_id);
  if (!i.ok()) return i.status();
  if (auto s = world_->RemoveAgent(*i); !s.ok()) {
    return absl::DataLossError(absl::StrCat("tick ", world_->tick(), ": ",
                                            agent_id,
                                            " cannot leave: ", s.message()));
  }
  return absl::OkStatus();
}

absl::Status Resimulator::ApplyInputs(const v1::TickInputs& in) {
  const uint64_t t = world_->tick();
  if (in.tick() != t || inputs_tick_) {
    return absl::DataLossError(
        absl::StrCat("input log for tick ", in.tick(),
                     " where the re-simulated world is at tick ", t,
                     inputs_tick_ ? " and already holds its inputs" : ""));
  }
  intents_.assign(agents_.size(), std::nullopt);
  for (const auto& input : in.inputs()) {
    auto i = Find(input.agent_id());
    if (!i.ok()) return i.status();
    if (input.experiment() == v1::EXPERIMENT_TYPE_UNSPECIFIED) continue;
    auto e = wire::FromProto(input.experiment());
    if (!e.ok()) {
      return absl::DataLossError(absl::StrCat(
          "tick ", t, ", ", input.agent_id(), ": ", e.status().message()));
    }
    intents_[*i] = *e;
  }
  inputs_tick_ = t;
  return absl::OkStatus();
}

absl::Status Resimulator::ApplyTick(const v1::Tick& tick) {
  const uint64_t t = world_->tick();
  if (tick.tick() != t || !inputs_tick_) {
    return absl::DataLossError(absl::StrCat(
        "tick ", tick.tick(), " where the re-simulated world is at tick ", t,
        inputs_tick_ ? "" : " without its input log"));
  }
  intents_.resize(agents_.size());
  auto report = world_->Step(intents_);
  if (!report.ok()) {
    return absl::DataLossError(absl::StrCat(
        "tick ", t, " cannot be re-simulated: ", report.status().message()));
  }
  inputs_tick_.reset();
  ++ticks_checked_;
  if (!divergence_ && report->state_hash != tick.state_hash()) {
    divergence_ =
        Divergence{t, absl::StrCat("tick ", t, ": recorded state hash ",
                                   Hex(tick.state_hash()), ", re-simulated ",
                                   Hex(report->state_hash))};
  }
  return absl::OkStatus();
}

absl::Status Resimulator::ApplyKeyframe(const v1::Keyframe& kf) {
  const uint64_t t = world_->tick();
  if (kf.tick() != t) {
    return absl::DataLossError(
        absl::StrCat("a keyframe of tick ", kf.tick(),
                     " where the re-simulated world is at tick ", t));
  }
  const uint64_t hash = world_->StateHash();
  if (!divergence_ && hash != kf.state_hash()) {
    divergence_ = Divergence{
        t == 0 ? 0 : t - 1,
        absl::StrCat("the keyframe of tick ", t, ": recorded state hash ",
                     Hex(kf.state_hash()), ", re-simulated ", Hex(hash))};
  }
  return absl::OkStatus();
}

v1::Keyframe Resimulator::State() const {
  v1::Keyframe kf;
  wire::FillKeyframe(*world_, world_->maze().ToText(), std::nullopt, &kf);
  for (size_t i = 0; i < agents_.size(); ++i) {
    wire::AddBody(*world_, static_cast<int>(i), agents_[i].id, agents_[i].body,
                  &kf);
  }
  kf.set_status(v1::EPISODE_STATUS_RUNNING);
  return kf;
}

}  // namespace umwelt::record
