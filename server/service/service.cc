#include "server/service/service.h"

#include <algorithm>
#include <atomic>
#include <deque>
#include <memory>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "google/protobuf/arena.h"
#include "server/wire/status.h"
#include "spdlog/spdlog.h"

namespace umwelt::service {
namespace {

absl::Status RequireSessionId(const std::string& id) {
  if (id.empty()) {
    return absl::InvalidArgumentError(
        "session_id is empty; pass the id CreateSession returned");
  }
  return absl::OkStatus();
}

}  // namespace

grpc::ServerUnaryReactor* ServerServiceImpl::GetServerInfo(
    grpc::CallbackServerContext* ctx, const v1::GetServerInfoRequest*,
    v1::GetServerInfoResponse* resp) {
  resp->set_server_version(kServerVersion);
  resp->set_protocol("umwelt.v1");
  resp->set_protocol_revision(kProtocolRevision);
  for (const char* c : {"lockstep", "realtime", "batching", "watch", "health",
                        "reflection", "watch-tokens"}) {
    resp->add_capabilities(c);
  }
  // RecordingService: forks always, recordings when the server records.
  resp->add_capabilities("fork");
  if (registry_->options().recorder) resp->add_capabilities("recordings");
  for (const auto& name : world::Maze::BuiltinNames()) {
    resp->add_builtin_mazes(name);
  }
  wire::ToProto(registry_->options().limits, resp->mutable_limits());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::CreateSession(
    grpc::CallbackServerContext* ctx, const v1::CreateSessionRequest* req,
    v1::CreateSessionResponse* resp) {
  if (auto s = gate_->AdmitNewSession(*ctx, "CreateSession", "create");
      !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Create(req->config());
  if (!session.ok()) {
    spdlog::info("CreateSession refused: {}", session.status().ToString());
    return wire::FinishNow(ctx, session.status());
  }
  *resp->mutable_session() = (*session)->Info();
  resp->set_watch_token((*session)->watch_token());
  spdlog::info("session {} created: maze {}x{}, seed {}, {} ticks, {} agent(s)",
               (*session)->id(), resp->session().width(),
               resp->session().height(), resp->session().config().seed(),
               resp->session().config().tick_limit(),
               resp->session().config().agents());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::GetSession(
    grpc::CallbackServerContext* ctx, const v1::GetSessionRequest* req,
    v1::GetSessionResponse* resp) {
  if (auto s = RequireSessionId(req->session_id()); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  *resp->mutable_session() = (*session)->Info();
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::ListSessions(
    grpc::CallbackServerContext* ctx, const v1::ListSessionsRequest*,
    v1::ListSessionsResponse* resp) {
  for (const auto& s : registry_->List()) *resp->add_sessions() = s->Info();
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::CloseSession(
    grpc::CallbackServerContext* ctx, const v1::CloseSessionRequest* req,
    v1::CloseSessionResponse* resp) {
  if (auto s = gate_->CheckAdmin(*ctx, "CloseSession"); !s.ok()) {
    spdlog::info("CloseSession from {} refused: {}", ctx->peer(),
                 std::string(s.message()));
    return wire::FinishNow(ctx, s);
  }
  if (auto s = RequireSessionId(req->session_id()); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  (*session)->Close("closed by CloseSession");
  *resp->mutable_session() = (*session)->Info();
  spdlog::info("session {} closed", req->session_id());
  return wire::FinishNow(ctx, absl::OkStatus());
}

namespace {

// Writes a watcher's queue to the stream, one message at a time. The
// session wakes the reactor through a Link that OnDone severs, so a wake
// never reaches a deleted reactor.
class TickStreamReactor final
    : public grpc::ServerWriteReactor<v1::StreamTicksResponse> {
 public:
  TickStreamReactor() : link_(std::make_shared<Link>(this)) {}

  void Begin(absl::StatusOr<std::shared_ptr<Session>> session,
             std::optional<uint64_t> from_tick) {
    if (!session.ok()) {
      Finish(wire::ToGrpc(session.status()));
      return;
    }
    auto watcher = (*session)->Watch(from_tick, [link = link_] {
      absl::MutexLock lock(&link->mu);
      if (link->reactor != nullptr) link->reactor->Pump();
    });
    if (!watcher.ok()) {
      Finish(wire::ToGrpc(watcher.status()));
      return;
    }
    {
      absl::MutexLock lock(&mu_);
      watcher_ = *watcher;
    }
    Pump();
  }

  void OnWriteDone(bool ok) override {
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      if (!ok) broken_ = true;  // the client went away
    }
    Pump();
  }

  void OnCancel() override {
    {
      absl::MutexLock lock(&mu_);
      broken_ = true;
    }
    Pump();
  }

  void OnDone() override {
    {
      absl::MutexLock lock(&link_->mu);
      link_->reactor = nullptr;
    }
    std::shared_ptr<Watcher> watcher;
    {
      absl::MutexLock lock(&mu_);
      watcher = watcher_;
    }
    if (watcher) watcher->Cancel();
    delete this;
  }

 private:
  struct Link {
    explicit Link(TickStreamReactor* r) : reactor(r) {}
    absl::Mutex mu;
    TickStreamReactor* reactor ABSL_GUARDED_BY(mu);
  };

  // Starts the next write, or finishes after the last message. The gRPC
  // call is made after unlocking: it may lead to OnDone on another thread.
  void Pump() {
    enum { kNothing, kWrite, kWriteLast, kFinish } action = kNothing;
    grpc::Status finish;
    {
      absl::MutexLock lock(&mu_);
      if (writing_ || finished_ || !watcher_) return;
      TickEvent ev;
      if (broken_) {
        watcher_->Cancel();
        finished_ = true;
        action = kFinish;
        finish = grpc::Status(grpc::StatusCode::CANCELLED, "watcher left");
      } else if (watcher_->Pop(&ev)) {
        out_.Clear();
        if (auto* kf = std::get_if<std::shared_ptr<const v1::Keyframe>>(&ev)) {
          *out_.mutable_keyframe() = **kf;
          action = kWrite;
        } else if (auto* t =
                       std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
          *out_.mutable_tick() = **t;
          action = kWrite;
        } else {
          const auto& end = *std::get<std::shared_ptr<const v1::StreamEnd>>(ev);
          *out_.mutable_end() = end;
          finished_ = true;
          action = kWriteLast;
          finish = end.reason() == v1::StreamEnd::REASON_TOO_SLOW
                       ? grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                                      end.message())
                       : grpc::Status::OK;
        }
        writing_ = true;
      }
    }
    switch (action) {
      case kNothing:
        break;
      case kWrite:
        StartWrite(&out_);
        break;
      case kWriteLast:
        StartWriteAndFinish(&out_, grpc::WriteOptions(), finish);
        break;
      case kFinish:
        Finish(finish);
        break;
    }
  }

  const std::shared_ptr<Link> link_;
  absl::Mutex mu_;
  std::shared_ptr<Watcher> watcher_ ABSL_GUARDED_BY(mu_);
  v1::StreamTicksResponse out_;  // owned by the write in progress
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  bool broken_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace

grpc::ServerWriteReactor<v1::StreamTicksResponse>*
SessionServiceImpl::StreamTicks(grpc::CallbackServerContext* ctx,
                                const v1::StreamTicksRequest* req) {
  auto* reactor = new TickStreamReactor();
  std::optional<uint64_t> from;
  if (req->has_from_tick()) from = req->from_tick();
  if (auto s = RequireSessionId(req->session_id()); !s.ok()) {
    reactor->Begin(s, from);
    return reactor;
  }
  auto session = registry_->Get(req->session_id());
  if (session.ok()) {
    if (auto s = gate_->CheckWatch(*ctx, req->session_id(),
                                   (*session)->watch_token());
        !s.ok()) {
      session = s;
    }
  }
  reactor->Begin(std::move(session), from);
  return reactor;
}

grpc::ServerUnaryReactor* AgentServiceImpl::Join(
    grpc::CallbackServerContext* ctx, const v1::JoinRequest* req,
    v1::JoinResponse* resp) {
  if (auto s = RequireSessionId(req->session_id()); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto joined = (*session)->Join(*req);
  if (!joined.ok()) return wire::FinishNow(ctx, joined.status());
  *resp = *std::move(joined);
  spdlog::info(
      "session {}: {} joined ({})", resp->session_id(), resp->agent_id(),
      req->body().has_scoped()
          ? absl::StrCat("scoped body, scope ", req->body().scoped().scope())
          : std::string("enactive body"));
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* AgentServiceImpl::Leave(
    grpc::CallbackServerContext* ctx, const v1::LeaveRequest* req,
    v1::LeaveResponse* resp) {
  if (auto s = RequireSessionId(req->session_id()); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto score = (*session)->Leave(req->agent_id(), req->agent_token());
  if (!score.ok()) return wire::FinishNow(ctx, score.status());
  *resp->mutable_score() = *std::move(score);
  spdlog::info("session {}: {} left", req->session_id(), req->agent_id());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* AgentServiceImpl::Experiment(
    grpc::CallbackServerContext* ctx, const v1::ExperimentRequest* req,
    v1::ExperimentResponse* resp) {
  const v1::Experiment& e = req->experiment();
  if (auto s = RequireSessionId(e.session_id()); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  if (auto s = gate_->AdmitExperiments(ctx->peer(), 1); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(e.session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto* reactor = ctx->DefaultReactor();
  (*session)->Submit(e, [reactor, resp](absl::StatusOr<const v1::Result*> r) {
    if (r.ok()) *resp->mutable_result() = **r;
    reactor->Finish(wire::ToGrpc(r.status()));
  });
  return reactor;
}

namespace {

// Reads batches, submits each experiment, and writes one response per
// request in request order. The reactor is deleted in OnDone, which gRPC
// calls only after Finish; Finish is called only when no submitted
// experiment is still waiting for its tick, so no callback outlives it.
//
// Each batch lives on its own protobuf arena (request, response and all the
// results copied into it), so that a batch of many experiments costs a few
// allocations rather than a few per experiment; written batches are reset
// and reused, their arena's first block grown to what a batch of this
// stream needs, so that a steady stream allocates nothing per batch.
class ExperimentStreamReactor final
    : public grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                                     v1::ExperimentStreamResponse> {
 public:
  ExperimentStreamReactor(Registry* registry, Gate* gate,
                          std::string connection, uint32_t max_batch)
      : registry_(registry),
        gate_(gate),
        connection_(std::move(connection)),
        max_batch_(max_batch) {
    next_ = std::make_shared<Batch>(this, kFirstBlock);
    StartRead(next_->request);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      absl::MutexLock lock(&mu_);
      reads_done_ = true;
      MaybeFinishLocked();
      return;
    }
    std::shared_ptr<Batch> batch = std::move(next_);
    const int n = batch->request->experiments_size();
    const bool refused = n == 0 || static_cast<uint32_t>(n) > max_batch_;
    {
      absl::MutexLock lock(&mu_);
      batches_.push_back(batch);
      auto* outcomes = batch->response->mutable_outcomes();
      outcomes->Reserve(std::max(n, 1));
      for (int i = 0; i < std::max(n, 1); ++i) outcomes->Add();
      if (refused) {
        const std::string msg =
            n == 0
                ? std::string("an ExperimentStream request holds no experiment")
                : absl::StrCat("a request holds ", n,
                               " experiments, over the server limit max_batch=",
                               max_batch_);
        for (auto& o : *outcomes) {
          auto* err = o.mutable_error();
          err->set_code(
              static_cast<int>(n == 0 ? absl::StatusCode::kInvalidArgument
                                      : absl::StatusCode::kResourceExhausted));
          err->set_message(msg);
        }
        WriteReadyLocked();
      } else {
        batch->remaining = n;
        outstanding_ += n;
      }
    }
    if (!refused) {
      for (int i = 0; i < n; ++i) Submit(batch.get(), i);
    }
    absl::MutexLock lock(&mu_);
    // Pipelining is bounded: stop reading while too much is in flight.
    if (broken_ || finished_) {
      MaybeFinishLocked();
    } else if (batches_.size() < kMaxInflight) {
      StartNextReadLocked();
    } else {
      read_paused_ = true;
    }
  }

  void OnWriteDone(bool ok) override {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    Recycle(std::move(batches_.front()));
    batches_.pop_front();
    if (!ok) broken_ = true;
    if (read_paused_ && !broken_ && batches_.size() < kMaxInflight) {
      read_paused_ = false;
      StartNextReadLocked();
    }
    WriteReadyLocked();
    MaybeFinishLocked();
  }

  void OnCancel() override {
    absl::MutexLock lock(&mu_);
    broken_ = true;
    MaybeFinishLocked();
  }

  void OnDone() override { delete this; }

 private:
  static constexpr size_t kMaxInflight = 256;
  static constexpr size_t kMaxCachedSessions = 4096;
  // A batch arena's first block: at first, and at most.
  static constexpr size_t kFirstBlock = 8 << 10;
  static constexpr size_t kMaxFirstBlock = 1 << 20;
  // Written batches kept for reuse.
  static constexpr size_t kMaxSpare = 4;

  struct Batch {
    Batch(ExperimentStreamReactor* r, size_t first_block)
        : reactor(r),
          block_size(first_block),
          block(new char[first_block]),
          arena(ArenaOptions(block.get(), first_block)) {
      Reset();
    }
    static google::protobuf::ArenaOptions ArenaOptions(char* block,
                                                       size_t size) {
      google::protobuf::ArenaOptions o;
      o.initial_block = block;
      o.initial_block_size = size;
      o.start_block_size = 8 << 10;
      o.max_block_size = 256 << 10;
      return o;
    }
    // Empties the arena (keeping its first block) for the next request.
    void Reset() {
      arena.Reset();
      request =
          google::protobuf::Arena::CreateMessage<v1::ExperimentStreamRequest>(
              &arena);
      response =
          google::protobuf::Arena::CreateMessage<v1::ExperimentStreamResponse>(
              &arena);
      remaining = 0;
    }
    ExperimentStreamReactor* const reactor;
    const size_t block_size;
    const std::unique_ptr<char[]> block;  // the arena's first block
    google::protobuf::Arena arena;
    v1::ExperimentStreamRequest* request = nullptr;    // on `arena`
    v1::ExperimentStreamResponse* response = nullptr;  // on `arena`
    int remaining = 0;  // guarded by reactor->mu_
  };

  void StartNextReadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (spare_.empty()) {
      next_ = std::make_shared<Batch>(this, first_block_);
    } else {
      next_ = std::move(spare_.back());
      spare_.pop_back();
    }
    StartRead(next_->request);
  }

  // Keeps a written batch for reuse when nothing else holds it and its
  // first block held it whole; otherwise lets it go, and sizes the next
  // batches' first block to what this one needed.
  void Recycle(std::shared_ptr<Batch> batch)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const size_t used = batch->arena.SpaceAllocated();
    if (used > batch->block_size) {
      first_block_ = std::min(kMaxFirstBlock, std::max(first_block_, used));
      return;
    }
    // OnReadDone may still hold it for a moment after its last Submit; the
    // acquire fence orders the end of that use before the reset.
    if (batch.use_count() != 1 || spare_.size() >= kMaxSpare) return;
    std::atomic_thread_fence(std::memory_order_acquire);
    batch->Reset();
    spare_.push_back(std::move(batch));
  }

  // The session of an experiment: streams usually drive the same sessions
  // tick after tick, so lookups are cached for the stream's lifetime.
  absl::StatusOr<std::shared_ptr<Session>> Lookup(const std::string& id) {
    if (id.empty()) return RequireSessionId(id);
    auto it = sessions_.find(id);
    if (it != sessions_.end()) {
      if (auto s = it->second.lock()) return s;
    }
    auto s = registry_->Get(id);
    if (s.ok()) {
      if (sessions_.size() >= kMaxCachedSessions) sessions_.clear();
      sessions_[id] = *s;
    }
    return s;
  }

  // Called from OnReadDone only, so the session cache needs no lock. The
  // batch stays alive in batches_ until its response is written, which is
  // after every callback of it has run.
  void Submit(Batch* batch, int i) {
    const v1::Experiment& e = batch->request->experiments(i);
    // Small enough to be stored inside the std::function.
    auto done = [batch, i](absl::StatusOr<const v1::Result*> r) {
      batch->reactor->Complete(batch, i, r);
    };
    if (auto s = gate_->AdmitExperiments(connection_, 1); !s.ok()) {
      done(s);
      return;
    }
    auto session = Lookup(e.session_id());
    if (!session.ok()) {
      done(session.status());
      return;
    }
    (*session)->Submit(e, std::move(done));
  }

  void Complete(Batch* batch, int i, absl::StatusOr<const v1::Result*> r) {
    bool finish = false;
    grpc::Status status;
    {
      absl::MutexLock lock(&mu_);
      auto* o = batch->response->mutable_outcomes(i);
      if (r.ok()) {
        o->mutable_result()->CopyFrom(**r);
      } else {
        const v1::Experiment& failed = batch->request->experiments(i);
        auto* err = o->mutable_error();
        err->set_code(r.status().raw_code());
        err->set_message(std::string(r.status().message()));
        err->set_session_id(failed.session_id());
        err->set_agent_id(failed.agent_id());
      }
      --batch->remaining;
      --outstanding_;
      WriteReadyLocked();
      finish = MaybeFinishLocked(&status);
    }
    if (finish) Finish(status);
  }

  // Starts writing the oldest batch if it is complete.
  void WriteReadyLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (writing_ || broken_ || batches_.empty() ||
        batches_.front()->remaining > 0) {
      return;
    }
    writing_ = true;
    StartWrite(batches_.front()->response);
  }

  // Whether the stream should finish now: nothing outstanding, nothing
  // being written, and the client done or gone. Sets *status.
  bool MaybeFinishLocked(grpc::Status* status)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (finished_ || outstanding_ > 0 || writing_) return false;
    if (broken_) {
      finished_ = true;
      *status = grpc::Status(grpc::StatusCode::CANCELLED, "stream cancelled");
      return true;
    }
    if (reads_done_ && batches_.empty()) {
      finished_ = true;
      *status = grpc::Status::OK;
      return true;
    }
    return false;
  }
  // From reactions only (gRPC runs OnDone after the reaction returns, so
  // finishing with our lock held is safe there).
  void MaybeFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    grpc::Status status;
    if (MaybeFinishLocked(&status)) Finish(status);
  }

  Registry* const registry_;
  Gate* const gate_;
  const std::string connection_;  // the peer, for the rate limit
  const uint32_t max_batch_;
  absl::flat_hash_map<std::string, std::weak_ptr<Session>> sessions_;
  absl::Mutex mu_;
  // The batch the read in progress fills.
  std::shared_ptr<Batch> next_;
  std::vector<std::shared_ptr<Batch>> spare_ ABSL_GUARDED_BY(mu_);
  size_t first_block_ ABSL_GUARDED_BY(mu_) = kFirstBlock;
  std::deque<std::shared_ptr<Batch>> batches_ ABSL_GUARDED_BY(mu_);
  int64_t outstanding_ ABSL_GUARDED_BY(mu_) = 0;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool reads_done_ ABSL_GUARDED_BY(mu_) = false;
  bool read_paused_ ABSL_GUARDED_BY(mu_) = false;
  bool broken_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace

grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                        v1::ExperimentStreamResponse>*
AgentServiceImpl::ExperimentStream(grpc::CallbackServerContext* ctx) {
  return new ExperimentStreamReactor(registry_, gate_, ctx->peer(),
                                     registry_->options().limits.max_batch);
}

}  // namespace umwelt::service
