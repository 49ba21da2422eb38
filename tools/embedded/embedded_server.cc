#include "tools/embedded/embedded_server.h"

#include <string>
#include <utility>

#include "server/service/server.h"

namespace umwelt::tools {
namespace {

class Embedded final : public harness::EmbeddedServer {
 public:
  explicit Embedded(std::unique_ptr<service::Server> server)
      : server_(std::move(server)) {}
  const std::string& address() const override { return server_->address(); }
  void Shutdown() override { server_->Shutdown(absl::Seconds(1)); }

 private:
  std::unique_ptr<service::Server> server_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<harness::EmbeddedServer>> StartEmbeddedServer() {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(config);
  if (!server.ok()) return server.status();
  return std::make_unique<Embedded>(*std::move(server));
}

}  // namespace umwelt::tools
