// The reactor of AgentService.ExperimentStream: reads batches of
// experiments, submits each to its session, and writes one response per
// request, in request order, once every experiment of it has its outcome.
// Requests may be pipelined (up to 256 in flight; reading pauses beyond).
#ifndef UMWELT_SERVER_SERVICE_EXPERIMENT_STREAM_REACTOR_H_
#define UMWELT_SERVER_SERVICE_EXPERIMENT_STREAM_REACTOR_H_

#include <cstdint>
#include <string>

#include "grpcpp/support/server_callback.h"
#include "server/service/gate.h"
#include "server/service/registry.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::service {

// A reactor for one stream from `connection` (the peer, for the rate
// limit); a request of more than `max_batch` experiments is refused with
// RESOURCE_EXHAUSTED. gRPC owns it (it deletes itself in OnDone); the
// registry and the gate must outlive it.
grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                        v1::ExperimentStreamResponse>*
NewExperimentStreamReactor(Registry* registry, Gate* gate,
                           std::string connection, uint32_t max_batch);

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_EXPERIMENT_STREAM_REACTOR_H_
