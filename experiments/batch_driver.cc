#include "experiments/batch_driver.h"

#include <algorithm>
#include <deque>
#include <optional>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "agents/harness/experiment_stream.h"
#include "agents/harness/policy.h"
#include "experiments/agent_kinds.h"
#include "google/protobuf/arena.h"
#include "spdlog/spdlog.h"
#include "wire/convert.h"

namespace umwelt::experiments {
namespace {

// Resumption after a broken stream, as the agent harness does it.
constexpr int kMaxAttempts = 8;
constexpr absl::Duration kFirstBackoff = absl::Milliseconds(100);
constexpr absl::Duration kMaxBackoff = absl::Seconds(5);
constexpr absl::Duration kGiveUpAfter = absl::Seconds(60);

// Lanes whose food is due in one round from which one ListSessions (of
// their sessions only, without configs) serves them all instead of a
// GetSession each.
constexpr size_t kListSessionsFrom = 8;

// A group's response arena's first block, reused every round, per lane: a
// round of 256 RL trials that see the whole paper maze reads about 1.5 MB
// of messages.
constexpr size_t kArenaBlockPerLane = 8 << 10;
constexpr size_t kMaxArenaBlock = 4 << 20;

google::protobuf::ArenaOptions ArenaOn(char* block, size_t size) {
  google::protobuf::ArenaOptions o;
  o.initial_block = block;
  o.initial_block_size = size;
  o.start_block_size = 64 << 10;
  o.max_block_size = 1 << 20;
  return o;
}

}  // namespace

// One trial in flight.
struct BatchDriver::Lane {
  const Trial* trial = nullptr;  // null: the lane is free
  std::unique_ptr<harness::Policy> policy;
  std::string session;
  std::string agent_id;
  std::string token;
  uint64_t tick = 0;  // of the experiment to send
  uint64_t seq = 0;
  world::Experiment experiment = world::Experiment::kStep;
  std::optional<Meter> meter;
  // The agent's Results say when it eats (a scoped body's reward for food
  // differs from a free cell's); otherwise the server counts its food.
  bool results_tell_food = false;
  uint64_t food_counted = 0;  // the body's food at the last window end
  // This round: the window that just ended (its last tick) awaits the
  // server's food count; the trial ended.
  std::optional<uint64_t> count_food_at;
  bool ended = false;
  absl::Time start;
  absl::Time deadline;
};

// The lanes of one request in flight. The request and the response are
// reused round after round: clearing a message keeps its parts allocated,
// and the response is read onto an arena reset each round, so a steady
// round allocates nothing.
struct BatchDriver::Group {
  explicit Group(size_t n)
      : lanes(n),
        arena_size(std::min(kMaxArenaBlock, n * kArenaBlockPerLane)),
        arena_block(new char[arena_size]),
        arena(ArenaOn(arena_block.get(), arena_size)) {}
  std::vector<Lane> lanes;
  v1::ExperimentStreamRequest request;
  std::vector<Lane*> order;  // the lanes of `request`, in its order
  const size_t arena_size;
  const std::unique_ptr<char[]> arena_block;  // the arena's first block
  google::protobuf::Arena arena;
};

// The stream, with requests pipelined on it: each request sent is kept
// (by the caller, unchanged) until its response has been received, so that
// after a transient failure the stream is reopened on a new connection and
// every unanswered request resent, in order (the server applies each
// experiment once and answers a repeat with the same Result).
class BatchDriver::Stream {
 public:
  Stream(const client::ConnectOptions& connect, absl::Duration round_timeout,
         const std::atomic<bool>* interrupted)
      : connect_(connect),
        round_timeout_(round_timeout),
        interrupted_(interrupted) {
    connect_.isolated = true;  // it reconnects on its own
  }
  ~Stream() { End(harness::ExperimentStream::End::kOrderly); }

  // Sends `request`; a failure shows in its Receive.
  void Send(const v1::ExperimentStreamRequest& request) {
    unanswered_.push_back({&request, absl::OkStatus()});
    bool transient = false;
    absl::Status s =
        stream_ == nullptr ? Open(&transient) : Write(request, &transient);
    if (!s.ok()) Recover(s, transient);
  }

