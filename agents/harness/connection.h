// Reaching an umwelt server from an agent: the client library's channels,
// deadlines and call errors (client/connection.h), with the options and
// the connect-time compatibility check (GetServerInfo) worded for agents.
//
//   ConnectOptions options{.server = "127.0.0.1:50051"};
//   auto channel = MakeChannel(options);
//   absl::StatusOr<v1::GetServerInfoResponse> info =
//       CheckServer(channel, options);
//   if (!info.ok()) … // names the server and what is wrong with it
//
// Pure functions apart from the calls they make; safe from any thread.
#ifndef UMWELT_AGENTS_HARNESS_CONNECTION_H_
#define UMWELT_AGENTS_HARNESS_CONNECTION_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "client/connection.h"
#include "grpcpp/channel.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::harness {

// The protocol the agents speak and the oldest revision they work with
// (the client library's).
using client::kProtocol;
inline constexpr uint32_t kMinProtocolRevision = client::kProtocolRevision;

// How channels are secured (see client::Transport).
using client::Transport;

struct ConnectOptions {
  // HOST:PORT of the server.
  std::string server = "127.0.0.1:50051";
  Transport transport = Transport::kInsecure;
  // TLS material (transport kTls) and tokens, as client::ConnectOptions.
  client::TlsCredentials tls;
  std::string admin_token;  // sent with CreateSession
  std::string watch_token;  // sent with StreamTicks
  // The deadline of every unary call.
  absl::Duration rpc_timeout = absl::Seconds(10);
};

// The agent's options for the client library's (client::ResolveConnection
// of the command line), with `rpc_timeout` as the deadline.
ConnectOptions FromClientOptions(const client::ConnectOptions& options);

// The client library's options for `options`, isolated
// (client::ConnectOptions::isolated): the harness reconnects on its own.
client::ConnectOptions ClientOptions(const ConnectOptions& options);

// A new channel of its own (never sharing a subchannel with earlier
// channels: after a broken connection the harness starts afresh), which
// retries connecting promptly. Connecting is lazy.
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options);

// Sets the deadline of `ctx` to now + `timeout`.
using client::SetDeadline;

// A failed call's status with the server named: "cannot reach the umwelt
// server at HOST:PORT: …" (UNAVAILABLE), "no answer from the umwelt server
// at HOST:PORT within 10s" (DEADLINE_EXCEEDED); the code is kept, and
// other codes keep the server's own sentence.
using client::CallError;

// FAILED_PRECONDITION naming `server` when `info` is not from a server of
// kProtocol at revision kMinProtocolRevision or later. The same check as
// client::CheckServerInfo, worded for an agent ("… has revision 0 of
// umwelt.v1; this agent needs revision 1 or later: upgrade the server").
absl::Status CheckCompatible(const v1::GetServerInfoResponse& info,
                             absl::string_view server);

// Calls GetServerInfo on `channel` with options.rpc_timeout
// (client::FetchServerInfo) and checks the answer (CheckCompatible).
// UNIMPLEMENTED when what answers is not an umwelt server.
absl::StatusOr<v1::GetServerInfoResponse> CheckServer(
    const std::shared_ptr<grpc::Channel>& channel,
    const ConnectOptions& options);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CONNECTION_H_
