#include "server/service/server.h"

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

namespace umwelt::service {

absl::StatusOr<std::unique_ptr<Server>> Server::Start(ServerConfig config) {
  const std::string& listen = config.listen;
  const size_t colon = listen.rfind(':');
  int requested_port = -1;
  if (colon == std::string::npos || colon == 0 ||
      !absl::SimpleAtoi(listen.substr(colon + 1), &requested_port) ||
      requested_port < 0 || requested_port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("listen address '", listen,
                     "' is not HOST:PORT (e.g. 127.0.0.1:50051, [::1]:0)"));
  }
  // Linking the health proto's descriptor into this binary lets reflection
  // describe the health service.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();
  // Lock-order checking costs a graph update on every lock; the server's
  // lock order is flat (reactor -> session, never the reverse).
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  if (!config.record.dir.empty() && !config.registry.recorder) {
    auto recorder = Recorder::Open(config.record);
    if (!recorder.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(recorder.status().message(),
                       " (choose another with --record-dir, or --no-record)"));
    }
    config.registry.recorder = *std::move(recorder);
  }
  const std::string record_dir =
      config.registry.recorder ? config.registry.recorder->dir() : "";

  std::unique_ptr<Server> s(new Server());
  const uint32_t max_message = config.registry.limits.max_message_bytes;
  s->registry_ = std::make_unique<Registry>(std::move(config.registry));
  s->server_service_ = std::make_unique<ServerServiceImpl>(s->registry_.get());
  s->session_service_ =
      std::make_unique<SessionServiceImpl>(s->registry_.get());
  s->agent_service_ = std::make_unique<AgentServiceImpl>(s->registry_.get());
  s->recording_service_ =
      std::make_unique<RecordingServiceImpl>(s->registry_.get(), record_dir);

  grpc::ServerBuilder builder;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(),
                           &s->port_);
  builder.SetMaxReceiveMessageSize(static_cast<int>(max_message));
  // Without this a second server could bind the same port and share it.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  // Reflection is a synchronous service; its pollers notice a shutdown
  // only when their wait times out, so keep that wait short.
  builder.SetSyncServerOption(
      grpc::ServerBuilder::SyncServerOption::CQ_TIMEOUT_MSEC, 100);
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
  s->address_ = absl::StrCat(listen.substr(0, colon), ":", s->port_);
  return s;
}

Server::~Server() { Shutdown(absl::ZeroDuration()); }

void Server::Shutdown(absl::Duration grace) {
  {
    absl::MutexLock lock(&shutdown_mu_);
    if (shut_down_ || server_ == nullptr) return;
    shut_down_ = true;
  }
  if (auto* health = server_->GetHealthCheckService()) {
    health->Shutdown();  // NOT_SERVING from now on
  }
  registry_->CloseAll("the server is shutting down");
  server_->Shutdown(absl::ToChronoTime(absl::Now() + grace));
  server_->Wait();
}

void Server::Wait() {
  if (server_ != nullptr) server_->Wait();
}

}  // namespace umwelt::service
