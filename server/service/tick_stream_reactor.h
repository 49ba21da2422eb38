// The reactor of SessionService.StreamTicks: writes a session watcher's
// queue (Session::Watch) to the stream, one message at a time, and ends the
// stream with the session's StreamEnd (RESOURCE_EXHAUSTED when the watcher
// was dropped as too slow).
#ifndef UMWELT_SERVER_SERVICE_TICK_STREAM_REACTOR_H_
#define UMWELT_SERVER_SERVICE_TICK_STREAM_REACTOR_H_

#include <cstdint>
#include <memory>
#include <optional>

#include "absl/status/statusor.h"
#include "grpcpp/support/server_callback.h"
#include "server/service/session.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::service {

// A reactor that streams `session` from `from_tick` (see Session::Watch),
// or finishes at once with the status of `session` or of the watch. gRPC
// owns it (it deletes itself in OnDone).
grpc::ServerWriteReactor<v1::StreamTicksResponse>* NewTickStreamReactor(
    absl::StatusOr<std::shared_ptr<Session>> session,
    std::optional<uint64_t> from_tick);

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_TICK_STREAM_REACTOR_H_
