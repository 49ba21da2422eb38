// absl::Status <-> grpc::Status. Library code returns absl::Status; the
// service converts once, at its boundary (gRPC 1.51 has no conversion).
#ifndef UMWELT_WIRE_STATUS_H_
#define UMWELT_WIRE_STATUS_H_

#include <string>

#include "absl/status/status.h"
#include "grpcpp/server_context.h"
#include "grpcpp/support/server_callback.h"
#include "grpcpp/support/status.h"

namespace umwelt::wire {

grpc::Status ToGrpc(const absl::Status& status);

// Finishes a unary callback call at once with `status` (its reactor is the
// call's default one), for handlers that answer without waiting.
grpc::ServerUnaryReactor* FinishNow(grpc::CallbackServerContext* ctx,
                                    const absl::Status& status);
absl::Status FromGrpc(const grpc::Status& status);
// "INVALID_ARGUMENT: maze line 3, column 7: …" for logs and CLIs.
std::string Describe(const grpc::Status& status);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_STATUS_H_
