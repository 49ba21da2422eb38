// An umwelt-server in a process: the gRPC server with the umwelt.v1
// services, health checking and reflection, over a Registry. Used by the
// umwelt-server binary, by tests, and by tools that embed a server (the
// demo, sweeps). Thread-safe.
#ifndef UMWELT_SERVER_SERVICE_SERVER_H_
#define UMWELT_SERVER_SERVICE_SERVER_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/server.h"
#include "server/service/recorder.h"
#include "server/service/recording_service.h"
#include "server/service/registry.h"
#include "server/service/service.h"

namespace umwelt::service {

struct ServerConfig {
  // HOST:PORT; port 0 picks a free port (see Server::address()).
  std::string listen = "127.0.0.1:50051";
  RegistryOptions registry;
  // Records every session into record.dir when it is set (and
  // registry.recorder is not); INVALID_ARGUMENT from Start when the
  // directory cannot be made.
  RecorderOptions record;
};

class Server {
 public:
  // Starts listening. UNAVAILABLE naming the address when it cannot bind;
  // INVALID_ARGUMENT for an address without a port.
  static absl::StatusOr<std::unique_ptr<Server>> Start(ServerConfig config);
  // Shuts down if still running.
  ~Server();

  // The address actually bound, e.g. "127.0.0.1:41327".
  const std::string& address() const { return address_; }
  int port() const { return port_; }
  Registry& registry() { return *registry_; }

  // Marks health NOT_SERVING, ends every session (watchers are told the
  // server is stopping), stops accepting, and cancels what is still running
  // after `grace`. Idempotent.
  void Shutdown(absl::Duration grace = absl::Seconds(2));
  // Blocks until Shutdown() has completed.
  void Wait();

 private:
  Server() = default;
  std::unique_ptr<Registry> registry_;
  std::unique_ptr<ServerServiceImpl> server_service_;
  std::unique_ptr<SessionServiceImpl> session_service_;
  std::unique_ptr<AgentServiceImpl> agent_service_;
  std::unique_ptr<RecordingServiceImpl> recording_service_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
  int port_ = 0;
  absl::Mutex shutdown_mu_;
  bool shut_down_ ABSL_GUARDED_BY(shutdown_mu_) = false;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_SERVER_H_
