#include "client/connection.h"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "server/wire/status.h"
#include "server/wire/tls.h"

namespace umwelt::client {
namespace {

absl::StatusOr<std::string> ReadToken(absl::string_view flag,
                                      const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, " ", path, ": ", std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  std::string token(absl::StripAsciiWhitespace(text.str()));
  if (token.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, " ", path, ": the file holds no token"));
  }
  for (char c : token) {
    if (absl::ascii_isspace(static_cast<unsigned char>(c)) ||
        absl::ascii_iscntrl(static_cast<unsigned char>(c))) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, " ", path,
                       ": the token holds white space or control characters"));
    }
  }
  return token;
}

void AddBearer(grpc::ClientContext* ctx, const std::string& token) {
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
}

}  // namespace

void AddConnectionFlags(CLI::App& app, ConnectionOptions* o) {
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

absl::StatusOr<ConnectOptions> ResolveConnection(const ConnectionOptions& flags,
                                                 absl::Duration timeout) {
  ConnectOptions options;
  options.server = flags.address;
  options.timeout = timeout;
  if (flags.tls || !flags.tls_ca.empty() || !flags.tls_cert.empty()) {
    options.transport = Transport::kTls;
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
    auto token = ReadToken("--admin-token-file", flags.admin_token_file);
    if (!token.ok()) return token.status();
    options.admin_token = *std::move(token);
  }
  if (!flags.watch_token_file.empty()) {
    auto token = ReadToken("--watch-token-file", flags.watch_token_file);
    if (!token.ok()) return token.status();
    options.watch_token = *std::move(token);
  }
  return options;
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(
    const ConnectionOptions& flags, absl::Duration timeout) {
  auto options = ResolveConnection(flags, timeout);
  if (!options.ok()) return options.status();
  return MakeChannel(*options);
}

void AddAdminToken(grpc::ClientContext* ctx, const ConnectOptions& options) {
  AddBearer(ctx, options.admin_token);
}

void AddWatchToken(grpc::ClientContext* ctx, const ConnectOptions& options) {
  AddBearer(ctx, options.watch_token.empty() ? options.admin_token
                                             : options.watch_token);
}

std::shared_ptr<grpc::ChannelCredentials> MakeCredentials(
    const ConnectOptions& options) {
  switch (options.transport) {
    case Transport::kInsecure:
      return grpc::InsecureChannelCredentials();
    case Transport::kTls: {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = options.tls.ca;
      ssl.pem_private_key = options.tls.private_key;
      ssl.pem_cert_chain = options.tls.cert_chain;
      return grpc::SslCredentials(ssl);
    }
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
  if (options.transport == Transport::kTls &&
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
  if (!status.ok()) {
    absl::Status s = CallError(status, options.server, options.timeout);
    if (s.code() != absl::StatusCode::kUnavailable) return s;
    // Say what a failed handshake most likely means.
    const std::string detail = absl::AsciiStrToLower(status.error_message());
    const bool handshake = absl::StrContains(detail, "handshake") ||
                           absl::StrContains(detail, "ssl") ||
                           absl::StrContains(detail, "certificate");
    const bool closed = absl::StrContains(detail, "socket closed") ||
                        absl::StrContains(detail, "reset");
    if (options.transport == Transport::kTls && handshake) {
      return absl::UnavailableError(absl::StrCat(
          s.message(),
          " — the TLS handshake failed: the server's certificate is not "
          "signed by a CA in --tls-ca, or does not name the host of --server "
          "(see --tls-server-name)"));
    }
    if (options.transport == Transport::kTls && closed) {
      return absl::UnavailableError(absl::StrCat(
          s.message(),
          options.tls.cert_chain.empty()
              ? " — the server closed the connection during the TLS "
                "handshake: it may require a client certificate (--tls-cert, "
                "--tls-key), or not speak TLS at all"
              : " — the server closed the connection during the TLS "
                "handshake: it may not accept the client certificate of "
                "--tls-cert (signed by a CA it does not trust), or not speak "
                "TLS at all"));
    }
    if (options.transport == Transport::kInsecure && closed) {
      return absl::UnavailableError(absl::StrCat(
          s.message(),
          " (if the server uses TLS, connect with --tls-ca FILE)"));
    }
    return s;
  }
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
