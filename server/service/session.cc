#include "server/service/session.h"

#include <algorithm>
#include <atomic>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "server/service/gate.h"
#include "wire/annotation.h"
#include "wire/body_kind.h"
#include "wire/convert.h"
#include "wire/keyframe.h"
#include "world/check.h"

namespace umwelt::service {
namespace {

// A state that does not hash to its own state_hash would diverge from the
// session it came from at once (a changed keyframe, another maze, or a
// body's reward_sum missing).
absl::Status CheckStateHash(const world::World& world,
                            const v1::Keyframe& state) {
  const uint64_t hash = world.StateHash();
  if (hash == state.state_hash()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat(
      "state.state_hash is %016x, but the state given (with config.maze) "
      "hashes to %016x; give a keyframe as the server or `umwelt fork` made "
      "it, unchanged",
      state.state_hash(), hash));
}

}  // namespace

absl::StatusOr<std::shared_ptr<Session>> Session::Create(
    std::string id, wire::ResolvedConfig config, SessionOptions options,
    Timers* timers, std::unique_ptr<SessionRecorder> recorder) {
  auto world = world::World::Create(config.world);
  if (!world.ok()) return world.status();
  std::shared_ptr<Session> s(new Session(std::move(id), std::move(config),
                                         options, timers, *std::move(world),
                                         std::move(recorder), std::nullopt));
  absl::MutexLock lock(&s->mu_);
  s->feed_.PutKeyframe(s->MakeKeyframe());
  return s;
}

absl::StatusOr<std::shared_ptr<Session>> Session::CreateFromState(
    std::string id, wire::ResolvedConfig config, const v1::Keyframe& state,
    SessionOptions options, Timers* timers,
    std::unique_ptr<SessionRecorder> recorder) {
  size_t active = 0;
  for (int i = 0; i < state.bodies_size(); ++i) {
    const v1::BodyState& b = state.bodies(i);
    const std::string where = absl::StrCat("state.bodies[", i, "]");
    if (b.agent_id() != absl::StrCat("agent-", i + 1)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".agent_id is '", b.agent_id(), "'; body ", i,
                       " must be agent-", i + 1));
    }
    if (b.spec().kind_case() == v1::BodySpec::KIND_NOT_SET) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".spec is empty; give the recorded body spec"));
    }
    if (auto st = wire::ValidateBody(b.spec()); !st.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".spec: ", st.message()));
    }
    active += b.active() ? 1 : 0;
  }
  if (active == 0) {
    return absl::InvalidArgumentError(
        "state has no active body; a forked session needs at least one");
  }
  if (state.bodies_size() > static_cast<int>(config.max_agents)) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "state has ", state.bodies_size(),
        " bodies, more than the session's max_agents=", config.max_agents,
        " (the server's max_agents_per_session unless the config sets it)"));
  }
  auto snap = wire::SnapshotOf(state, "state");
  if (!snap.ok()) return snap.status();
  auto world = world::World::Restore(config.world, *snap);
  if (!world.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("state: ", world.status().message()));
  }
  if (auto st = CheckStateHash(**world, state); !st.ok()) return st;
  std::shared_ptr<Session> s(new Session(std::move(id), std::move(config),
                                         options, timers, *std::move(world),
                                         std::move(recorder), state));
  absl::MutexLock lock(&s->mu_);
  for (int i = 0; i < state.bodies_size(); ++i) {
    const v1::BodyState& b = state.bodies(i);
    Agent& a = s->agents_.emplace_back();
    a.index = i;
    a.id = b.agent_id();
    a.body = b.spec();
    a.active = b.active();
    a.claimed = !b.active();
    s->agent_index_[a.id] = i;
    s->joined_tick_.push_back(state.tick());
  }
  s->feed_.PutKeyframe(s->MakeKeyframe());
  return s;
}

