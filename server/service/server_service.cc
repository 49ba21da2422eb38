#include "absl/status/status.h"
#include "server/service/service.h"
#include "umwelt/version.h"
#include "wire/convert.h"
#include "wire/status.h"

namespace umwelt::service {

grpc::ServerUnaryReactor* ServerServiceImpl::GetServerInfo(
    grpc::CallbackServerContext* ctx, const v1::GetServerInfoRequest*,
    v1::GetServerInfoResponse* resp) {
  resp->set_server_version(kVersion);
  resp->set_protocol(kProtocol);
  resp->set_protocol_revision(kProtocolRevision);
  for (const char* c :
       {"lockstep", "realtime", "batching", "watch", "health", "reflection",
        "watch-tokens", "packed-percepts", "annotations"}) {
    resp->add_capabilities(c);
  }
  // RecordingService: forks always, recordings when the server records.
  resp->add_capabilities("fork");
  if (registry_->options().recorder) resp->add_capabilities("recordings");
  for (const auto& name : world::Maze::BuiltinNames()) {
    resp->add_builtin_mazes(name);
  }
  wire::ToProto(registry_->options().limits, resp->mutable_limits());
  return wire::FinishNow(ctx, absl::OkStatus());
}

}  // namespace umwelt::service
