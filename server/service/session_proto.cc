// The messages a session makes of its state: keyframes, tick messages,
// scores, its SessionInfo and its recording's header.
#include "server/service/session.h"
#include "umwelt/version.h"
#include "wire/body_kind.h"
#include "wire/convert.h"
#include "wire/keyframe.h"

namespace umwelt::service {

v1::RecordedAgent Session::RecordedAgentOf(const Agent& a, uint64_t tick) {
  v1::RecordedAgent r;
  r.set_agent_id(a.id);
  r.set_name(a.name);
  *r.mutable_body() = a.body;
  r.set_joined_tick(tick);
  return r;
}

void Session::BeginRecording() {
  if (!recorder_ || recording_begun_) return;
  recording_begun_ = true;
  v1::RecordingHeader h;
  h.set_server_version(kVersion);
  h.set_protocol(kProtocol);
  h.set_protocol_revision(kProtocolRevision);
  h.set_session_id(id_);
  *h.mutable_config() = config_.config;
  for (size_t i = 0; i < agents_.size(); ++i) {
    *h.add_agents() = RecordedAgentOf(agents_[i], joined_tick_[i]);
  }
  h.set_created_unix_s(absl::ToUnixSeconds(created_));
  if (initial_state_) *h.mutable_initial_state() = *initial_state_;
  h.set_start_tick(initial_state_ ? initial_state_->tick() : 0);
  recorder_->Begin(std::move(h));
}

void Session::ScoreToProto(const Agent& agent, const world::Score& score,
                           v1::AgentScore* out) {
  out->set_agent_id(agent.id);
  wire::ToProto(score, out);
  wire::ApplyRewardRule(agent.body, out);
}

std::shared_ptr<const v1::Keyframe> Session::MakeKeyframe(
    std::optional<uint64_t> hash) const {
  auto kf = std::make_shared<v1::Keyframe>();
  kf->set_session_id(id_);
  wire::FillKeyframe(*world_, maze_text_, hash, kf.get());
  for (const auto& a : agents_) {
    wire::AddBody(*world_, a.index, a.id, a.body, kf.get());
  }
  kf->set_status(status_);
  return kf;
}

std::shared_ptr<const v1::Tick> Session::TickProto(
    const ResolvedTick& record) const {
  auto tick = std::make_shared<v1::Tick>();
  tick->set_session_id(id_);
  tick->set_tick(record.report.tick);
  for (size_t i = 0; i < record.active.size(); ++i) {
    if (!record.active[i]) continue;
    const Agent& a = agents_[i];
    const world::Outcome& o = record.report.outcomes[i];
    auto* ev = tick->add_events();
    ev->set_agent_id(a.id);
    ev->set_idle(o.idle);
    if (!o.idle) {
      ev->set_experiment(wire::ToProto(o.experiment));
      ev->set_success(o.success);
      if (wire::ReceivesReward(a.body)) ev->set_reward(o.reward);
    }
    ev->set_ate_food(o.ate_food);
    *ev->mutable_position() = wire::ToProto(o.cell);
    ev->set_heading(wire::ToProto(o.heading));
    ev->set_order(o.order);
    if (i < record.annotations.size() && !record.annotations[i].empty()) {
      // Checked when it arrived; a copy that does not parse is left out.
      (void)ev->mutable_annotation()->ParseFromString(record.annotations[i]);
    }
    auto* score = tick->add_scores();
    ScoreToProto(a, record.scores[i], score);
  }
  for (const auto& c : record.report.food_eaten) {
    *tick->add_food_eaten() = wire::ToProto(c);
  }
  for (const auto& c : record.report.food_added) {
    *tick->add_food_added() = wire::ToProto(c);
  }
  tick->set_state_hash(record.report.state_hash);
  tick->set_status(record.status);
  return tick;
}

v1::SessionInfo Session::Info() const {
  v1::SessionInfo info;
  FillInfo(&info, /*with_config=*/true);
  return info;
}

void Session::FillInfo(v1::SessionInfo* out, bool with_config) const {
  absl::MutexLock lock(&mu_);
  v1::SessionInfo& info = *out;
  info.set_session_id(id_);
  if (with_config) *info.mutable_config() = config_.config;
  info.set_status(status_);
  info.set_tick(world_->tick());
  info.set_food_placed(world_->food_placed());
  for (const auto& a : agents_) {
    auto* ai = info.add_agents();
    ai->set_agent_id(a.id);
    ai->set_name(a.name);
    *ai->mutable_body() = a.body;
    ScoreToProto(a, world_->bodies()[a.index].score, ai->mutable_score());
    ai->set_active(a.active);
    ai->set_lagging(a.lagging);
  }
  info.set_watchers(feed_.watcher_count());
  info.set_width(static_cast<uint32_t>(world_->maze().width()));
  info.set_height(static_cast<uint32_t>(world_->maze().height()));
  info.set_created_unix_s(absl::ToUnixSeconds(created_));
  if (recorder_) {
    *info.mutable_recording() = recorder_->Status();
  } else {
    info.mutable_recording()->set_state(v1::RecordingStatus::STATE_OFF);
  }
}

void Session::JoinResponseOf(const Agent& a, v1::JoinResponse* resp) const {
  resp->set_session_id(id_);
  resp->set_agent_id(a.id);
  resp->set_agent_token(a.token);
  wire::DescribeBody(*world_, a.index, a.body, resp);
  resp->set_next_tick(world_->tick());
  resp->set_tick_limit(world_->config().tick_limit);
}

}  // namespace umwelt::service