Session::Session(std::string id, wire::ResolvedConfig config,
                 SessionOptions options, Timers* timers,
                 std::unique_ptr<world::World> world,
                 std::unique_ptr<SessionRecorder> recorder,
                 std::optional<v1::Keyframe> initial_state)
    : id_(std::move(id)),
      config_(std::move(config)),
      options_(options),
      timers_(timers),
      maze_text_(world->maze().ToText()),
      watch_token_(config_.config.watch_access() == v1::WATCH_ACCESS_TOKEN
                       ? RandomToken()
                       : std::string()),
      recorder_(std::move(recorder)),
      initial_state_(std::move(initial_state)),
      world_(std::move(world)) {}

Session::~Session() = default;

size_t Session::PendingExperiments() const {
  absl::MutexLock lock(&mu_);
  return pending_;
}

size_t Session::ActiveAgents() const { return active_agents_; }

absl::Status Session::EndedError(absl::string_view what_next) const {
  if (closed_by_server_) {
    return absl::UnavailableError(absl::StrCat(
        "the server is shutting down (session ", id_, " was closed at tick ",
        world_->tick(), "); reconnect to a running server"));
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "session ", id_, " has ended (", wire::EpisodeStatusName(status_),
      " at tick ", world_->tick(), "); ", what_next));
}

absl::StatusOr<Session::Agent*> Session::PlaceBody(const v1::BodySpec& body) {
  if (wire::EpisodeEnded(status_)) {
    return EndedError("create a new one");
  }
  // A forked session's bodies are taken over first, by spec.
  std::string waiting;
  for (auto& other : agents_) {
    if (other.claimed) continue;
    if (wire::SameBody(other.body, body)) {
      other.body = body;  // with the joining agent's choice of percept form
      return &other;
    }
    absl::StrAppend(&waiting, waiting.empty() ? "" : ", ", other.id, " (",
                    wire::BodyName(other.body), ")");
  }
  if (!waiting.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("forked session ", id_, " waits for agents to take over ",
                     waiting, "; join with one of those bodies"));
  }
  if (agents_.size() >= config_.max_agents) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "session ", id_, " already had its max_agents=", config_.max_agents,
        " agents join"));
  }
  auto index = world_->AddAgent();
  if (!index.ok()) return index.status();
  Agent& a = agents_.emplace_back();
  a.index = *index;
  a.id = absl::StrCat("agent-", *index + 1);
  a.body = body;
  agent_index_[a.id] = a.index;
  joined_tick_.push_back(world_->tick());
  auto entry = std::make_shared<v1::RecordingEntry>();
  *entry->mutable_joined()->mutable_agent() =
      RecordedAgentOf(a, world_->tick());
  Record(std::move(entry));
  return &a;
}

absl::StatusOr<v1::JoinResponse> Session::Join(const v1::JoinRequest& req) {
  if (req.name().size() > 200) {
    return absl::InvalidArgumentError(absl::StrCat(
        "name has ", req.name().size(), " characters; at most 200"));
  }
  if (auto s = wire::ValidateBody(req.body()); !s.ok()) return s;
  v1::BodySpec body = req.body();
  if (body.kind_case() == v1::BodySpec::KIND_NOT_SET) {
    body.mutable_enactive();
  }
  Wakes wakes;
  v1::JoinResponse resp;
  {
    absl::MutexLock lock(&mu_);
    auto placed = PlaceBody(body);
    if (!placed.ok()) return placed.status();
    Agent& a = **placed;
    a.token = RandomToken();
    a.name = req.name();
    a.claimed = true;  // a new body, or a forked session's unclaimed one
    ++active_agents_;
    JoinResponseOf(a, &resp);
    if (status_ == v1::EPISODE_STATUS_WAITING &&
        ActiveAgents() >= config_.agents) {
      Start(wakes);
    } else if (status_ == v1::EPISODE_STATUS_RUNNING) {
      ArmTimer();
    }
    resp.set_status(status_);
  }
  Completions none;
  Finish(none, wakes);
  return resp;
}

