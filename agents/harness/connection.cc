#include "agents/harness/connection.h"

#include "absl/strings/str_cat.h"

namespace umwelt::harness {

ConnectOptions FromClientOptions(const client::ConnectOptions& options) {
  return ConnectOptions{.server = options.server,
                        .transport = options.transport,
                        .tls = options.tls,
                        .admin_token = options.admin_token,
                        .watch_token = options.watch_token,
                        .rpc_timeout = options.timeout};
}

client::ConnectOptions ClientOptions(const ConnectOptions& options) {
  return client::ConnectOptions{.server = options.server,
                                .timeout = options.rpc_timeout,
                                .transport = options.transport,
                                .tls = options.tls,
                                .admin_token = options.admin_token,
                                .watch_token = options.watch_token,
                                .isolated = true};
}

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options) {
  return client::MakeChannel(ClientOptions(options));
}

absl::Status CheckCompatible(const v1::GetServerInfoResponse& info,
                             absl::string_view server) {
  if (info.protocol() != kProtocol) {
    return absl::FailedPreconditionError(
        absl::StrCat("the server at ", server, " speaks protocol '",
                     info.protocol(), "', but this agent speaks ", kProtocol));
  }
  if (info.protocol_revision() < kMinProtocolRevision) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the server at ", server, " (umwelt-server ", info.server_version(),
        ") has revision ", info.protocol_revision(), " of ", kProtocol,
        "; this agent needs revision ", kMinProtocolRevision,
        " or later: upgrade the server"));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::GetServerInfoResponse> CheckServer(
    const std::shared_ptr<grpc::Channel>& channel,
    const ConnectOptions& options) {
  auto info = client::FetchServerInfo(channel, ClientOptions(options));
  if (!info.ok()) return info.status();
  if (absl::Status s = CheckCompatible(*info, options.server); !s.ok()) {
    return s;
  }
  return info;
}

}  // namespace umwelt::harness
