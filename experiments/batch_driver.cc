#include "experiments/batch_driver.h"

#include <algorithm>
#include <optional>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "agents/harness/experiment_stream.h"
#include "agents/harness/policy.h"
#include "experiments/trial_policy.h"
#include "spdlog/spdlog.h"
#include "wire/convert.h"

namespace umwelt::experiments {
namespace {

bool Ended(v1::EpisodeStatus s) {
  return s == v1::EPISODE_STATUS_TRUNCATED || s == v1::EPISODE_STATUS_CLOSED;
}

// Resumption after a broken stream, as the agent harness does it.
constexpr int kMaxAttempts = 8;
constexpr absl::Duration kFirstBackoff = absl::Milliseconds(100);
constexpr absl::Duration kMaxBackoff = absl::Seconds(5);
constexpr absl::Duration kGiveUpAfter = absl::Seconds(60);

// Lanes whose food is due in one round from which one ListSessions (of
// their sessions only, without configs) serves them all instead of a
// GetSession each.
constexpr size_t kListSessionsFrom = 8;

// The response arena's first block, reused every round: a round of 256 RL
// trials that see the whole paper maze reads about 1.5 MB of messages.
constexpr size_t kArenaBlock = 4 << 20;

google::protobuf::ArenaOptions ArenaOn(char* block) {
  google::protobuf::ArenaOptions o;
  o.initial_block = block;
  o.initial_block_size = kArenaBlock;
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

// The stream, reopened on a new connection after a transient failure.
class BatchDriver::Stream {
 public:
  Stream(const client::ConnectOptions& connect, absl::Duration round_timeout,
         const std::atomic<bool>* interrupted)
      : connect_(connect),
        round_timeout_(round_timeout),
        interrupted_(interrupted) {
    connect_.isolated = true;  // it reconnects on its own
  }
  ~Stream() { Close(); }

  // Sends `request` and reads its response into `response`.
  absl::Status Exchange(const v1::ExperimentStreamRequest& request,
                        v1::ExperimentStreamResponse* response) {
    absl::Time give_up = absl::InfiniteFuture();
    for (int attempt = 1;; ++attempt) {
      bool transient = false;
      absl::Status s = TryExchange(request, response, &transient);
      if (s.ok() || !transient) return s;
      Close();
      const absl::Time now = absl::Now();
      if (attempt == 1) give_up = now + kGiveUpAfter;
      if (attempt >= kMaxAttempts || now >= give_up) {
        return absl::UnavailableError(
            absl::StrCat("lost the experiment stream to ", connect_.server,
                         " and could not resume after ", attempt,
                         " attempt(s): ", s.message()));
      }
      const absl::Duration wait =
          std::min({kFirstBackoff * (1 << std::min(attempt - 1, 10)),
                    kMaxBackoff, give_up - now});
      spdlog::warn("{}; reconnecting in {}", std::string(s.message()),
                   absl::FormatDuration(wait));
      absl::SleepFor(wait);
    }
  }

 private:
  absl::Status TryExchange(const v1::ExperimentStreamRequest& request,
                           v1::ExperimentStreamResponse* response,
                           bool* transient) {
    if (stream_ == nullptr) {
      conn_ = client::Connection::Unchecked(connect_);
      stream_ = std::make_unique<harness::ExperimentStream>(
          conn_->agents(), absl::InfiniteDuration());
      if (!stream_->Started(connect_.timeout)) {
        return Broken("at its start", transient);
      }
    }
    if (!stream_->Write(request, connect_.timeout)) {
      return Broken("on a write", transient);
    }
    response->Clear();
    switch (stream_->Read(response, round_timeout_, interrupted_)) {
      case harness::ExperimentStream::ReadOutcome::kMessage:
        return absl::OkStatus();
      case harness::ExperimentStream::ReadOutcome::kInterrupted:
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

  void Close() {
    if (stream_ == nullptr) return;
    stream_->Finish(harness::ExperimentStream::End::kOrderly, connect_.timeout);
    stream_.reset();
  }

  client::ConnectOptions connect_;
  const absl::Duration round_timeout_;
  const std::atomic<bool>* const interrupted_;
  std::unique_ptr<client::Connection> conn_;
  std::unique_ptr<harness::ExperimentStream> stream_;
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
          options.interrupted)),
      lanes_(std::max<size_t>(1, options.lanes)),
      arena_block_(new char[kArenaBlock]),
      arena_(ArenaOn(arena_block_.get())) {}

BatchDriver::~BatchDriver() = default;

bool BatchDriver::Interrupted() const {
  return options_.interrupted != nullptr && options_.interrupted->load();
}

void BatchDriver::Run(const NextTrial& next) {
  while (!Interrupted() && FillLanes(next)) {
    if (absl::Status s = Round(); !s.ok()) {
      spdlog::debug("a round failed: {}", std::string(s.message()));
    }
  }
  for (Lane& lane : lanes_) {
    if (lane.trial != nullptr) {
      EndTrial(lane, absl::CancelledError("interrupted"));
    }
  }
}

bool BatchDriver::FillLanes(const NextTrial& next) {
  bool busy = false;
  for (Lane& lane : lanes_) {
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
  lane.meter.emplace(arm.valences(), sweep_.spec.window());
  const v1::RewardTable& rewards = created->session().config().rewards();
  lane.results_tell_food =
      joined->body().has_reward() && rewards.food() != rewards.free();
  lane.food_counted = 0;
  lane.start = absl::Now();
  lane.deadline = lane.start + absl::Seconds(sweep_.spec.trial_timeout_s());
  return absl::OkStatus();
}

absl::Status BatchDriver::Round() {
  // The request and the response are reused round after round: clearing a
  // message keeps its parts allocated, so a steady round allocates nothing.
  v1::ExperimentStreamRequest& request = request_;
  request.clear_experiments();
  std::vector<Lane*>& order = order_;
  order.clear();
  const absl::Time now = absl::Now();
  for (Lane& lane : lanes_) {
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
    order.push_back(&lane);
  }
  if (order.empty()) return absl::OkStatus();
  arena_.Reset();
  v1::ExperimentStreamResponse& response =
      *google::protobuf::Arena::CreateMessage<v1::ExperimentStreamResponse>(
          &arena_);
  absl::Status exchanged = stream_->Exchange(request, &response);
  if (exchanged.ok() &&
      response.outcomes_size() != static_cast<int>(order.size())) {
    exchanged = absl::InternalError(absl::StrCat(
        "the server answered a request of ", order.size(), " experiments with ",
        response.outcomes_size(), " outcomes"));
  }
  if (!exchanged.ok()) {
    for (Lane* lane : order) EndTrial(*lane, exchanged);
    return exchanged;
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
  return absl::OkStatus();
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
  const bool ended = Ended(r.status());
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
