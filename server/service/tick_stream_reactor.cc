#include "server/service/tick_stream_reactor.h"

#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "wire/status.h"

namespace umwelt::service {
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

grpc::ServerWriteReactor<v1::StreamTicksResponse>* NewTickStreamReactor(
    absl::StatusOr<std::shared_ptr<Session>> session,
    std::optional<uint64_t> from_tick) {
  auto* reactor = new TickStreamReactor();
  reactor->Begin(std::move(session), from_tick);
  return reactor;
}

}  // namespace umwelt::service