absl::StatusOr<Session::Agent*> Session::Authenticate(
    const std::string& agent_id, const std::string& token) {
  auto it = agent_index_.find(agent_id);
  if (it == agent_index_.end()) {
    return absl::NotFoundError(
        absl::StrCat("session ", id_, " has no agent '", agent_id, "'"));
  }
  Agent& a = agents_[it->second];
  if (token.empty()) {
    return absl::UnauthenticatedError(absl::StrCat(
        "no agent token for ", agent_id, "; send the token Join returned"));
  }
  if (!SecretEquals(token, a.token)) {
    return absl::UnauthenticatedError(
        absl::StrCat("wrong agent token for ", agent_id));
  }
  return &a;
}

absl::StatusOr<v1::AgentScore> Session::Leave(const std::string& agent_id,
                                              const std::string& token) {
  Completions done;
  Wakes wakes;
  v1::AgentScore score;
  {
    absl::MutexLock lock(&mu_);
    auto agent = Authenticate(agent_id, token);
    if (!agent.ok()) return agent.status();
    if (closed_by_server_) return EndedError("");
    Agent& a = **agent;
    if (!a.active) {
      return absl::FailedPreconditionError(
          absl::StrCat(agent_id, " has already left session ", id_));
    }
    if (a.pending) {
      a.pending.reset();
      --pending_;
      for (auto& w : a.waiters) {
        done.emplace_back(
            std::move(w),
            absl::FailedPreconditionError(absl::StrCat(
                agent_id, " left before tick ", world_->tick(), " resolved")));
      }
      a.waiters.clear();
    }
    a.active = false;
    --active_agents_;
    if (auto s = world_->RemoveAgent(a.index); !s.ok()) return s;
    auto entry = std::make_shared<v1::RecordingEntry>();
    entry->mutable_left()->set_agent_id(a.id);
    entry->mutable_left()->set_tick(world_->tick());
    Record(std::move(entry));
    ScoreToProto(a, world_->bodies()[a.index].score, &score);
    // The others may have been waiting only for this agent.
    MaybeResolve(done, wakes);
  }
  Finish(done, wakes);
  return score;
}

void Session::Submit(const v1::Experiment& e, ResultCallback done_cb) {
  const v1::Experiment* const one = &e;
  SubmitAll({&one, 1}, [&](size_t) { return std::move(done_cb); });
}

void Session::SubmitAll(absl::Span<const v1::Experiment* const> experiments,
                        absl::FunctionRef<ResultCallback(size_t)> make_done) {
  Completions done;
  Wakes wakes;
  {
    absl::MutexLock lock(&mu_);
    for (size_t k = 0; k < experiments.size(); ++k) {
      SubmitLocked(*experiments[k], make_done(k), done, wakes);
    }
  }
  Finish(done, wakes);
}

