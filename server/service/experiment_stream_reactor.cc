#include "server/service/experiment_stream_reactor.h"

#include <algorithm>
#include <atomic>
#include <deque>
#include <memory>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "google/protobuf/arena.h"

namespace umwelt::service {
namespace {

// Reads batches, submits each experiment, and writes one response per
// request in request order. The reactor is deleted in OnDone, which gRPC
// calls only after Finish; Finish is called only when no submitted
// experiment is still waiting for its tick, so no callback outlives it.
//
// Each batch's response lives on its own protobuf arena (with all the
// results copied into it), so that a batch of many experiments costs a few
// allocations rather than a few per experiment; written batches are reset
// and reused, their arena's first block grown to what a batch of this
// stream holds (Recycle). The request is an ordinary message, parsed anew into
// the same object each time: its strings (the agent tokens are longer than a
// string holds inline) keep their buffers, which an arena's would not. So
// a steady stream allocates nothing per batch.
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
    StartRead(&next_->request);
    stop_handle_ = gate_->RegisterStream([this] { Stop(); });
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      absl::MutexLock lock(&mu_);
      reads_done_ = true;
      MaybeFinishLocked();
      return;
    }
    std::shared_ptr<Batch> batch = std::move(next_);
    const int n = batch->request.experiments_size();
    const bool refused = n == 0 || static_cast<uint32_t>(n) > max_batch_;
    {
      absl::MutexLock lock(&mu_);
      // A read can complete with a message after the client cancelled and
      // even after Finish: nobody will read its answers, and once finished
      // the reactor is deleted as soon as this reaction returns, so nothing
      // of it may reach a session.
      if (broken_ || finished_) {
        MaybeFinishLocked();
        return;
      }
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
        batch->remaining.store(n, std::memory_order_relaxed);
        ++outstanding_;
      }
    }
    if (!refused) SubmitAll(batch.get());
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

  void OnDone() override {
    gate_->UnregisterStream(stop_handle_);
    // gRPC calls OnDone after every other reaction has returned, and after
    // a Finish called from another thread has returned; taking the locks
    // once orders their last accesses before the delete for ThreadSanitizer
    // too (gRPC's own ordering is invisible to it).
    { absl::MutexLock lock(&mu_); }
    { absl::MutexLock lock(&finish_mu_); }
    delete this;
  }

 private:
  static constexpr size_t kMaxInflight = 256;
  static constexpr size_t kMaxCachedSessions = 4096;
  // A batch arena's first block: at first, and at most.
  static constexpr size_t kFirstBlock = 8 << 10;
  static constexpr size_t kMaxFirstBlock = 8 << 20;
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
    // Empties the arena (keeping its first block) for the next request
    // (which the next read clears).
    void Reset() {
      arena.Reset();
      response =
          google::protobuf::Arena::CreateMessage<v1::ExperimentStreamResponse>(
              &arena);
      remaining.store(0, std::memory_order_relaxed);
    }
    ExperimentStreamReactor* const reactor;
    const size_t block_size;
    const std::unique_ptr<char[]> block;  // the arena's first block
    google::protobuf::Arena arena;
    v1::ExperimentStreamRequest request;
    v1::ExperimentStreamResponse* response = nullptr;  // on `arena`
    // Experiments still without an outcome. Each outcome is filled in its
    // own slot without the reactor's lock; the one that takes this to 0
    // takes the lock (release/acquire orders every slot before the write).
    std::atomic<int> remaining{0};
  };

  void StartNextReadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (spare_.empty()) {
      next_ = std::make_shared<Batch>(this, first_block_);
    } else {
      next_ = std::move(spare_.back());
      spare_.pop_back();
    }
    StartRead(&next_->request);
  }

  // Keeps a written batch for reuse when nothing else holds it and its
  // first block is of the current size, and sizes the next batches' first
  // block to the most a batch of this stream has held. That is the space
  // used, not allocated: the results are filled on the sessions' threads,
  // and each thread that allocates on an arena gets blocks of its own, so
  // the space allocated exceeds any first block, and sizing by it grew the
  // block at every batch (and let no batch be reused).
  void Recycle(std::shared_ptr<Batch> batch)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const size_t used = batch->arena.SpaceUsed();
    first_block_ = std::min(kMaxFirstBlock, std::max(first_block_, used));
    if (batch->block_size < first_block_) return;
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

  // Submits the batch's experiments, each run of consecutive experiments
  // of one session in one call (one lock of the session per run). Called
  // from OnReadDone only, so the session cache needs no lock. The batch
  // stays alive in batches_ until its response is written, which is after
  // every callback of it has run.
  void SubmitAll(Batch* batch) {
    const auto& experiments = batch->request.experiments();
    const int n = experiments.size();
    // Small enough to be stored inside the std::function.
    auto done_of = [batch](int i) -> Session::ResultCallback {
      return [batch, i](absl::StatusOr<const v1::Result*> r) {
        batch->reactor->Complete(batch, i, r);
      };
    };
    for (int i = 0; i < n;) {
      const std::string& id = experiments.Get(i).session_id();
      int end = i + 1;
      while (end < n && experiments.Get(end).session_id() == id) ++end;
      run_.clear();
      run_indices_.clear();
      for (int k = i; k < end; ++k) {
        if (auto s = gate_->AdmitExperiments(connection_, 1); !s.ok()) {
          done_of(k)(s);
        } else {
          run_.push_back(&experiments.Get(k));
          run_indices_.push_back(k);
        }
      }
      i = end;
      if (run_.empty()) continue;
      auto session = Lookup(id);
      if (!session.ok()) {
        for (int k : run_indices_) done_of(k)(session.status());
        continue;
      }
      (*session)->SubmitAll(run_,
                            [&](size_t k) { return done_of(run_indices_[k]); });
    }
  }

  // Fills outcome i (its slot is this call's alone); the last outcome of
  // the batch starts its write when it is the oldest.
  void Complete(Batch* batch, int i, absl::StatusOr<const v1::Result*> r) {
    auto* o = batch->response->mutable_outcomes(i);
    if (r.ok()) {
      o->mutable_result()->CopyFrom(**r);
    } else {
      const v1::Experiment& failed = batch->request.experiments(i);
      auto* err = o->mutable_error();
      err->set_code(r.status().raw_code());
      err->set_message(std::string(r.status().message()));
      err->set_session_id(failed.session_id());
      err->set_agent_id(failed.agent_id());
    }
    if (batch->remaining.fetch_sub(1, std::memory_order_acq_rel) != 1) return;
    bool finish = false;
    grpc::Status status;
    {
      absl::MutexLock lock(&mu_);
      --outstanding_;
      WriteReadyLocked();
      finish = MaybeFinishLocked(&status);
    }
    if (finish) FinishOutsideTheLock(status);
  }

  // The server is stopping (Gate::Stop, after every session was closed):
  // once the answers of what was sent are written, the stream ends with
  // UNAVAILABLE, the code on which agents reconnect, rather than being
  // cancelled when the server's grace runs out. Runs outside reactions;
  // OnDone waits for it in UnregisterStream.
  void Stop() {
    grpc::Status status;
    bool finish = false;
    {
      absl::MutexLock lock(&mu_);
      stopping_ = true;
      finish = MaybeFinishLocked(&status);
    }
    if (finish) FinishOutsideTheLock(status);
  }

  // Starts writing the oldest batch if it is complete.
  void WriteReadyLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (writing_ || broken_ || finished_ || batches_.empty() ||
        batches_.front()->remaining.load(std::memory_order_acquire) > 0) {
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
    if (stopping_ && batches_.empty()) {
      finished_ = true;
      *status = grpc::Status(grpc::StatusCode::UNAVAILABLE,
                             "the server is shutting down; reconnect to a "
                             "running server");
      return true;
    }
    return false;
  }
  // Finish, called without mu_ (from Complete or Stop, maybe on a thread
  // of a session or of the server's stop): under finish_mu_, which OnDone
  // takes too. A bidi reactor's OnDone is never run inside Finish, so
  // this cannot deadlock.
  void FinishOutsideTheLock(const grpc::Status& status) {
    absl::MutexLock lock(&finish_mu_);
    Finish(status);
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
  // SubmitAll's run of one session's admitted experiments, and their
  // indices in the batch.
  std::vector<const v1::Experiment*> run_;
  std::vector<int> run_indices_;
  absl::Mutex mu_;
  absl::Mutex finish_mu_;  // see FinishOutsideTheLock
  // The batch the read in progress fills.
  std::shared_ptr<Batch> next_;
  std::vector<std::shared_ptr<Batch>> spare_ ABSL_GUARDED_BY(mu_);
  size_t first_block_ ABSL_GUARDED_BY(mu_) = kFirstBlock;
  std::deque<std::shared_ptr<Batch>> batches_ ABSL_GUARDED_BY(mu_);
  // Batches submitted whose outcomes are not all in.
  int64_t outstanding_ ABSL_GUARDED_BY(mu_) = 0;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool reads_done_ ABSL_GUARDED_BY(mu_) = false;
  bool read_paused_ ABSL_GUARDED_BY(mu_) = false;
  bool broken_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t stop_handle_ = 0;  // set in the constructor, read in OnDone
};

}  // namespace

grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                        v1::ExperimentStreamResponse>*
NewExperimentStreamReactor(Registry* registry, Gate* gate,
                           std::string connection, uint32_t max_batch) {
  return new ExperimentStreamReactor(registry, gate, std::move(connection),
                                     max_batch);
}

}  // namespace umwelt::service
