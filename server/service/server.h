// An umwelt-server in a process: the gRPC server with the umwelt.v1
// services, health checking and reflection, over a Registry. Used by the
// umwelt-server binary, by tests, and by tools that embed a server (the
// demo, sweeps). Thread-safe.
#ifndef UMWELT_SERVER_SERVICE_SERVER_H_
#define UMWELT_SERVER_SERVICE_SERVER_H_

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/server.h"
#include "server/service/gate.h"
#include "server/service/recorder.h"
#include "server/service/recording_service.h"
#include "server/service/registry.h"
#include "server/service/service.h"

namespace umwelt::service {

// TLS of the listening port: PEM files, checked at Start.
struct TlsConfig {
  std::string cert_file;  // the server's certificate chain
  std::string key_file;   // its private key
  // Set: mutual TLS; clients must present a certificate signed by one of
  // these CAs, or the handshake fails.
  std::string client_ca_file;
};

struct ServerConfig {
  // HOST:PORT; port 0 picks a free port (see Server::address()).
  std::string listen = "127.0.0.1:50051";
  RegistryOptions registry;
  // Unset: plaintext, which Start allows only on a loopback address
  // (127.0.0.0/8, [::1], localhost) unless insecure_listen is set.
  std::optional<TlsConfig> tls;
  bool insecure_listen = false;
  // Set: CreateSession and CloseSession need it (see Gate). Never logged.
  // With TLS on an address other than loopback, Start requires it (or
  // client certificates, tls->client_ca_file) unless open_admin is set.
  std::string admin_token;
  bool open_admin = false;
  // HTTP/2 keepalive pings to idle clients, and how long to wait for the
  // answer before dropping the connection.
  absl::Duration keepalive_time = absl::Seconds(60);
  absl::Duration keepalive_timeout = absl::Seconds(20);
  // Connections older than this are asked to reconnect (GOAWAY), and
  // closed `max_connection_age_grace` later; InfiniteDuration: never.
  absl::Duration max_connection_age = absl::InfiniteDuration();
  absl::Duration max_connection_age_grace = absl::Seconds(30);
  // Records every session into record.dir when it is set (and
  // registry.recorder is not); INVALID_ARGUMENT from Start when the
  // directory cannot be made.
  RecorderOptions record;
};

class Server {
 public:
  // Starts listening. UNAVAILABLE naming the address when it cannot bind;
  // INVALID_ARGUMENT for an address without a port, for TLS files that
  // cannot be read or do not fit (naming the file), for plaintext on an
  // address other than loopback without insecure_listen, and for TLS there
  // with neither an admin token nor client certificates without
  // open_admin.
  static absl::StatusOr<std::unique_ptr<Server>> Start(ServerConfig config);
  // Shuts down if still running.
  ~Server();

  // The address actually bound, e.g. "127.0.0.1:41327".
  const std::string& address() const { return address_; }
  int port() const { return port_; }
  // A channel to this server within the process: the same services,
  // without a socket.
  std::shared_ptr<grpc::Channel> InProcessChannel();
  Registry& registry() { return *registry_; }
  // Whether the port speaks TLS.
  bool tls() const { return tls_; }

  // The first step of a graceful stop: health goes NOT_SERVING (load
  // balancers and probes stop sending new work) and CreateSession is
  // refused with UNAVAILABLE, while running sessions go on. Idempotent.
  void StartDrain();
  // Sessions not yet ended.
  size_t RunningSessions() const;

  // Drains (StartDrain), ends every session (agents are answered
  // UNAVAILABLE, watchers told the server is stopping), waits within
  // `grace` for a pause of kQuietBeforeShutdown in the agents' calls (at
  // least that long when it closed running sessions), stops accepting, and
  // cancels what is still running after `grace` more. Idempotent.
  void Shutdown(absl::Duration grace = absl::Seconds(2));
  static constexpr absl::Duration kQuietBeforeShutdown =
      absl::Milliseconds(250);
  // Blocks until Shutdown() has completed.
  void Wait();

 private:
  Server() = default;
  // Start's step: the registry, the gate and the services over them.
  void MakeServices(ServerConfig config);
  std::unique_ptr<Registry> registry_;
  std::unique_ptr<Gate> gate_;
  std::unique_ptr<ServerServiceImpl> server_service_;
  std::unique_ptr<SessionServiceImpl> session_service_;
  std::unique_ptr<AgentServiceImpl> agent_service_;
  std::unique_ptr<RecordingServiceImpl> recording_service_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
  int port_ = 0;
  bool tls_ = false;
  absl::Mutex shutdown_mu_;
  bool shut_down_ ABSL_GUARDED_BY(shutdown_mu_) = false;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_SERVER_H_
