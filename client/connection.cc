#include "client/connection.h"

#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/support/channel_arguments.h"
#include "server/wire/status.h"

namespace umwelt::client {

std::shared_ptr<grpc::ChannelCredentials> MakeCredentials(
    const ConnectOptions& options) {
  switch (options.transport) {
    case Transport::kInsecure:
      return grpc::InsecureChannelCredentials();
  }
  return grpc::InsecureChannelCredentials();
}

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  if (options.isolated) {
    // gRPC would otherwise share the subchannel (and a broken connection)
    // between channels to the same address.
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  }
  return grpc::CreateCustomChannel(options.server, MakeCredentials(options),
                                   args);
}

void SetDeadline(grpc::ClientContext* ctx, absl::Duration timeout) {
  ctx->set_deadline(absl::ToChronoTime(absl::Now() + timeout));
}

absl::Status CheckServerInfo(const v1::GetServerInfoResponse& info,
                             absl::string_view server) {
  if (info.protocol() != kProtocol) {
    return absl::FailedPreconditionError(
        absl::StrCat("the server at ", server, " speaks protocol '",
                     info.protocol(), "'; this client speaks ", kProtocol));
  }
  if (info.protocol_revision() < kProtocolRevision) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the server at ", server, " (umwelt-server ", info.server_version(),
        ") has protocol revision ", info.protocol_revision(), " of ", kProtocol,
        "; this client needs revision ", kProtocolRevision,
        " or later: upgrade the server"));
  }
  return absl::OkStatus();
}

absl::Status CallError(const grpc::Status& status, absl::string_view server,
                       absl::Duration timeout) {
  absl::Status s = wire::FromGrpc(status);
  switch (s.code()) {
    case absl::StatusCode::kUnavailable:
      return absl::UnavailableError(absl::StrCat(
          "cannot reach the umwelt server at ", server, ": ", s.message()));
    case absl::StatusCode::kDeadlineExceeded:
      return absl::DeadlineExceededError(absl::StrCat(
          "no answer from the umwelt server at ", server, " within ",
          absl::FormatDuration(timeout), " (", s.message(), ")"));
    default:
      return s;
  }
}

absl::StatusOr<v1::GetServerInfoResponse> FetchServerInfo(
    const std::shared_ptr<grpc::Channel>& channel,
    const ConnectOptions& options) {
  auto stub = v1::ServerService::NewStub(channel);
  grpc::ClientContext ctx;
  SetDeadline(&ctx, options.timeout);
  v1::GetServerInfoResponse info;
  grpc::Status status =
      stub->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &info);
  if (status.error_code() == grpc::StatusCode::UNIMPLEMENTED) {
    return absl::UnimplementedError(absl::StrCat(
        "the server at ", options.server, " does not offer ", kProtocol,
        ".ServerService (is it an umwelt server?): ", status.error_message()));
  }
  if (!status.ok()) return CallError(status, options.server, options.timeout);
  return info;
}

absl::StatusOr<std::unique_ptr<Connection>> Connection::Open(
    const ConnectOptions& options) {
  std::unique_ptr<Connection> conn(new Connection());
  conn->options_ = options;
  conn->channel_ = MakeChannel(options);
  conn->server_ = v1::ServerService::NewStub(conn->channel_);
  conn->sessions_ = v1::SessionService::NewStub(conn->channel_);
  conn->agents_ = v1::AgentService::NewStub(conn->channel_);

  auto info = FetchServerInfo(conn->channel_, options);
  if (!info.ok()) return info.status();
  if (absl::Status s = CheckServerInfo(*info, options.server); !s.ok()) {
    return s;
  }
  conn->info_ = *std::move(info);
  return conn;
}

}  // namespace umwelt::client