  // Reads the response of the oldest request sent and not yet received
  // into `response`, or says why there is none.
  absl::Status Receive(v1::ExperimentStreamResponse* response) {
    while (!unanswered_.empty()) {
      if (absl::Status failed = unanswered_.front().failed; !failed.ok()) {
        unanswered_.pop_front();
        return failed;
      }
      bool transient = false;
      absl::Status s = Read(response, &transient);
      if (s.ok()) {
        unanswered_.pop_front();
        attempts_ = 0;
        return s;
      }
      Recover(s, transient);
    }
    return absl::InternalError("no request awaits a response");
  }

 private:
  struct Unanswered {
    const v1::ExperimentStreamRequest* request;
    absl::Status failed;  // set once it cannot be answered
  };

  // After the failure `s`: when it is transient, reconnects with backoff
  // and resends every unanswered request; when it is not, or when the
  // attempts since the last response run out, each of them fails with the
  // error.
  void Recover(absl::Status s, bool transient) {
    while (transient) {
      Abandon();
      const absl::Time now = absl::Now();
      if (++attempts_ == 1) give_up_ = now + kGiveUpAfter;
      if (attempts_ >= kMaxAttempts || now >= give_up_) {
        s = absl::UnavailableError(
            absl::StrCat("lost the experiment stream to ", connect_.server,
                         " and could not resume after ", attempts_,
                         " attempt(s): ", s.message()));
        break;
      }
      const absl::Duration wait =
          std::min({kFirstBackoff * (1 << std::min(attempts_ - 1, 10)),
                    kMaxBackoff, give_up_ - now});
      spdlog::warn("{}; reconnecting in {}", std::string(s.message()),
                   absl::FormatDuration(wait));
      absl::SleepFor(wait);
      s = Open(&transient);
      if (s.ok()) return;
    }
    Abandon();
    attempts_ = 0;
    for (Unanswered& u : unanswered_) {
      if (u.failed.ok()) u.failed = s;
    }
  }

  // A new stream, on a new connection, with every unanswered request
  // written again.
  absl::Status Open(bool* transient) {
    conn_ = client::Connection::Unchecked(connect_);
    stream_ = std::make_unique<harness::ExperimentStream>(
        conn_->agents(), absl::InfiniteDuration());
    if (!stream_->Started(connect_.timeout)) {
      return Broken("at its start", transient);
    }
    for (const Unanswered& u : unanswered_) {
      if (!u.failed.ok()) continue;
      if (absl::Status s = Write(*u.request, transient); !s.ok()) return s;
    }
    return absl::OkStatus();
  }

  absl::Status Write(const v1::ExperimentStreamRequest& request,
                     bool* transient) {
    if (!stream_->Write(request, connect_.timeout)) {
      return Broken("on a write", transient);
    }
    return absl::OkStatus();
  }

  absl::Status Read(v1::ExperimentStreamResponse* response, bool* transient) {
    if (stream_ == nullptr) {
      *transient = true;
      return absl::UnavailableError("the stream is closed");
    }
    response->Clear();
    switch (stream_->Read(response, round_timeout_, interrupted_)) {
      case harness::ExperimentStream::ReadOutcome::kMessage:
        return absl::OkStatus();
      case harness::ExperimentStream::ReadOutcome::kInterrupted:
        *transient = false;
        return absl::CancelledError("interrupted");
      case harness::ExperimentStream::ReadOutcome::kTimeout:
        *transient = true;
        return absl::DeadlineExceededError(absl::StrCat(
            "no response within ", absl::FormatDuration(round_timeout_)));
      case harness::ExperimentStream::ReadOutcome::kClosed:
        break;
    }
    return Broken("before answering", transient);
  }