void Session::SubmitLocked(const v1::Experiment& e, ResultCallback done_cb,
                           Completions& done, Wakes& wakes) {
  auto fail = [&](absl::Status s) { done.emplace_back(std::move(done_cb), s); };
  auto agent = Authenticate(e.agent_id(), e.agent_token());
  if (!agent.ok()) {
    fail(agent.status());
  } else if (Agent& a = **agent; !a.active) {
    fail(absl::FailedPreconditionError(
        absl::StrCat(a.id, " has left session ", id_)));
  } else if (a.last_result && e.seq() == a.last_seq &&
             e.tick() == a.last_result->tick()) {
    // A repeat (for example after a reconnect): answered, not re-applied.
    done.emplace_back(std::move(done_cb), a.last_result);
  } else if (wire::EpisodeEnded(status_)) {
    fail(EndedError("no more experiments are accepted"));
  } else if (e.tick() != world_->tick()) {
    fail(absl::FailedPreconditionError(absl::StrCat(
        "experiment for tick ", e.tick(), " but the open tick of session ", id_,
        " is ", world_->tick(),
        e.tick() < world_->tick() ? " (that tick is already resolved)"
                                  : " (that tick is not open yet)")));
  } else if (a.pending) {
    if (a.pending->seq == e.seq()) {
      a.waiters.push_back(std::move(done_cb));
    } else {
      fail(absl::FailedPreconditionError(
          absl::StrCat(a.id, " already sent experiment seq=", a.pending->seq,
                       " for tick ", e.tick(), "; one experiment per tick")));
    }
  } else if (a.last_result && e.seq() <= a.last_seq) {
    fail(absl::FailedPreconditionError(
        absl::StrCat("seq ", e.seq(), " of ", a.id,
                     " is not greater than its last seq ", a.last_seq)));
  } else if (auto type = wire::FromProto(e.experiment()); !type.ok()) {
    fail(type.status());
  } else if (absl::Status s = CheckAnnotation(e); !s.ok()) {
    fail(std::move(s));
  } else {
    a.pending = Agent::Pending{e.seq(), *type, {}};
    if (e.has_annotation()) {
      (void)e.annotation().SerializeToString(&a.pending->annotation);
    }
    a.waiters.push_back(std::move(done_cb));
    ++pending_;
    MaybeResolve(done, wakes);
  }
}

absl::Status Session::CheckAnnotation(const v1::Experiment& e) const {
  if (!e.has_annotation()) return absl::OkStatus();
  return wire::ValidateAnnotation(e.annotation(),
                                  options_.max_annotation_bytes);
}

void Session::MaybeResolve(Completions& done, Wakes& wakes) {
  if (status_ != v1::EPISODE_STATUS_RUNNING ||
      config_.clock != v1::CLOCK_MODE_LOCKSTEP) {
    return;
  }
  const size_t active = ActiveAgents();
  UMWELT_DCHECK(pending_ <= agents_.size());
  if (active > 0 && pending_ >= active) Resolve(done, wakes);
}

void Session::Start(Wakes& wakes) {
  status_ = v1::EPISODE_STATUS_RUNNING;
  start_tick_ = world_->tick();
  auto kf = MakeKeyframe();
  feed_.PutKeyframe(kf);
  BeginRecording();
  Record(kf);
  feed_.Publish(kf, wakes);
  ArmTimer();
}

void Session::ArmTimer() {
  const absl::Duration wait = absl::Milliseconds(
      config_.clock == v1::CLOCK_MODE_LOCKSTEP ? config_.deadline_ms
                                               : config_.period_ms);
  deadline_ = absl::Now() + wait;
  if (timer_armed_) return;  // OnTimer re-arms for the newer deadline
  timer_armed_ = true;
  std::weak_ptr<Session> weak = weak_from_this();
  timers_->At(deadline_, [weak] {
    if (auto s = weak.lock()) s->OnTimer();
  });
}

void Session::OnTimer() {
  Completions done;
  Wakes wakes;
  {
    absl::MutexLock lock(&mu_);
    timer_armed_ = false;
    if (status_ != v1::EPISODE_STATUS_RUNNING) return;
    if (absl::Now() < deadline_) {
      // The tick this timer was for has resolved; wait for the open one.
      timer_armed_ = true;
      std::weak_ptr<Session> weak = weak_from_this();
      timers_->At(deadline_, [weak] {
        if (auto s = weak.lock()) s->OnTimer();
      });
      return;
    }
    // A lockstep session without agents pauses until one joins.
    if (config_.clock == v1::CLOCK_MODE_LOCKSTEP && ActiveAgents() == 0) {
      return;
    }
    Resolve(done, wakes);
  }
  Finish(done, wakes);
}

