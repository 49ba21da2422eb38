#include "agents/harness/grpc_link.h"

#include <grpc/grpc.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <set>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/completion_queue.h"
#include "grpcpp/support/async_stream.h"
#include "spdlog/spdlog.h"
#include "wire/status.h"

namespace umwelt::harness {
namespace {

// Codes after which resending the same experiment on a new stream can
// succeed: the connection or the call broke, or the server is restarting.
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

}  // namespace

// One ExperimentStream call on its own completion queue, driven
// synchronously with a deadline on every operation.
class GrpcLink::Stream {
 public:
  using Call =
      grpc::ClientAsyncReaderWriterInterface<v1::ExperimentStreamRequest,
                                             v1::ExperimentStreamResponse>;

  Stream(v1::AgentService::Stub& stub, absl::Duration lifetime) {
    client::SetDeadline(&ctx_, lifetime);
    call_ = stub.PrepareAsyncExperimentStream(&ctx_, &cq_);
    call_->StartCall(Tag(kStart));
    pending_.insert(kStart);
  }

  ~Stream() {
    if (!finished_) Finish(End::kCancel, absl::Seconds(1));
    cq_.Shutdown();
    void* tag;
    bool ok;
    while (cq_.Next(&tag, &ok)) {
    }
  }

  // Waits for the call to start; false when it could not.
  bool Started(absl::Duration timeout) {
    return Await(kStart, absl::Now() + timeout).value_or(false);
  }

  bool Write(const v1::ExperimentStreamRequest& request,
             absl::Duration timeout) {
    call_->Write(request, Tag(kWrite));
    pending_.insert(kWrite);
    return Await(kWrite, absl::Now() + timeout).value_or(false);
  }

  enum class ReadOutcome { kMessage, kClosed, kTimeout, kInterrupted };
  // Waits in slices, so that `interrupted` (may be null) is noticed soon.
  ReadOutcome Read(v1::ExperimentStreamResponse* response,
                   absl::Duration timeout,
                   const std::atomic<bool>* interrupted) {
    call_->Read(response, Tag(kRead));
    pending_.insert(kRead);
    const absl::Time deadline = absl::Now() + timeout;
    while (true) {
      const absl::Time slice =
          std::min(deadline, absl::Now() + absl::Milliseconds(200));
      std::optional<bool> ok = Await(kRead, slice);
      if (ok.has_value()) {
        return *ok ? ReadOutcome::kMessage : ReadOutcome::kClosed;
      }
      if (interrupted != nullptr && interrupted->load()) {
        return ReadOutcome::kInterrupted;
      }
      if (absl::Now() >= deadline) return ReadOutcome::kTimeout;
    }
  }

  void Cancel() { ctx_.TryCancel(); }

