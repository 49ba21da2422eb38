#include "agents/harness/grpc_link.h"

#include <grpc/grpc.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"
#include "wire/status.h"

namespace umwelt::harness {

namespace {

GrpcLinkOptions Isolated(GrpcLinkOptions options) {
  options.connect.isolated = true;
  return options;
}

// Sleeps for `wait`, in slices short enough that a stop signal ends it
// within 20 ms; false when `interrupted` (may be null) was set.
bool SleepUnlessInterrupted(absl::Duration wait,
                            const std::atomic<bool>* interrupted) {
  const absl::Time until = absl::Now() + wait;
  for (absl::Time now = absl::Now(); now < until; now = absl::Now()) {
    if (interrupted != nullptr && interrupted->load()) return false;
    absl::SleepFor(std::min(until - now, absl::Milliseconds(20)));
  }
  return interrupted == nullptr || !interrupted->load();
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
    grpc::Status status = stream_->Finish(ExperimentStream::End::kOrderly,
                                          options_.connect.timeout);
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
    if (absl::Status s = Reconnect(attempt, give_up, error); !s.ok()) {
      return absl::IsCancelled(s) ? s : error;
    }
  }
}

absl::Status GrpcLink::Leave(const std::string& agent_id,
                             const std::string& agent_token) {
  if (options_.interrupted != nullptr && options_.interrupted->load()) {
    // After a stop signal the program has a second to end: a server that
    // does not answer at once is not waited for.
    client::ConnectOptions quick = options_.connect;
    quick.timeout = std::min(quick.timeout, absl::Milliseconds(500));
    return client::Connection::Unchecked(quick)
        ->Leave(session_id_, agent_id, agent_token)
        .status();
  }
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
    if (absl::Status s = Reconnect(attempt, give_up, result.status());
        !s.ok()) {
      if (absl::IsCancelled(s)) return s;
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
    grpc::Status status =
        stream_->Finish(ExperimentStream::End::kFailed, rpc_timeout);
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
    stream_ = std::make_unique<ExperimentStream>(conn_->agents(),
                                                 options_.stream_lifetime);
    if (!stream_->Started(rpc_timeout, options_.interrupted)) {
      return broken("at its start");
    }
  }
  const auto fault =
      options_.fault ? options_.fault(e) : GrpcLinkOptions::Fault::kNone;
  if (fault == GrpcLinkOptions::Fault::kBeforeWrite) {
    stream_->Cancel();
    return broken("before the write (test fault)");
  }
  v1::ExperimentStreamRequest request;
  *request.add_experiments() = e;
  if (!stream_->Write(request, rpc_timeout, options_.interrupted)) {
    return broken("on a write");
  }
  if (fault == GrpcLinkOptions::Fault::kAfterWrite) stream_->Cancel();
  v1::ExperimentStreamResponse response;
  const absl::Duration wait = ResultTimeout();
  switch (stream_->Read(&response, wait, options_.interrupted)) {
    case ExperimentStream::ReadOutcome::kInterrupted:
      stream_->Finish(ExperimentStream::End::kCancel, rpc_timeout);
      stream_.reset();
      return absl::CancelledError(absl::StrCat(
          "interrupted while waiting for the result of tick ", e.tick()));
    case ExperimentStream::ReadOutcome::kTimeout:
      stream_->Finish(ExperimentStream::End::kCancel, rpc_timeout);
      stream_.reset();
      *transient = true;
      return absl::DeadlineExceededError(
          absl::StrCat("no result for tick ", e.tick(), " within ",
                       absl::FormatDuration(wait)));
    case ExperimentStream::ReadOutcome::kClosed:
      return broken("before answering");
    case ExperimentStream::ReadOutcome::kMessage:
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

absl::Status GrpcLink::Reconnect(int attempt, absl::Time give_up,
                                 const absl::Status& why) {
  const absl::Time now = absl::Now();
  if (attempt > options_.resume.max_attempts || now >= give_up) {
    return absl::UnavailableError("no reconnection left");
  }
  absl::Duration wait = options_.resume.initial_backoff;
  for (int i = 1; i < attempt && wait < options_.resume.max_backoff; ++i) {
    wait *= 2;
  }
  wait = std::min({wait, options_.resume.max_backoff, give_up - now});
  spdlog::warn("{}: {}; reconnecting in {} (attempt {} of {})",
               absl::StatusCodeToString(why.code()), std::string(why.message()),
               absl::FormatDuration(wait), attempt,
               options_.resume.max_attempts);
  if (!SleepUnlessInterrupted(wait, options_.interrupted)) {
    return absl::CancelledError(
        absl::StrCat("interrupted while waiting to reconnect (attempt ",
                     attempt, " of ", options_.resume.max_attempts, ")"));
  }
  conn_ = client::Connection::Unchecked(options_.connect);
  ++reconnects_;
  return absl::OkStatus();
}

absl::Duration GrpcLink::ResultTimeout() const {
  return started_ ? options_.result_timeout + tick_deadline_
                  : options_.start_timeout;
}

void GrpcLink::CloseStream() {
  if (stream_ == nullptr) return;
  stream_->Finish(ExperimentStream::End::kCancel, options_.connect.timeout);
  stream_.reset();
}

}  // namespace umwelt::harness