void Session::RecordInputs(uint64_t tick) {
  if (!recorder_) return;
  auto entry = std::make_shared<v1::RecordingEntry>();
  auto* inputs = entry->mutable_inputs();
  inputs->set_tick(tick);
  for (const Agent& a : agents_) {
    if (!a.active) continue;
    auto* in = inputs->add_inputs();
    in->set_agent_id(a.id);
    if (a.pending) {
      in->set_experiment(wire::ToProto(a.pending->experiment));
      in->set_seq(a.pending->seq);
    }
  }
  Record(std::move(entry));
}

void Session::FillResults(const world::TickReport& report,
                          v1::EpisodeStatus after, ResolvedTick& record,
                          Completions& done) {
  record.active.clear();
  record.scores.clear();
  record.annotations.clear();
  done.reserve(done.size() + pending_);
  for (size_t i = 0; i < agents_.size(); ++i) {
    Agent& a = agents_[i];
    record.active.push_back(a.active);
    record.scores.push_back(world_->bodies()[i].score);
    if (!a.active) continue;
    const world::Outcome& o = report.outcomes[i];
    a.lagging = o.idle;
    if (!a.pending) continue;
    // The last result is refilled in place when no completion still holds
    // it (the acquire fence orders the holder's reads before our writes),
    // so a steady stream of ticks allocates nothing here. Every field below
    // is overwritten (an agent's body never changes kind) or, the ids, the
    // same, so it is not cleared first: that would free its percept.
    if (a.last_result && a.last_result.use_count() == 1) {
      std::atomic_thread_fence(std::memory_order_acquire);
    } else {
      a.last_result = std::make_shared<v1::Result>();
      a.last_result->set_session_id(id_);
      a.last_result->set_agent_id(a.id);
    }
    v1::Result& r = *a.last_result;
    r.set_tick(report.tick);
    r.set_seq(a.pending->seq);
    wire::FillResult(*world_, a.index, a.body, o, &r);
    r.set_status(after);
    if (!a.pending->annotation.empty()) {
      record.annotations.resize(agents_.size());
      record.annotations[i] = std::move(a.pending->annotation);
    }
    a.last_seq = a.pending->seq;
    a.pending.reset();
    for (auto& w : a.waiters) done.emplace_back(std::move(w), a.last_result);
    a.waiters.clear();
  }
  pending_ = 0;
}

void Session::PublishKeyframe(std::optional<uint64_t> hash, Wakes& wakes) {
  auto kf = MakeKeyframe(hash);
  feed_.PutKeyframe(kf);
  Record(kf);
  feed_.Publish(kf, wakes);
}

void Session::Resolve(Completions& done, Wakes& wakes) {
  std::vector<std::optional<world::Experiment>>& intents = intents_;
  intents.assign(agents_.size(), std::nullopt);
  for (size_t i = 0; i < agents_.size(); ++i) {
    const Agent& a = agents_[i];
    if (a.active && a.pending) intents[i] = a.pending->experiment;
  }
  const uint64_t t = world_->tick();
  RecordInputs(t);
  // What no watcher, recording or late watcher will see is not published,
  // and what only a late watcher may see is not hashed (the history works
  // its hashes out when asked).
  const bool hashed = recorder_ || feed_.has_watchers();
  const bool observed = hashed || feed_.keeps_history();
  auto report = world_->Step(intents, hashed);
  if (!report.ok()) {
    End(v1::EPISODE_STATUS_CLOSED,
        absl::StrCat("internal error at tick ", t, ": ",
                     report.status().message()),
        done, wakes);
    return;
  }
  const bool ended = report->ended;
  const std::optional<uint64_t> hash =
      hashed ? std::optional<uint64_t>(report->state_hash) : std::nullopt;
  const v1::EpisodeStatus after =
      ended ? v1::EPISODE_STATUS_TRUNCATED : v1::EPISODE_STATUS_RUNNING;
  ResolvedTick& record = feed_.NewRecord();
  FillResults(*report, after, record, done);
  record.report = *std::move(report);
  record.status = after;
  const world::Maze& maze = world_->maze();
  feed_.Hold({.maze_fingerprint = maze.Fingerprint(),
              .width = maze.width(),
              .height = maze.height(),
              .rng = world_->rng().state(),
              .food = [this]() ABSL_NO_THREAD_SAFETY_ANALYSIS {
                return world_->Food();
              }});
  // Tick messages are made only for those who watch; late watchers get
  // theirs made from the history.
  if (feed_.has_watchers() || recorder_) {
    auto tick = TickProto(record);
    Record(tick);
    feed_.Publish(std::move(tick), wakes);
  }
  if (ended) {
    status_ = after;
    PublishKeyframe(hash, wakes);
    End(after,
        absl::StrCat("tick limit ", world_->config().tick_limit, " reached"),
        done, wakes);
    return;
  }
  if (observed && world_->tick() % config_.keyframe_interval == 0) {
    PublishKeyframe(hash, wakes);
  }
  ArmTimer();
}

