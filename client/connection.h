// Connecting to an umwelt server and calling it: the command-line flags
// every client shares (--server, TLS, tokens), the channel, and one typed
// method per RPC, each with its deadline, the token it needs and its error
// mapped to an absl::Status that names the server.
//
//   ConnectionFlags flags;                 // a tool's command line
//   AddConnectionFlags(app, &flags);         // --server --tls-ca … tokens
//   …parse…
//   auto options = ResolveConnection(flags, absl::Seconds(10));
//   if (!options.ok()) return options.status();  // names the bad file
//   auto conn = Connection::Open(*options);  // checks the server's protocol
//   if (!conn.ok()) return conn.status();  // names the server and the cause
//   absl::StatusOr<v1::SessionInfo> info = (*conn)->GetSession(id);
//
// A Connection is immutable after Open; its methods may be called from any
// thread (gRPC stubs are thread-safe).
#ifndef UMWELT_CLIENT_CONNECTION_H_
#define UMWELT_CLIENT_CONNECTION_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/security/credentials.h"
#include "umwelt/v1/recording.grpc.pb.h"
#include "umwelt/v1/umwelt.grpc.pb.h"
#include "umwelt/version.h"

namespace umwelt::client {

// The protocol this client speaks, and the oldest revision of it that it
// can work with (GetServerInfoResponse.protocol_revision): this build's.
using ::umwelt::kProtocol;
using ::umwelt::kProtocolRevision;

// How the channel is secured: plaintext, or TLS (the server checked
// against a CA bundle, optionally a client certificate for mutual TLS).
enum class ChannelSecurity { kInsecure, kTls };

// TLS material, PEM text (not file names: ResolveConnection reads and
// checks the files once, so that making a channel cannot fail).
struct TlsCredentials {
  // CA bundle the server's certificate must chain to; empty: the system's
  // roots.
  std::string ca;
  // A client certificate chain and its key, for mutual TLS; both or none.
  std::string cert_chain;
  std::string private_key;
  // The name checked against the server's certificate instead of the host
  // of `server` (e.g. when connecting by IP address); empty: the host.
  std::string server_name;
};

struct ConnectOptions {
  // HOST:PORT of the server.
  std::string server = "127.0.0.1:50051";
  // The deadline of each unary call, including the connect-time check.
  absl::Duration timeout = absl::Seconds(10);
  ChannelSecurity security = ChannelSecurity::kInsecure;
  // Used when transport is kTls.
  TlsCredentials tls;
  // Sent as "authorization: Bearer …" with CreateSession and CloseSession
  // (AddAdminToken); empty: none.
  std::string admin_token;
  // Sent with StreamTicks (AddWatchToken) for sessions that need it;
  // empty: the admin token, if any.
  std::string watch_token;
  // For callers that handle broken connections themselves (the agent
  // harness): the channel gets a subchannel pool of its own, so that a
  // broken connection is not shared with other channels to the same
  // address, and retries connecting 100 ms to 1 s apart instead of after
  // gRPC's default backoff.
  bool isolated = false;
  // When set, makes the channel instead of a connection to `server`: an
  // embedded server's in-process channel (`server` then only names it).
  std::function<std::shared_ptr<grpc::Channel>()> channel;
};

// The connection flags of a command line, as given: file names, not yet
// read. AddConnectionFlags binds them; ResolveConnection reads the files.
struct ConnectionFlags {
  std::string address = "127.0.0.1:50051";  // --server HOST:PORT
  std::string tls_ca;                       // --tls-ca FILE
  bool tls = false;              // --tls: TLS with the system's roots
  std::string tls_cert;          // --tls-cert FILE (mutual TLS)
  std::string tls_key;           // --tls-key FILE
  std::string tls_server_name;   // --tls-server-name NAME
  std::string admin_token_file;  // --admin-token-file FILE
  std::string watch_token_file;  // --watch-token-file FILE
};

// Adds --server, --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name,
// --admin-token-file and --watch-token-file to `app`, bound to `*options`
// (which must outlive the parse). --tls-cert and --tls-key need each other.
void AddConnectionFlags(CLI::App& app, ConnectionFlags* options);

// The ConnectOptions of parsed flags, with each file read and checked:
// INVALID_ARGUMENT naming the flag and the file when one cannot be read,
// holds no PEM certificate or key, the key is not the certificate's, or a
// token file is empty. TLS is on when --tls, --tls-ca or --tls-cert is
// given.
absl::StatusOr<ConnectOptions> ResolveConnection(const ConnectionFlags& options,
                                                 absl::Duration timeout);

// Adds the admin token (if any) to a call's metadata; for CreateSession,
// CloseSession, ForkSession and ListRecordings.
void AddAdminToken(grpc::ClientContext* ctx, const ConnectOptions& options);
// Adds the watch token, else the admin token (if any); for StreamTicks and
// StreamRecording.
void AddWatchToken(grpc::ClientContext* ctx, const ConnectOptions& options);

// A new channel to options.server (isolated as options.isolated says).
// Connecting is lazy: nothing is sent until the first call. Received
// messages may be as large as 256 MiB (keyframes of large mazes).
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options);

// Sets `ctx`'s deadline to now + `timeout`.
void SetDeadline(grpc::ClientContext* ctx, absl::Duration timeout);

// Whether a server that answered `info` can be used by this client:
// FAILED_PRECONDITION naming `server` when its protocol is not kProtocol
// or its revision is older than kProtocolRevision.
absl::Status CheckServerInfo(const v1::GetServerInfoResponse& info,
                             absl::string_view server);

