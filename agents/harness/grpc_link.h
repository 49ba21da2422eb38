// A SessionLink over gRPC that survives broken connections.
//
// Experiments go over one ExperimentStream, one request per tick. When the
// stream breaks (UNAVAILABLE, a reset connection, no Result within the
// result timeout, the stream's own deadline) the link makes a new channel,
// opens a new stream and sends the unanswered experiment again with the same
// agent token, tick and seq: the server applies an experiment once and
// answers a repeat with the same Result, so the agent resumes exactly where
// it was. Attempts are bounded (ResumeOptions), with exponential backoff,
// and one experiment's resumption gives up after an overall deadline.
//
// Unary calls carry ConnectOptions::timeout as their deadline. Of them
// only GetSession, which changes nothing, is retried like the stream; Join
// and Leave are sent once (a repeated Join would place a second body).
//
// Not thread-safe: one agent's thread uses a link.
#ifndef UMWELT_AGENTS_HARNESS_GRPC_LINK_H_
#define UMWELT_AGENTS_HARNESS_GRPC_LINK_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/time/time.h"
#include "agents/harness/experiment_stream.h"
#include "agents/harness/session_link.h"
#include "client/connection.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::harness {

struct ResumeOptions {
  // Reconnections tried for one experiment before giving up.
  int max_attempts = 8;
  // The wait before attempt k is initial_backoff * 2^(k-1), at most
  // max_backoff.
  absl::Duration initial_backoff = absl::Milliseconds(100);
  absl::Duration max_backoff = absl::Seconds(5);
  // One experiment's resumption gives up this long after its first failure,
  // whatever attempts remain.
  absl::Duration give_up_after = absl::Seconds(60);
};

struct GrpcLinkOptions {
  // The server, its TLS and tokens, and the deadline of unary calls. The
  // link makes its channels isolated (ConnectOptions::isolated) whatever
  // this says: it reconnects on its own.
  client::ConnectOptions connect;
  ResumeOptions resume;
  // The longest wait for one Result once the session runs, before the
  // stream is taken for dead. A lockstep session's tick deadline is added
  // once GetSession has shown it (a tick may wait that long for others).
  absl::Duration result_timeout = absl::Seconds(30);
  // The longest wait for the first Result while the session is still
  // waiting for its agents to join.
  absl::Duration start_timeout = absl::Minutes(30);
  // The deadline of each ExperimentStream call. A stream that reaches it
  // is replaced by a new one like a broken one (long runs use several).
  absl::Duration stream_lifetime = absl::Hours(1);
  // Test hook, asked before each experiment is sent (resends included):
  // kBeforeWrite breaks the stream (cancels the call) before the experiment
  // is written, so the server never sees it; kAfterWrite breaks it after the
  // write, before the Result is read, so the answer is lost. Either way the
  // link then resumes as after a lost connection.
  enum class Fault { kNone, kBeforeWrite, kAfterWrite };
  std::function<Fault(const v1::Experiment&)> fault;
  // When it points to true (a signal handler sets it), a wait for a Result
  // ends within a fifth of a second and Enact returns CANCELLED. Not owned.
  const std::atomic<bool>* interrupted = nullptr;
};

class GrpcLink final : public SessionLink {
 public:
  // `connection`: the connection to start with (the one the agent checked
  // the server on); replaced by new ones after a break.
  GrpcLink(std::string session_id,
           std::unique_ptr<client::Connection> connection,
           GrpcLinkOptions options);
  // Ends the stream in order (WritesDone, Finish), cancelling it if the
  // server does not answer within the connection's timeout.
  ~GrpcLink() override;
  GrpcLink(const GrpcLink&) = delete;
  GrpcLink& operator=(const GrpcLink&) = delete;

  const std::string& session_id() const override { return session_id_; }
  absl::StatusOr<v1::JoinResponse> Join(v1::JoinRequest request) override;
  absl::StatusOr<v1::Result> Enact(const v1::Experiment& e) override;
  absl::StatusOr<v1::SessionInfo> GetSession() override;
  absl::Status Leave(const std::string& agent_id,
                     const std::string& agent_token) override;
  uint64_t reconnects() const override { return reconnects_; }

 private:
  // One attempt: the outcome, or a transient failure (`transient` set).
  absl::StatusOr<v1::Result> TryEnact(const v1::Experiment& e, bool* transient);
  // Waits before attempt `attempt` (1-based) and makes a new channel: OK
  // to try again; CANCELLED when `interrupted` is set during the wait;
  // UNAVAILABLE when the attempts or the overall deadline are used up.
  absl::Status Reconnect(int attempt, absl::Time give_up,
                         const absl::Status& why);
  absl::Duration ResultTimeout() const;
  void CloseStream();

  const std::string session_id_;
  const GrpcLinkOptions options_;
  std::unique_ptr<client::Connection> conn_;
  std::unique_ptr<ExperimentStream> stream_;
  bool started_ = false;  // the session has been seen running
  absl::Duration tick_deadline_ = absl::ZeroDuration();
  uint64_t reconnects_ = 0;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_GRPC_LINK_H_
