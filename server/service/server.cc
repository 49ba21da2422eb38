#include "server/service/server.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "grpc/health/v1/health.pb.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "wire/tls.h"

namespace umwelt::service {
namespace {

// Whether `host` (of HOST:PORT, brackets removed) names only this machine.
bool IsLoopback(absl::string_view host) {
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8, written as a dotted quad.
  int a, b, c, d;
  char tail;
  const std::string h(host);
  return std::sscanf(h.c_str(), "%d.%d.%d.%d%c", &a, &b, &c, &d, &tail) == 4 &&
         a == 127 && b >= 0 && b < 256 && c >= 0 && c < 256 && d >= 0 &&
         d < 256;
}

int Milliseconds(absl::Duration d) {
  if (d == absl::InfiniteDuration()) return std::numeric_limits<int>::max();
  return static_cast<int>(std::clamp<int64_t>(absl::ToInt64Milliseconds(d), 1,
                                              std::numeric_limits<int>::max()));
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(
    const ServerConfig& config) {
  if (!config.tls.has_value()) return grpc::InsecureServerCredentials();
  const TlsConfig& tls = *config.tls;
  auto pair =
      wire::LoadKeyPair("--tls-cert", tls.cert_file, "--tls-key", tls.key_file);
  if (!pair.ok()) return pair.status();
  grpc::SslServerCredentialsOptions options(
      GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back({pair->private_key, pair->cert_chain});
  if (!tls.client_ca_file.empty()) {
    auto ca = wire::ReadCertificates("--tls-client-ca", tls.client_ca_file);
    if (!ca.ok()) return ca.status();
    options.pem_root_certs = *std::move(ca);
    options.client_certificate_request =
        GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

// HOST:PORT split: the host without brackets, the text before the port
// (for address()), the port asked for.
struct ListenAddress {
  std::string host;
  std::string host_as_given;
  int port = -1;
};

absl::StatusOr<ListenAddress> ParseListen(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  ListenAddress a;
  if (colon == std::string::npos || colon == 0 ||
      !absl::SimpleAtoi(listen.substr(colon + 1), &a.port) || a.port < 0 ||
      a.port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("listen address '", listen,
                     "' is not HOST:PORT (e.g. 127.0.0.1:50051, [::1]:0)"));
  }
  a.host_as_given = listen.substr(0, colon);
  a.host = a.host_as_given;
  if (a.host.size() >= 2 && a.host.front() == '[' && a.host.back() == ']') {
    a.host = a.host.substr(1, a.host.size() - 2);
  }
  return a;
}

// Off loopback the server must be secure unless told otherwise: TLS (or
// insecure_listen), and someone must hold the keys to the sessions — an
// admin token or client certificates (or open_admin). Plaintext with
// insecure_listen is a private network's choice, and keeps its old rule.
absl::Status CheckExposure(const ServerConfig& config,
                           const ListenAddress& address) {
  if (IsLoopback(address.host)) return absl::OkStatus();
  if (!config.tls.has_value() && !config.insecure_listen) {
    return absl::InvalidArgumentError(absl::StrCat(
        "refusing to listen on ", config.listen,
        " without TLS: other machines could reach the server in plaintext. "
        "Give --tls-cert and --tls-key, or --insecure-listen if the network "
        "is private"));
  }
  if (config.tls.has_value() && config.admin_token.empty() &&
      config.tls->client_ca_file.empty() && !config.open_admin) {
    return absl::InvalidArgumentError(absl::StrCat(
        "refusing to listen on ", config.listen,
        " with no admin token: anyone who reaches the server could create, "
        "close and fork every session and list every recording. Give "
        "--admin-token-file (or --tls-client-ca, for client certificates), "
        "or --open-admin to allow it"));
  }
  return absl::OkStatus();
}

// The recorder of record.dir, unless the registry has one or there is no
// directory.
absl::Status OpenRecorder(ServerConfig* config) {
  if (config->record.dir.empty() || config->registry.recorder) {
    return absl::OkStatus();
  }
  auto recorder = Recorder::Open(config->record);
  if (!recorder.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(recorder.status().message(),
                     " (choose another with --record-dir, or --no-record)"));
  }
  config->registry.recorder = *std::move(recorder);
  return absl::OkStatus();
}

// The transport's settings: keepalive, connection age, message size.
void SetChannelArguments(const ServerConfig& config, uint32_t max_message,
                         grpc::ServerBuilder* builder) {
  // Keepalive: ping idle connections, drop those that do not answer; let
  // clients ping as often as every 10 s (the agents' channels do not).
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS,
                              Milliseconds(config.keepalive_time));
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                              Milliseconds(config.keepalive_timeout));
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  // Keep pinging an idle connection: by default gRPC sends only 2 pings
  // without data in between, after which a peer that stopped (a frozen
  // process, a dead link) would never be found out.
  builder->AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  builder->AddChannelArgument(
      GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  if (config.max_connection_age != absl::InfiniteDuration()) {
    builder->AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS,
                                Milliseconds(config.max_connection_age));
    builder->AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                                Milliseconds(config.max_connection_age_grace));
  }
  builder->SetMaxReceiveMessageSize(static_cast<int>(max_message));
  // Without this a second server could bind the same port and share it.
  builder->AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  // Reflection is a synchronous service; its pollers notice a shutdown
  // only when their wait times out, so keep that wait short.
  builder->SetSyncServerOption(
      grpc::ServerBuilder::SyncServerOption::CQ_TIMEOUT_MSEC, 100);
}

// Process-wide settings every server needs, done before the first builds.
void PrepareProcess() {
  // Linking the health proto's descriptor into this binary lets reflection
  // describe the health service.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();
  // Lock-order checking costs a graph update on every lock; the server's
  // lock order is flat (reactor -> session, never the reverse).
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
}

}  // namespace

