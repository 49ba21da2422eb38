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

absl::StatusOr<std::unique_ptr<Connection>> Connection::Open(
    const ConnectOptions& options) {
  std::unique_ptr<Connection> conn(new Connection());
  conn->options_ = options;
  conn->channel_ = MakeChannel(options);
  conn->server_ = v1::ServerService::NewStub(conn->channel_);
  conn->sessions_ = v1::SessionService::NewStub(conn->channel_);
  conn->agents_ = v1::AgentService::NewStub(conn->channel_);

  grpc::ClientContext ctx;
  SetDeadline(&ctx, options.timeout);
  grpc::Status status = conn->server_->GetServerInfo(
      &ctx, v1::GetServerInfoRequest(), &conn->info_);
  if (status.error_code() == grpc::StatusCode::UNIMPLEMENTED) {
    return absl::UnimplementedError(absl::StrCat(
        "the server at ", options.server, " does not offer ", kProtocol,
        ".ServerService (is it an umwelt server?): ", status.error_message()));
  }
  if (!status.ok()) return CallError(status, options.server, options.timeout);
  if (absl::Status s = CheckServerInfo(conn->info_, options.server); !s.ok()) {
    return s;
  }
  return conn;
}

}  // namespace umwelt::client