// The status of a failed call to `server`, with its code and the server's
// sentence kept, and the message prefixed so that a person can tell which
// server did not answer: UNAVAILABLE becomes "cannot reach the umwelt
// server at HOST:PORT: …", DEADLINE_EXCEEDED "no answer from the umwelt
// server at HOST:PORT within 10s"; other codes pass through unchanged.
absl::Status CallError(const grpc::Status& status, absl::string_view server,
                       absl::Duration timeout);

// A server-streaming call in progress (StreamTicks, StreamRecording). It
// owns its context; Read() until it returns false, then Finish(). To stop
// early, Stop(). One thread reads it at a time.
template <typename Message>
class StreamReader {
 public:
  using Start = std::function<std::unique_ptr<grpc::ClientReader<Message>>(
      grpc::ClientContext*)>;
  // Starts the call with `start` on a context with `deadline` and the
  // metadata `prepare` adds. `error` maps a failed status (CallError).
  StreamReader(absl::Time deadline,
               const std::function<void(grpc::ClientContext*)>& prepare,
               const Start& start,
               std::function<absl::Status(const grpc::Status&)> error)
      : error_(std::move(error)) {
    ctx_.set_deadline(absl::ToChronoTime(deadline));
    prepare(&ctx_);
    reader_ = start(&ctx_);
  }
  StreamReader(const StreamReader&) = delete;
  StreamReader& operator=(const StreamReader&) = delete;

  // The next message; false at the end of the stream (or on an error).
  bool Read(Message* message) { return reader_->Read(message); }
  // After Read returned false: how the call ended (OK, or the mapped
  // error).
  absl::Status Finish() {
    const grpc::Status status = reader_->Finish();
    return status.ok() ? absl::OkStatus() : error_(status);
  }
  // Ends the call before its end (cancels it, discards what is still on
  // its way and collects its status).
  void Stop() {
    ctx_.TryCancel();
    Message rest;
    while (reader_->Read(&rest)) {
    }
    static_cast<void>(reader_->Finish());  // CANCELLED: we stopped it
  }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<Message>> reader_;
  const std::function<absl::Status(const grpc::Status&)> error_;
};

// What the server's health service (grpc.health.v1) says of the server.
enum class Health { kServing, kNotServing, kUnknown };

class Connection {
 public:
  // Makes the channel and calls GetServerInfo with options.timeout.
  // Errors: UNAVAILABLE (nothing listens there), DEADLINE_EXCEEDED (no
  // answer in time), UNIMPLEMENTED (something that is not an umwelt
  // server), FAILED_PRECONDITION (see CheckServerInfo); every message
  // names the server.
  static absl::StatusOr<std::unique_ptr<Connection>> Open(
      const ConnectOptions& options);
  // A connection that makes no call now (a new channel after a broken
  // one, to a server already checked; or the health check, which must
  // work on a server that does not speak umwelt.v1 yet). server_info() is
  // empty.
  static std::unique_ptr<Connection> Unchecked(const ConnectOptions& options);

  const ConnectOptions& options() const { return options_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  // The server's answer at Open.
  const v1::GetServerInfoResponse& server_info() const { return info_; }

  // The RPCs. Each call's deadline is options().timeout; the admin token
  // goes with CreateSession, CloseSession, ForkSession and ListRecordings,
  // the watch token (else the admin token) with the streams. Errors are the
  // server's (its code and sentence) or CallError's.
  absl::StatusOr<v1::GetServerInfoResponse> GetServerInfo() const;
  absl::StatusOr<Health> CheckHealth() const;
  absl::StatusOr<v1::CreateSessionResponse> CreateSession(
      const v1::SessionConfig& config) const;
  absl::StatusOr<v1::SessionInfo> GetSession(
      const std::string& session_id) const;
  // Every session; or, with a request, those it names (revision 2).
  absl::StatusOr<v1::ListSessionsResponse> ListSessions(
      const v1::ListSessionsRequest& request = {}) const;
  // The session as it is after the call.
  absl::StatusOr<v1::SessionInfo> CloseSession(
      const std::string& session_id) const;
  absl::StatusOr<v1::JoinResponse> Join(const v1::JoinRequest& request) const;
  absl::StatusOr<v1::AgentScore> Leave(const std::string& session_id,
                                       const std::string& agent_id,
                                       const std::string& agent_token) const;
  absl::StatusOr<v1::ListRecordingsResponse> ListRecordings() const;
  absl::StatusOr<v1::ForkSessionResponse> ForkSession(
      const v1::ForkSessionRequest& request) const;
  // Server-streaming calls that end at `deadline` at the latest.
  std::unique_ptr<StreamReader<v1::StreamTicksResponse>> StreamTicks(
      const v1::StreamTicksRequest& request, absl::Time deadline) const;
  std::unique_ptr<StreamReader<v1::StreamRecordingResponse>> StreamRecording(
      const v1::StreamRecordingRequest& request, absl::Time deadline) const;

  // The agent service's stub, for ExperimentStream (whose callers drive
  // the bidirectional stream themselves) and tests.
  v1::AgentService::Stub& agents() const { return *agents_; }

  // CallError for this connection's server and timeout.
  absl::Status Error(const grpc::Status& status) const {
    return CallError(status, options_.server, options_.timeout);
  }

 private:
  explicit Connection(const ConnectOptions& options);
  // A unary call with a fresh context: deadline, `token` metadata, and the
  // status mapped by Error().
  template <typename Call>
  absl::Status Unary(void (*token)(grpc::ClientContext*, const ConnectOptions&),
                     Call call) const;

  ConnectOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  v1::GetServerInfoResponse info_;
  std::unique_ptr<v1::ServerService::Stub> server_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
  std::unique_ptr<v1::RecordingService::Stub> recordings_;
};

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_CONNECTION_H_
