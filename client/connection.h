// Connecting to an umwelt server: the command-line flags every client
// shares (--server, TLS, tokens), the channel, deadlines, and the check
// every client makes at connect (GetServerInfo: right protocol, recent
// enough revision).
//
//   ConnectionOptions flags;                 // a tool's command line
//   AddConnectionFlags(app, &flags);         // --server --tls-ca … tokens
//   …parse…
//   auto options = ResolveConnection(flags, absl::Seconds(10));
//   if (!options.ok()) return options.status();  // names the bad file
//   auto conn = Connection::Open(*options);
//   if (!conn.ok()) return conn.status();  // names the server and the cause
//   grpc::ClientContext ctx;
//   SetDeadline(&ctx, options.timeout);
//   (*conn)->sessions().GetSession(&ctx, request, &response);
//
// A Connection is immutable after Open; its stubs may be used from any
// thread (gRPC stubs are thread-safe).
#ifndef UMWELT_CLIENT_CONNECTION_H_
#define UMWELT_CLIENT_CONNECTION_H_

#include <cstdint>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/security/credentials.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::client {

// The protocol this client speaks, and the oldest revision of it that it
// can work with (GetServerInfoResponse.protocol_revision).
inline constexpr char kProtocol[] = "umwelt.v1";
inline constexpr uint32_t kProtocolRevision = 1;

// How the channel is secured: plaintext, or TLS (the server checked
// against a CA bundle, optionally a client certificate for mutual TLS).
enum class Transport { kInsecure, kTls };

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
  Transport transport = Transport::kInsecure;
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
};

// The connection flags of a command line, as given: file names, not yet
// read. AddConnectionFlags binds them; ResolveConnection reads the files.
struct ConnectionOptions {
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
void AddConnectionFlags(CLI::App& app, ConnectionOptions* options);

// The ConnectOptions of parsed flags, with each file read and checked:
// INVALID_ARGUMENT naming the flag and the file when one cannot be read,
// holds no PEM certificate or key, the key is not the certificate's, or a
// token file is empty. TLS is on when --tls, --tls-ca or --tls-cert is
// given.
absl::StatusOr<ConnectOptions> ResolveConnection(
    const ConnectionOptions& options, absl::Duration timeout);

// A channel for parsed flags: ResolveConnection, then MakeChannel.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(
    const ConnectionOptions& options, absl::Duration timeout);

// Adds the admin token (if any) to a call's metadata; for CreateSession
// and CloseSession.
void AddAdminToken(grpc::ClientContext* ctx, const ConnectOptions& options);
// Adds the watch token, else the admin token (if any); for StreamTicks.
void AddWatchToken(grpc::ClientContext* ctx, const ConnectOptions& options);

// The channel credentials for `options.transport`.
std::shared_ptr<grpc::ChannelCredentials> MakeCredentials(
    const ConnectOptions& options);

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

// Calls GetServerInfo on `channel` with options.timeout, without checking
// the answer (see CheckServerInfo). Errors: UNIMPLEMENTED naming
// options.server when what answers is not an umwelt server; CallError's
// otherwise.
absl::StatusOr<v1::GetServerInfoResponse> FetchServerInfo(
    const std::shared_ptr<grpc::Channel>& channel,
    const ConnectOptions& options);

class Connection {
 public:
  // Makes the channel and calls GetServerInfo with options.timeout.
  // Errors: UNAVAILABLE (nothing listens there), DEADLINE_EXCEEDED (no
  // answer in time), UNIMPLEMENTED (something that is not an umwelt
  // server), FAILED_PRECONDITION (see CheckServerInfo); every message
  // names the server.
  static absl::StatusOr<std::unique_ptr<Connection>> Open(
      const ConnectOptions& options);

  const ConnectOptions& options() const { return options_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  // The server's answer at connect.
  const v1::GetServerInfoResponse& server_info() const { return info_; }

  v1::ServerService::Stub& server() const { return *server_; }
  v1::SessionService::Stub& sessions() const { return *sessions_; }
  v1::AgentService::Stub& agents() const { return *agents_; }

  // CallError for this connection's server and timeout.
  absl::Status Error(const grpc::Status& status) const {
    return CallError(status, options_.server, options_.timeout);
  }

 private:
  Connection() = default;

  ConnectOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  v1::GetServerInfoResponse info_;
  std::unique_ptr<v1::ServerService::Stub> server_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
};

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_CONNECTION_H_