  // How Finish ends the call.
  enum class End {
    kOrderly,  // tell the server no more requests follow, then finish
    kFailed,   // an operation failed: collect the status the call ended with
    kCancel,   // cancel first (the status is then CANCELLED)
  };
  // Ends the call and returns its status. Whatever the mode, the call is
  // cancelled when it does not end within `timeout`.
  grpc::Status Finish(End end, absl::Duration timeout) {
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

 private:
  enum Op : intptr_t { kStart = 1, kWrite, kRead, kWritesDone, kFinish };
  static void* Tag(Op op) { return reinterpret_cast<void*>(op); }

  // Waits until `op` completes and returns its ok bit; nullopt when the
  // deadline passes first (the operation stays outstanding). Other
  // operations that complete meanwhile are recorded as done.
  std::optional<bool> Await(Op op, absl::Time deadline) {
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

  grpc::ClientContext ctx_;
  grpc::CompletionQueue cq_;
  std::unique_ptr<Call> call_;
  std::set<Op> pending_;
  bool finished_ = false;
};

namespace {

GrpcLinkOptions Isolated(GrpcLinkOptions options) {
  options.connect.isolated = true;
  return options;
}

}  // namespace

GrpcLink::GrpcLink(std::string session_id,
                   std::unique_ptr<client::Connection> connection,
                   GrpcLinkOptions options)
    : session_id_(std::move(session_id)),
      options_(Isolated(std::move(options))),
      conn_(std::move(connection)) {}

GrpcLink::~GrpcLink() {
  if (stream_ != nullptr) {
    grpc::Status status =
        stream_->Finish(Stream::End::kOrderly, options_.connect.timeout);
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      spdlog::debug("closing the experiment stream: {}",
                    wire::Describe(status));
    }
  }
}

absl::StatusOr<v1::JoinResponse> GrpcLink::Join(v1::JoinRequest request) {
  request.set_session_id(session_id_);
  auto response = conn_->Join(request);
  if (response.ok()) {
    started_ = response->status() != v1::EPISODE_STATUS_WAITING;
  }
  return response;
}

absl::StatusOr<v1::SessionInfo> GrpcLink::GetSession() {
  absl::Time give_up = absl::InfiniteFuture();
  for (int attempt = 1;; ++attempt) {
    absl::StatusOr<v1::SessionInfo> info = conn_->GetSession(session_id_);
    if (info.ok()) {
      if (info->status() != v1::EPISODE_STATUS_WAITING) started_ = true;
      const v1::Clock& clock = info->config().clock();
      tick_deadline_ = clock.mode() == v1::CLOCK_MODE_REALTIME
                           ? absl::Milliseconds(clock.period_ms())
                           : absl::Milliseconds(clock.deadline_ms());
      return info;
    }
    const absl::Status& error = info.status();
    if (error.code() != absl::StatusCode::kUnavailable) return error;
    if (attempt == 1) give_up = absl::Now() + options_.resume.give_up_after;
    CloseStream();
    if (!Reconnect(attempt, give_up, error)) return error;
  }
}

absl::Status GrpcLink::Leave(const std::string& agent_id,
                             const std::string& agent_token) {
  return conn_->Leave(session_id_, agent_id, agent_token).status();
}

absl::StatusOr<v1::Result> GrpcLink::Enact(const v1::Experiment& e) {
  absl::Time give_up = absl::InfiniteFuture();
  for (int attempt = 1;; ++attempt) {
    bool transient = false;
    absl::StatusOr<v1::Result> result = TryEnact(e, &transient);
    if (!transient) {
      if (result.ok()) started_ = true;
      return result;
    }
    CloseStream();
    if (attempt == 1) give_up = absl::Now() + options_.resume.give_up_after;
    if (!Reconnect(attempt, give_up, result.status())) {
      return absl::UnavailableError(
          absl::StrCat("lost the connection to the umwelt server at ",
                       options_.connect.server, " and could not resume (tick ",
                       e.tick(), ", seq ", e.seq(), ") after ", attempt - 1,
                       " reconnection(s): ", result.status().message()));
    }
  }
}

absl::StatusOr<v1::Result> GrpcLink::TryEnact(const v1::Experiment& e,
                                              bool* transient) {
  const absl::Duration rpc_timeout = options_.connect.timeout;
  // A failed stream operation: the call's status says why.
  auto broken = [&](absl::string_view what) -> absl::Status {
    grpc::Status status = stream_->Finish(Stream::End::kFailed, rpc_timeout);
    stream_.reset();
    absl::Status s = conn_->Error(status);
    if (s.ok()) {
      s = absl::UnavailableError(
          absl::StrCat("the server ended the experiment stream ", what));
    } else {
      s = absl::Status(s.code(), absl::StrCat("the experiment stream broke ",
                                              what, ": ", s.message()));
    }
    *transient = Transient(s.code());
    return s;
  };

  if (stream_ == nullptr) {
    stream_ =
        std::make_unique<Stream>(conn_->agents(), options_.stream_lifetime);
    if (!stream_->Started(rpc_timeout)) return broken("at its start");
  }
  const auto fault =
      options_.fault ? options_.fault(e) : GrpcLinkOptions::Fault::kNone;
  if (fault == GrpcLinkOptions::Fault::kBeforeWrite) {
    stream_->Cancel();
    return broken("before the write (test fault)");
  }
  v1::ExperimentStreamRequest request;
  *request.add_experiments() = e;
  if (!stream_->Write(request, rpc_timeout)) return broken("on a write");
  if (fault == GrpcLinkOptions::Fault::kAfterWrite) stream_->Cancel();
  v1::ExperimentStreamResponse response;
  const absl::Duration wait = ResultTimeout();
  switch (stream_->Read(&response, wait, options_.interrupted)) {
    case Stream::ReadOutcome::kInterrupted:
      stream_->Finish(Stream::End::kCancel, rpc_timeout);
      stream_.reset();
      return absl::CancelledError(absl::StrCat(
          "interrupted while waiting for the result of tick ", e.tick()));
    case Stream::ReadOutcome::kTimeout:
      stream_->Finish(Stream::End::kCancel, rpc_timeout);
      stream_.reset();
      *transient = true;
      return absl::DeadlineExceededError(
          absl::StrCat("no result for tick ", e.tick(), " within ",
                       absl::FormatDuration(wait)));
    case Stream::ReadOutcome::kClosed:
      return broken("before answering");
    case Stream::ReadOutcome::kMessage:
      break;
  }
  if (response.outcomes_size() != 1) {
    return absl::InternalError(
        absl::StrCat("the server answered a request of 1 experiment with ",
                     response.outcomes_size(), " outcomes"));
  }
  const v1::ExperimentOutcome& outcome = response.outcomes(0);
  if (outcome.has_error()) {
    const auto code = static_cast<absl::StatusCode>(outcome.error().code());
    *transient = code == absl::StatusCode::kUnavailable;
    return absl::Status(code, outcome.error().message());
  }
  return outcome.result();
}

bool GrpcLink::Reconnect(int attempt, absl::Time give_up,
                         const absl::Status& why) {
  const absl::Time now = absl::Now();
  if (attempt > options_.resume.max_attempts || now >= give_up) return false;
  absl::Duration wait = options_.resume.initial_backoff;
  for (int i = 1; i < attempt && wait < options_.resume.max_backoff; ++i) {
    wait *= 2;
  }
  wait = std::min({wait, options_.resume.max_backoff, give_up - now});
  spdlog::warn("{}: {}; reconnecting in {} (attempt {} of {})",
               absl::StatusCodeToString(why.code()), std::string(why.message()),
               absl::FormatDuration(wait), attempt,
               options_.resume.max_attempts);
  absl::SleepFor(wait);
  conn_ = client::Connection::Unchecked(options_.connect);
  ++reconnects_;
  return true;
}

absl::Duration GrpcLink::ResultTimeout() const {
  return started_ ? options_.result_timeout + tick_deadline_
                  : options_.start_timeout;
}

void GrpcLink::CloseStream() {
  if (stream_ == nullptr) return;
  stream_->Finish(Stream::End::kCancel, options_.connect.timeout);
  stream_.reset();
}

}  // namespace umwelt::harness