  absl::Status Broken(absl::string_view what, bool* transient) {
    const grpc::Status status = stream_->Finish(
        harness::ExperimentStream::End::kFailed, connect_.timeout);
    stream_.reset();
    absl::Status s = conn_->Error(status);
    if (s.ok()) s = absl::UnavailableError("the server ended the stream");
    *transient = harness::Transient(s.code());
    return absl::Status(s.code(), absl::StrCat("the experiment stream broke ",
                                               what, ": ", s.message()));
  }

  void End(harness::ExperimentStream::End how) {
    if (stream_ == nullptr) return;
    stream_->Finish(how, connect_.timeout);
    stream_.reset();
  }
  // Cancels the stream: what it still holds is resent on another, or
  // failed, and must not be read.
  void Abandon() { End(harness::ExperimentStream::End::kCancel); }

  client::ConnectOptions connect_;
  const absl::Duration round_timeout_;
  const std::atomic<bool>* const interrupted_;
  std::unique_ptr<client::Connection> conn_;
  std::unique_ptr<harness::ExperimentStream> stream_;
  std::deque<Unanswered> unanswered_;
  // Failed attempts since the last response, and when to stop trying.
  int attempts_ = 0;
  absl::Time give_up_;
};

BatchDriver::BatchDriver(const Sweep& sweep,
                         const client::ConnectOptions& connect,
                         const BatchOptions& options, TrialDone done)
    : sweep_(sweep),
      connect_(connect),
      options_(options),
      done_(std::move(done)),
      conn_(client::Connection::Unchecked(connect)),
      stream_(std::make_unique<Stream>(
          connect, absl::Seconds(sweep.spec.trial_timeout_s()),
          options.interrupted)) {
  const size_t lanes = std::max<size_t>(1, options.lanes);
  const size_t depth = std::clamp<size_t>(options.depth, 1, lanes);
  for (size_t g = 0; g < depth; ++g) {
    groups_.push_back(
        std::make_unique<Group>(lanes / depth + (g < lanes % depth)));
  }
}

BatchDriver::~BatchDriver() = default;

bool BatchDriver::Interrupted() const {
  return options_.interrupted != nullptr && options_.interrupted->load();
}

void BatchDriver::Run(const NextTrial& next) {
  // The groups' requests in flight, in the order they were sent (their
  // responses come back in that order).
  std::deque<Group*> in_flight;
  for (auto& group : groups_) {
    if (Launch(*group, next)) in_flight.push_back(group.get());
  }
  while (!in_flight.empty()) {
    Group& group = *in_flight.front();
    in_flight.pop_front();
    Receive(group);
    if (Launch(group, next)) in_flight.push_back(&group);
  }
  for (auto& group : groups_) {
    for (Lane& lane : group->lanes) {
      if (lane.trial != nullptr) {
        EndTrial(lane, absl::CancelledError("interrupted"));
      }
    }
  }
}

bool BatchDriver::Launch(Group& group, const NextTrial& next) {
  while (!Interrupted() && FillLanes(group, next)) {
    if (Send(group)) return true;
  }
  return false;
}

bool BatchDriver::FillLanes(Group& group, const NextTrial& next) {
  bool busy = false;
  for (Lane& lane : group.lanes) {
    while (lane.trial == nullptr && !Interrupted()) {
      const Trial* trial = next();
      if (trial == nullptr) break;
      if (absl::Status s = StartTrial(*trial, lane); !s.ok()) {
        done_(*trial, "", s);
      }
    }
    busy = busy || lane.trial != nullptr;
  }
  return busy;
}

absl::Status BatchDriver::StartTrial(const Trial& trial, Lane& lane) {
  const sweep::v1::SweepArm& arm = sweep_.spec.arms(trial.arm);
  auto policy = MakeTrialPolicy(arm, trial);
  if (!policy.ok()) return policy.status();
  auto created = conn_->CreateSession(TrialSession(sweep_.spec, trial));
  if (!created.ok()) return created.status();
  const std::string& session = created->session().session_id();
  v1::JoinRequest join;
  join.set_session_id(session);
  *join.mutable_body() = (*policy)->Body();
  join.set_name(absl::StrCat(arm.label(), " trial ", trial.number));
  auto joined = conn_->Join(join);
  auto first = joined.ok() ? (*policy)->Start(*joined, created->session())
                           : absl::StatusOr<world::Experiment>(joined.status());
  if (!first.ok()) {
    (void)conn_->CloseSession(session);
    return first.status();
  }
  lane.trial = &trial;
  lane.policy = *std::move(policy);
  lane.session = session;
  lane.agent_id = joined->agent_id();
  lane.token = joined->agent_token();
  lane.tick = joined->next_tick();
  lane.seq = 1;
  lane.experiment = *first;
  lane.meter.emplace(arm.valences(), sweep_.spec.window(),
                     arm.record_enactions());
  const v1::RewardTable& rewards = created->session().config().rewards();
  lane.results_tell_food =
      joined->body().has_reward() && rewards.food() != rewards.free();
  lane.food_counted = 0;
  lane.start = absl::Now();
  lane.deadline = lane.start + absl::Seconds(sweep_.spec.trial_timeout_s());
  return absl::OkStatus();
}

bool BatchDriver::Send(Group& group) {
  v1::ExperimentStreamRequest& request = group.request;
  request.clear_experiments();
  group.order.clear();
  const absl::Time now = absl::Now();
  for (Lane& lane : group.lanes) {
    if (lane.trial == nullptr) continue;
    if (now > lane.deadline) {
      EndTrial(lane, absl::DeadlineExceededError(absl::StrCat(
                         "the trial took longer than trial_timeout_s = ",
                         FormatNumber(sweep_.spec.trial_timeout_s()),
                         " s (at tick ", lane.tick, ")")));
      continue;
    }
    v1::Experiment* e = request.add_experiments();
    e->set_session_id(lane.session);
    e->set_agent_id(lane.agent_id);
    e->set_agent_token(lane.token);
    e->set_tick(lane.tick);
    e->set_seq(lane.seq);
    e->set_experiment(wire::ToProto(lane.experiment));
    if (options_.annotate && !lane.policy->Annotate(e->mutable_annotation())) {
      e->clear_annotation();
    }
    group.order.push_back(&lane);
  }
  if (group.order.empty()) return false;
  stream_->Send(request);
  return true;
}

void BatchDriver::Receive(Group& group) {
  const std::vector<Lane*>& order = group.order;
  group.arena.Reset();
  v1::ExperimentStreamResponse& response =
      *google::protobuf::Arena::CreateMessage<v1::ExperimentStreamResponse>(
          &group.arena);
  absl::Status received = stream_->Receive(&response);
  if (received.ok() &&
      response.outcomes_size() != static_cast<int>(order.size())) {
    received = absl::InternalError(absl::StrCat(
        "the server answered a request of ", order.size(), " experiments with ",
        response.outcomes_size(), " outcomes"));
  }
  if (!received.ok()) {
    spdlog::debug("a round failed: {}", std::string(received.message()));
    for (Lane* lane : order) EndTrial(*lane, received);
    return;
  }
  for (size_t i = 0; i < order.size(); ++i) {
    const v1::ExperimentOutcome& outcome =
        response.outcomes(static_cast<int>(i));
    absl::Status s =
        outcome.has_error()
            ? absl::Status(
                  static_cast<absl::StatusCode>(outcome.error().code()),
                  outcome.error().message())
            : TakeResult(outcome.result(), *order[i]);
    if (!s.ok()) EndTrial(*order[i], s);
  }
  CountFood(order);
  for (Lane* lane : order) {
    if (lane->trial != nullptr && lane->ended) {
      EndTrial(*lane, absl::OkStatus());
    }
  }
}

absl::Status BatchDriver::TakeResult(const v1::Result& r, Lane& lane) {
  if (r.tick() != lane.tick || r.seq() != lane.seq ||
      r.agent_id() != lane.agent_id ||
      r.experiment() != wire::ToProto(lane.experiment)) {
    return absl::InternalError(absl::StrCat(
        "the server answered experiment (tick ", lane.tick, ", seq ", lane.seq,
        ") of ", lane.agent_id, " with a result for (tick ", r.tick(), ", seq ",
        r.seq(), ") of ", r.agent_id()));
  }
  harness::TickRecord record;
  if (absl::Status s = lane.policy->Observe(r, &record); !s.ok()) return s;
  lane.meter->Enacted(
      r.tick(), lane.experiment, r.success(),
      lane.results_tell_food && record.ate_food.value_or(false));
  const bool ended = wire::EpisodeEnded(r.status());
  // At the end every lane asks, for the food placed.
  if (ended ||
      (!lane.results_tell_food && (r.tick() + 1) % lane.meter->window() == 0)) {
    lane.count_food_at = r.tick();
  }
  if (ended) {
    if (r.status() != v1::EPISODE_STATUS_TRUNCATED ||
        r.tick() + 1 != sweep_.spec.ticks()) {
      return absl::AbortedError(absl::StrCat(
          "the session ended ", wire::EpisodeStatusName(r.status()), " after ",
          r.tick() + 1, " of ", sweep_.spec.ticks(), " ticks"));
    }
    lane.ended = true;  // once its food is counted
    return absl::OkStatus();
  }
  auto next = lane.policy->Decide();
  if (!next.ok()) return next.status();
  lane.experiment = *next;
  lane.tick = r.tick() + 1;
  ++lane.seq;
  return absl::OkStatus();
}

void BatchDriver::CountFood(const std::vector<Lane*>& lanes) {
  std::vector<Lane*> due;
  for (Lane* lane : lanes) {
    if (lane->trial != nullptr && lane->count_food_at.has_value()) {
      due.push_back(lane);
    }
  }
  if (due.empty()) return;
  // Trials that start together end their windows together: one
  // ListSessions then serves them all.
  absl::flat_hash_map<std::string, const v1::SessionInfo*> by_id;
  absl::StatusOr<v1::ListSessionsResponse> list;
  if (due.size() >= kListSessionsFrom) {
    v1::ListSessionsRequest request;
    for (const Lane* lane : due) request.add_session_ids(lane->session);
    request.set_omit_config(true);
    list = conn_->ListSessions(request);
    if (list.ok()) {
      for (const v1::SessionInfo& info : list->sessions()) {
        by_id[info.session_id()] = &info;
      }
    }
  }
  for (Lane* lane : due) {
    absl::StatusOr<v1::SessionInfo> fetched;
    const v1::SessionInfo* info = nullptr;
    if (auto it = by_id.find(lane->session); it != by_id.end()) {
      info = it->second;
    } else {
      fetched = conn_->GetSession(lane->session);
      if (!fetched.ok()) {
        EndTrial(*lane, fetched.status());
        continue;
      }
      info = &*fetched;
    }
    absl::Status s = absl::InternalError(absl::StrCat(
        "session ", lane->session, " no longer lists ", lane->agent_id));
    for (const v1::AgentInfo& agent : info->agents()) {
      if (agent.agent_id() != lane->agent_id) continue;
      if (!lane->results_tell_food) {
        const uint64_t food = agent.score().food();
        lane->meter->AddFood(*lane->count_food_at, food - lane->food_counted);
        lane->food_counted = food;
      }
      s = absl::OkStatus();
    }
    if (lane->ended) lane->meter->result().food_placed = info->food_placed();
    lane->count_food_at.reset();
    if (!s.ok()) EndTrial(*lane, s);
  }
}

void BatchDriver::EndTrial(Lane& lane, absl::Status status) {
  const Trial& trial = *lane.trial;
  if (status.ok()) {
    TrialResult result = std::move(lane.meter->result());
    result.memory = lane.policy->Summarize().memory;
    result.wall_s = absl::ToDoubleSeconds(absl::Now() - lane.start);
    const std::string session = std::move(lane.session);
    lane = Lane();
    done_(trial, session, std::move(result));
    return;
  }
  (void)conn_->CloseSession(lane.session);
  const std::string session = std::move(lane.session);
  lane = Lane();
  done_(trial, session, status);
}

}  // namespace umwelt::experiments
