// RecordingService (proto/umwelt/v1/recording.proto) over a record
// directory and a Registry: lists recordings, streams one as StreamTicks
// streams a live session, and forks live sessions from recorded states.
// Reading a recording file happens in the reactions (small sequential
// reads of a local file).
#ifndef UMWELT_SERVER_SERVICE_RECORDING_SERVICE_H_
#define UMWELT_SERVER_SERVICE_RECORDING_SERVICE_H_

#include <string>

#include "server/service/gate.h"
#include "server/service/registry.h"
#include "umwelt/v1/recording.grpc.pb.h"

namespace umwelt::service {

class RecordingServiceImpl final
    : public v1::RecordingService::CallbackService {
 public:
  // `record_dir` empty: the server records nothing. ForkSession creates a
  // session, so it passes `gate` as CreateSession does (admin token,
  // drain); `gate` must outlive the service.
  RecordingServiceImpl(Registry* registry, std::string record_dir, Gate* gate)
      : registry_(registry), record_dir_(std::move(record_dir)), gate_(gate) {}

  grpc::ServerUnaryReactor* ListRecordings(
      grpc::CallbackServerContext* ctx, const v1::ListRecordingsRequest* req,
      v1::ListRecordingsResponse* resp) override;
  grpc::ServerWriteReactor<v1::StreamRecordingResponse>* StreamRecording(
      grpc::CallbackServerContext* ctx,
      const v1::StreamRecordingRequest* req) override;
  grpc::ServerUnaryReactor* ForkSession(grpc::CallbackServerContext* ctx,
                                        const v1::ForkSessionRequest* req,
                                        v1::ForkSessionResponse* resp) override;

 private:
  Registry* const registry_;
  const std::string record_dir_;
  Gate* const gate_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_RECORDING_SERVICE_H_
