#include "agents/harness/experiment_stream.h"

#include <algorithm>

#include "absl/time/clock.h"

namespace umwelt::harness {

bool Transient(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kCancelled:
    case absl::StatusCode::kDeadlineExceeded:
    case absl::StatusCode::kAborted:
    case absl::StatusCode::kInternal:  // e.g. a reset HTTP/2 stream
    case absl::StatusCode::kUnknown:
      return true;
    default:
      return false;
  }
}

ExperimentStream::ExperimentStream(v1::AgentService::Stub& stub,
                                   absl::Duration lifetime) {
  ctx_.set_deadline(absl::ToChronoTime(absl::Now() + lifetime));
  call_ = stub.PrepareAsyncExperimentStream(&ctx_, &cq_);
  call_->StartCall(Tag(kStart));
  pending_.insert(kStart);
}

ExperimentStream::~ExperimentStream() {
  if (!finished_) Finish(End::kCancel, absl::Seconds(1));
  cq_.Shutdown();
  void* tag;
  bool ok;
  while (cq_.Next(&tag, &ok)) {
  }
}

bool ExperimentStream::Started(absl::Duration timeout,
                               const std::atomic<bool>* interrupted) {
  return AwaitSliced(kStart, absl::Now() + timeout, interrupted) ==
         ReadOutcome::kMessage;
}

bool ExperimentStream::Write(const v1::ExperimentStreamRequest& request,
                             absl::Duration timeout,
                             const std::atomic<bool>* interrupted) {
  call_->Write(request, Tag(kWrite));
  pending_.insert(kWrite);
  return AwaitSliced(kWrite, absl::Now() + timeout, interrupted) ==
         ReadOutcome::kMessage;
}

ExperimentStream::ReadOutcome ExperimentStream::Read(
    v1::ExperimentStreamResponse* response, absl::Duration timeout,
    const std::atomic<bool>* interrupted) {
  call_->Read(response, Tag(kRead));
  pending_.insert(kRead);
  return AwaitSliced(kRead, absl::Now() + timeout, interrupted);
}

ExperimentStream::ReadOutcome ExperimentStream::AwaitSliced(
    Op op, absl::Time deadline, const std::atomic<bool>* interrupted) {
  while (true) {
    const absl::Time slice =
        std::min(deadline, absl::Now() + absl::Milliseconds(100));
    std::optional<bool> ok = Await(op, slice);
    if (ok.has_value()) {
      return *ok ? ReadOutcome::kMessage : ReadOutcome::kClosed;
    }
    if (interrupted != nullptr && interrupted->load()) {
      return ReadOutcome::kInterrupted;
    }
    if (absl::Now() >= deadline) return ReadOutcome::kTimeout;
  }
}

grpc::Status ExperimentStream::Finish(End end, absl::Duration timeout) {
  finished_ = true;
  const absl::Time deadline = absl::Now() + timeout;
  if (end == End::kOrderly && pending_.empty()) {
    call_->WritesDone(Tag(kWritesDone));
    pending_.insert(kWritesDone);
    if (!Await(kWritesDone, deadline).has_value()) ctx_.TryCancel();
  } else if (end == End::kCancel || !pending_.empty()) {
    ctx_.TryCancel();
  }
  // Operations still outstanding complete promptly once cancelled.
  while (!pending_.empty()) {
    if (!Await(*pending_.begin(), deadline).has_value()) {
      ctx_.TryCancel();
      Await(*pending_.begin(), absl::InfiniteFuture());
    }
  }
  grpc::Status status;
  call_->Finish(&status, Tag(kFinish));
  pending_.insert(kFinish);
  if (!Await(kFinish, deadline).has_value()) {
    ctx_.TryCancel();
    Await(kFinish, absl::InfiniteFuture());
  }
  return status;
}

std::optional<bool> ExperimentStream::Await(Op op, absl::Time deadline) {
  if (pending_.count(op) == 0) return false;
  while (true) {
    void* tag = nullptr;
    bool ok = false;
    const auto status =
        deadline == absl::InfiniteFuture()
            ? (cq_.Next(&tag, &ok) ? grpc::CompletionQueue::GOT_EVENT
                                   : grpc::CompletionQueue::SHUTDOWN)
            : cq_.AsyncNext(&tag, &ok, absl::ToChronoTime(deadline));
    if (status == grpc::CompletionQueue::TIMEOUT) return std::nullopt;
    if (status == grpc::CompletionQueue::SHUTDOWN) return false;
    const Op done = static_cast<Op>(reinterpret_cast<intptr_t>(tag));
    pending_.erase(done);
    if (done == op) return ok;
  }
}

}  // namespace umwelt::harness