void Session::End(v1::EpisodeStatus status, absl::string_view why,
                  Completions& done, Wakes& wakes, bool server_stopping) {
  status_ = status;
  closed_by_server_ = server_stopping;
  ended_at_ = absl::Now();
  for (auto& a : agents_) {
    if (!a.pending) continue;
    a.pending.reset();
    for (auto& w : a.waiters) {
      const std::string message =
          absl::StrCat("session ", id_, " ended before tick ", world_->tick(),
                       " resolved: ", why);
      done.emplace_back(std::move(w),
                        server_stopping
                            ? absl::UnavailableError(message)
                            : absl::FailedPreconditionError(message));
    }
    a.waiters.clear();
  }
  pending_ = 0;
  auto end = std::make_shared<v1::StreamEnd>();
  end->set_reason(server_stopping ? v1::StreamEnd::REASON_SERVER_STOPPING
                                  : v1::StreamEnd::REASON_SESSION_ENDED);
  end->set_message(absl::StrCat("session ", id_, " ended (",
                                wire::EpisodeStatusName(status), " at tick ",
                                world_->tick(), "): ", why));
  BeginRecording();
  auto entry = std::make_shared<v1::RecordingEntry>();
  entry->mutable_end()->set_status(status);
  entry->mutable_end()->set_tick(world_->tick());
  entry->mutable_end()->set_message(std::string(why));
  Record(std::move(entry));
  feed_.End(std::move(end), wakes);
}

void Session::Close(absl::string_view why, bool server_stopping) {
  Completions done;
  Wakes wakes;
  {
    absl::MutexLock lock(&mu_);
    if (wire::EpisodeEnded(status_)) return;
    End(v1::EPISODE_STATUS_CLOSED, why, done, wakes, server_stopping);
  }
  Finish(done, wakes);
}

absl::StatusOr<std::shared_ptr<Watcher>> Session::Watch(
    std::optional<uint64_t> from_tick, std::function<void()> wake) {
  absl::MutexLock lock(&mu_);
  TickFeed::Source source;
  source.session_id = id_;
  source.tick = world_->tick();
  source.max_watchers = config_.max_watchers;
  source.keyframe = [this]() ABSL_NO_THREAD_SAFETY_ANALYSIS {
    return MakeKeyframe();
  };
  source.tick_of = [this](const ResolvedTick& r)
                       ABSL_NO_THREAD_SAFETY_ANALYSIS { return TickProto(r); };
  return feed_.Watch(from_tick, source, std::move(wake));
}

bool Session::ended() const {
  absl::MutexLock lock(&mu_);
  return wire::EpisodeEnded(status_);
}

absl::Time Session::ended_at() const {
  absl::MutexLock lock(&mu_);
  return ended_at_;
}

void Session::Finish(Completions& done, Wakes& wakes) {
  for (auto& [cb, result] : done) {
    if (result.ok()) {
      cb(result->get());
    } else {
      cb(result.status());
    }
  }
  for (auto& w : wakes) w();
}

}  // namespace umwelt::service