absl::StatusOr<std::unique_ptr<Server>> Server::Start(ServerConfig config) {
  auto address = ParseListen(config.listen);
  if (!address.ok()) return address.status();
  if (auto s = CheckExposure(config, *address); !s.ok()) return s;
  auto credentials = Credentials(config);
  if (!credentials.ok()) return credentials.status();
  PrepareProcess();
  if (auto s = OpenRecorder(&config); !s.ok()) return s;

  std::unique_ptr<Server> s(new Server());
  const std::string listen = config.listen;
  const uint32_t max_message = config.registry.limits.max_message_bytes;
  grpc::ServerBuilder builder;
  builder.AddListeningPort(listen, *credentials, &s->port_);
  SetChannelArguments(config, max_message, &builder);
  s->MakeServices(std::move(config));
  builder.RegisterService(s->server_service_.get());
  builder.RegisterService(s->session_service_.get());
  builder.RegisterService(s->agent_service_.get());
  builder.RegisterService(s->recording_service_.get());
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0) {
    return absl::UnavailableError(
        absl::StrCat("could not listen on ", listen,
                     " (address in use, or not an address of this machine)"));
  }
  s->address_ = absl::StrCat(address->host_as_given, ":", s->port_);
  return s;
}

void Server::MakeServices(ServerConfig config) {
  const std::string record_dir =
      config.registry.recorder ? config.registry.recorder->dir() : "";
  registry_ = std::make_unique<Registry>(std::move(config.registry));
  gate_ = std::make_unique<Gate>(
      GateOptions{.admin_token = std::move(config.admin_token),
                  .max_experiments_per_second =
                      registry_->options().limits.max_experiments_per_second});
  tls_ = config.tls.has_value();
  server_service_ = std::make_unique<ServerServiceImpl>(registry_.get());
  session_service_ =
      std::make_unique<SessionServiceImpl>(registry_.get(), gate_.get());
  agent_service_ =
      std::make_unique<AgentServiceImpl>(registry_.get(), gate_.get());
  recording_service_ = std::make_unique<RecordingServiceImpl>(
      registry_.get(), record_dir, gate_.get());
}

Server::~Server() { Shutdown(absl::ZeroDuration()); }

void Server::StartDrain() {
  if (server_ == nullptr) return;
  gate_->StartDrain();
  if (auto* health = server_->GetHealthCheckService()) {
    health->Shutdown();  // NOT_SERVING from now on
  }
}

size_t Server::RunningSessions() const {
  size_t running = 0;
  for (const auto& s : registry_->List()) running += s->ended() ? 0 : 1;
  return running;
}

void Server::Shutdown(absl::Duration grace) {
  {
    absl::MutexLock lock(&shutdown_mu_);
    if (shut_down_ || server_ == nullptr) return;
    shut_down_ = true;
  }
  StartDrain();
  const size_t closed = registry_->CloseAll("the server is shutting down");
  gate_->Stop();  // open experiment streams end with UNAVAILABLE
  // From here on this server answers every agent's call UNAVAILABLE, on
  // which agents reconnect with a backoff; once gRPC's own shutdown has
  // begun, it cancels the calls that still arrive (CANCELLED, on which
  // they give up). So it begins in a pause of the agents' calls, within
  // the grace.
  gate_->WaitForQuiet(kQuietBeforeShutdown, absl::Now() + grace,
                      /*from_now=*/closed > 0);
  server_->Shutdown(absl::ToChronoTime(absl::Now() + grace));
  server_->Wait();
}

void Server::Wait() {
  if (server_ != nullptr) server_->Wait();
}

std::shared_ptr<grpc::Channel> Server::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  return server_->InProcessChannel(args);
}

}  // namespace umwelt::service
