// Reaching an umwelt server from an agent: channels (plaintext today, with a
// seam for TLS), deadlines, and the compatibility check every agent makes at
// connect (GetServerInfo).
//
//   ConnectOptions options{.server = "127.0.0.1:50051"};
//   absl::StatusOr<v1::GetServerInfoResponse> info = CheckServer(options);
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
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/security/credentials.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::harness {

// The protocol the agents speak and the oldest revision they work with.
inline constexpr char kProtocol[] = "umwelt.v1";
inline constexpr uint32_t kMinProtocolRevision = 1;

// How channels are secured. Only plaintext exists today; TLS will be
// another value here and another case in MakeCredentials().
enum class Transport { kInsecure };

struct ConnectOptions {
  // HOST:PORT of the server.
  std::string server = "127.0.0.1:50051";
  Transport transport = Transport::kInsecure;
  // The deadline of every unary call.
  absl::Duration rpc_timeout = absl::Seconds(10);
};

std::shared_ptr<grpc::ChannelCredentials> MakeCredentials(
    const ConnectOptions& options);
// A new channel (never one shared with earlier calls: after a broken
// connection the harness starts afresh). Connecting is lazy.
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options);

// Sets the deadline of `ctx` to now + `timeout`.
void SetDeadline(grpc::ClientContext* ctx, absl::Duration timeout);

// FAILED_PRECONDITION naming `server` when `info` is not from a server of
// kProtocol at revision kMinProtocolRevision or later.
absl::Status CheckCompatible(const v1::GetServerInfoResponse& info,
                             absl::string_view server);

// A failed call's status with the server named: "cannot reach the umwelt
// server at HOST:PORT: …" (UNAVAILABLE), "no answer from the umwelt server
// at HOST:PORT within 10s" (DEADLINE_EXCEEDED); the code is kept, and
// other codes keep the server's own sentence.
absl::Status CallError(const grpc::Status& status, absl::string_view server,
                       absl::Duration timeout);

// Calls GetServerInfo on `channel` with options.rpc_timeout and checks
// the answer (CheckCompatible). UNIMPLEMENTED when what answers is not an
// umwelt server.
absl::StatusOr<v1::GetServerInfoResponse> CheckServer(
    const std::shared_ptr<grpc::Channel>& channel,
    const ConnectOptions& options);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CONNECTION_H_
