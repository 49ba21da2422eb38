#include "client/connection.h"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "wire/status.h"
#include "wire/tls.h"
#include "wire/token_file.h"

namespace umwelt::client {
namespace {

void AddBearer(grpc::ClientContext* ctx, const std::string& token) {
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
}

}  // namespace

void AddConnectionFlags(CLI::App& app, ConnectionFlags* o) {
  app.add_option("--server", o->address, "the server's HOST:PORT")
      ->capture_default_str();
  app.add_flag("--tls", o->tls,
               "connect with TLS, checking the server against the system's "
               "CA certificates (implied by --tls-ca and --tls-cert)");
  app.add_option("--tls-ca", o->tls_ca,
                 "connect with TLS; the server's certificate must be signed "
                 "by a CA in this PEM file");
  auto* cert = app.add_option(
      "--tls-cert", o->tls_cert,
      "PEM client certificate (chain), for servers that require one "
      "(mutual TLS)");
  auto* key =
      app.add_option("--tls-key", o->tls_key, "PEM private key of --tls-cert");
  cert->needs(key);
  key->needs(cert);
  app.add_option("--tls-server-name", o->tls_server_name,
                 "the name to check in the server's certificate instead of "
                 "the host of --server");
  app.add_option("--admin-token-file", o->admin_token_file,
                 "file holding the server's admin token (creating and "
                 "closing sessions)");
  app.add_option("--watch-token-file", o->watch_token_file,
                 "file holding a session's watch token (watching a session "
                 "that needs one)");
}

absl::StatusOr<ConnectOptions> ResolveConnection(const ConnectionFlags& flags,
                                                 absl::Duration timeout) {
  ConnectOptions options;
  options.server = flags.address;
  options.timeout = timeout;
  if (flags.tls || !flags.tls_ca.empty() || !flags.tls_cert.empty()) {
    options.security = ChannelSecurity::kTls;
    if (!flags.tls_ca.empty()) {
      auto ca = wire::ReadCertificates("--tls-ca", flags.tls_ca);
      if (!ca.ok()) return ca.status();
      options.tls.ca = *std::move(ca);
    }
    if (!flags.tls_cert.empty() || !flags.tls_key.empty()) {
      auto pair = wire::LoadKeyPair("--tls-cert", flags.tls_cert, "--tls-key",
                                    flags.tls_key);
      if (!pair.ok()) return pair.status();
      options.tls.cert_chain = std::move(pair->cert_chain);
      options.tls.private_key = std::move(pair->private_key);
    }
    options.tls.server_name = flags.tls_server_name;
  } else if (!flags.tls_server_name.empty()) {
    return absl::InvalidArgumentError(
        "--tls-server-name needs TLS: give --tls-ca (or --tls)");
  }
  if (!flags.admin_token_file.empty()) {
    auto token =
        wire::ReadTokenFile("--admin-token-file", flags.admin_token_file);
    if (!token.ok()) return token.status();
    options.admin_token = *std::move(token);
  }
  if (!flags.watch_token_file.empty()) {
    auto token =
        wire::ReadTokenFile("--watch-token-file", flags.watch_token_file);
    if (!token.ok()) return token.status();
    options.watch_token = *std::move(token);
  }
  return options;
}

void AddAdminToken(grpc::ClientContext* ctx, const ConnectOptions& options) {
  AddBearer(ctx, options.admin_token);
}

void AddWatchToken(grpc::ClientContext* ctx, const ConnectOptions& options) {
  AddBearer(ctx, options.watch_token.empty() ? options.admin_token
                                             : options.watch_token);
}

namespace {

std::shared_ptr<grpc::ChannelCredentials> MakeCredentials(
    const ConnectOptions& options) {
  switch (options.security) {
    case ChannelSecurity::kInsecure:
      return grpc::InsecureChannelCredentials();
    case ChannelSecurity::kTls: {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = options.tls.ca;
      ssl.pem_private_key = options.tls.private_key;
      ssl.pem_cert_chain = options.tls.cert_chain;
      return grpc::SslCredentials(ssl);
    }
  }
  return grpc::InsecureChannelCredentials();
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectOptions& options) {
  if (options.channel) return options.channel();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  if (options.isolated) {
    // gRPC would otherwise share the subchannel (and a broken connection)
    // between channels to the same address.
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  }
  if (options.security == ChannelSecurity::kTls &&
      !options.tls.server_name.empty()) {
    args.SetSslTargetNameOverride(options.tls.server_name);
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

Connection::Connection(const ConnectOptions& options)
    : options_(options),
      channel_(MakeChannel(options)),
      server_(v1::ServerService::NewStub(channel_)),
      sessions_(v1::SessionService::NewStub(channel_)),
      agents_(v1::AgentService::NewStub(channel_)),
      recordings_(v1::RecordingService::NewStub(channel_)) {}

std::unique_ptr<Connection> Connection::Unchecked(
    const ConnectOptions& options) {
  return std::unique_ptr<Connection>(new Connection(options));
}

absl::StatusOr<std::unique_ptr<Connection>> Connection::Open(
    const ConnectOptions& options) {
  std::unique_ptr<Connection> conn = Unchecked(options);
  auto info = conn->GetServerInfo();
  if (!info.ok()) return info.status();
  if (absl::Status s = CheckServerInfo(*info, options.server); !s.ok()) {
    return s;
  }
  conn->info_ = *std::move(info);
  return conn;
}

template <typename Call>
absl::Status Connection::Unary(void (*token)(grpc::ClientContext*,
                                             const ConnectOptions&),
                               Call call) const {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, options_.timeout);
  if (token != nullptr) token(&ctx, options_);
  const grpc::Status status = call(&ctx);
  return status.ok() ? absl::OkStatus() : Error(status);
}

absl::StatusOr<v1::GetServerInfoResponse> Connection::GetServerInfo() const {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, options_.timeout);
  v1::GetServerInfoResponse info;
  grpc::Status status =
      server_->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &info);
  if (status.error_code() == grpc::StatusCode::UNIMPLEMENTED) {
    return absl::UnimplementedError(absl::StrCat(
        "the server at ", options_.server, " does not offer ", kProtocol,
        ".ServerService (is it an umwelt server?): ", status.error_message()));
  }
  if (status.ok()) return info;
  absl::Status s = Error(status);
  if (s.code() != absl::StatusCode::kUnavailable) return s;
  // Say what a failed handshake most likely means.
  const std::string detail = absl::AsciiStrToLower(status.error_message());
  const bool handshake = absl::StrContains(detail, "handshake") ||
                         absl::StrContains(detail, "ssl") ||
                         absl::StrContains(detail, "certificate");
  const bool closed = absl::StrContains(detail, "socket closed") ||
                      absl::StrContains(detail, "reset");
  const bool tls = options_.security == ChannelSecurity::kTls;
  if (tls && handshake) {
    return absl::UnavailableError(absl::StrCat(
        s.message(),
        " — the TLS handshake failed: the server's certificate is not "
        "signed by a CA in --tls-ca, or does not name the host of --server "
        "(see --tls-server-name)"));
  }
  if (tls && closed) {
    return absl::UnavailableError(absl::StrCat(
        s.message(),
        options_.tls.cert_chain.empty()
            ? " — the server closed the connection during the TLS "
              "handshake: it may require a client certificate (--tls-cert, "
              "--tls-key), or not speak TLS at all"
            : " — the server closed the connection during the TLS "
              "handshake: it may not accept the client certificate of "
              "--tls-cert (signed by a CA it does not trust), or not speak "
              "TLS at all"));
  }
  if (!tls && closed) {
    return absl::UnavailableError(absl::StrCat(
        s.message(), " (if the server uses TLS, connect with --tls-ca FILE)"));
  }
  return s;
}

absl::StatusOr<Health> Connection::CheckHealth() const {
  using grpc::health::v1::HealthCheckResponse;
  auto stub = grpc::health::v1::Health::NewStub(channel_);
  HealthCheckResponse resp;
  absl::Status s = Unary(nullptr, [&](grpc::ClientContext* ctx) {
    return stub->Check(ctx, grpc::health::v1::HealthCheckRequest(), &resp);
  });
  if (!s.ok()) return s;
  switch (resp.status()) {
    case HealthCheckResponse::SERVING:
      return Health::kServing;
    case HealthCheckResponse::NOT_SERVING:
      return Health::kNotServing;
    default:
      return Health::kUnknown;
  }
}

absl::StatusOr<v1::CreateSessionResponse> Connection::CreateSession(
    const v1::SessionConfig& config) const {
  v1::CreateSessionRequest req;
  *req.mutable_config() = config;
  v1::CreateSessionResponse resp;
  absl::Status s = Unary(&AddAdminToken, [&](grpc::ClientContext* ctx) {
    return sessions_->CreateSession(ctx, req, &resp);
  });
  if (!s.ok()) return s;
  return resp;
}

absl::StatusOr<v1::SessionInfo> Connection::GetSession(
    const std::string& session_id) const {
  v1::GetSessionRequest req;
  req.set_session_id(session_id);
  v1::GetSessionResponse resp;
  absl::Status s = Unary(nullptr, [&](grpc::ClientContext* ctx) {
    return sessions_->GetSession(ctx, req, &resp);
  });
  if (!s.ok()) return s;
  return std::move(*resp.mutable_session());
}

absl::StatusOr<v1::ListSessionsResponse> Connection::ListSessions(
    const v1::ListSessionsRequest& request) const {
  v1::ListSessionsResponse resp;
  absl::Status s = Unary(nullptr, [&](grpc::ClientContext* ctx) {
    return sessions_->ListSessions(ctx, request, &resp);
  });
  if (!s.ok()) return s;
  return resp;
}

absl::StatusOr<v1::SessionInfo> Connection::CloseSession(
    const std::string& session_id) const {
  v1::CloseSessionRequest req;
  req.set_session_id(session_id);
  v1::CloseSessionResponse resp;
  absl::Status s = Unary(&AddAdminToken, [&](grpc::ClientContext* ctx) {
    return sessions_->CloseSession(ctx, req, &resp);
  });
  if (!s.ok()) return s;
  return std::move(*resp.mutable_session());
}

absl::StatusOr<v1::JoinResponse> Connection::Join(
    const v1::JoinRequest& request) const {
  v1::JoinResponse resp;
  absl::Status s = Unary(nullptr, [&](grpc::ClientContext* ctx) {
    return agents_->Join(ctx, request, &resp);
  });
  if (!s.ok()) return s;
  return resp;
}

absl::StatusOr<v1::AgentScore> Connection::Leave(
    const std::string& session_id, const std::string& agent_id,
    const std::string& agent_token) const {
  v1::LeaveRequest req;
  req.set_session_id(session_id);
  req.set_agent_id(agent_id);
  req.set_agent_token(agent_token);
  v1::LeaveResponse resp;
  absl::Status s = Unary(nullptr, [&](grpc::ClientContext* ctx) {
    return agents_->Leave(ctx, req, &resp);
  });
  if (!s.ok()) return s;
  return std::move(*resp.mutable_score());
}

absl::StatusOr<v1::ListRecordingsResponse> Connection::ListRecordings() const {
  v1::ListRecordingsResponse resp;
  absl::Status s = Unary(&AddAdminToken, [&](grpc::ClientContext* ctx) {
    return recordings_->ListRecordings(ctx, v1::ListRecordingsRequest(), &resp);
  });
  if (!s.ok()) return s;
  return resp;
}

absl::StatusOr<v1::ForkSessionResponse> Connection::ForkSession(
    const v1::ForkSessionRequest& request) const {
  v1::ForkSessionResponse resp;
  absl::Status s = Unary(&AddAdminToken, [&](grpc::ClientContext* ctx) {
    return recordings_->ForkSession(ctx, request, &resp);
  });
  if (!s.ok()) return s;
  return resp;
}

std::unique_ptr<StreamReader<v1::StreamTicksResponse>> Connection::StreamTicks(
    const v1::StreamTicksRequest& request, absl::Time deadline) const {
  return std::make_unique<StreamReader<v1::StreamTicksResponse>>(
      deadline,
      [this](grpc::ClientContext* ctx) { AddWatchToken(ctx, options_); },
      [&](grpc::ClientContext* ctx) {
        return sessions_->StreamTicks(ctx, request);
      },
      [this](const grpc::Status& status) { return Error(status); });
}

std::unique_ptr<StreamReader<v1::StreamRecordingResponse>>
Connection::StreamRecording(const v1::StreamRecordingRequest& request,
                            absl::Time deadline) const {
  return std::make_unique<StreamReader<v1::StreamRecordingResponse>>(
      deadline,
      [this](grpc::ClientContext* ctx) { AddWatchToken(ctx, options_); },
      [&](grpc::ClientContext* ctx) {
        return recordings_->StreamRecording(ctx, request);
      },
      [this](const grpc::Status& status) { return Error(status); });
}

}  // namespace umwelt::client
