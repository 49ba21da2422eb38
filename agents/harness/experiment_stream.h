// One ExperimentStream call (AgentService.ExperimentStream) on a
// completion queue of its own, driven synchronously from one thread with a
// deadline on every operation: write a request, read its response, end the
// call in order or cancel it. The agent harness's GrpcLink drives one for a
// single agent; the experiment runner drives one for many trials at once
// (one experiment of each per request).
//
//   ExperimentStream stream(conn.agents(), absl::Hours(1));
//   if (!stream.Started(absl::Seconds(10))) …        // Finish() says why
//   stream.Write(request, absl::Seconds(10));
//   v1::ExperimentStreamResponse response;
//   switch (stream.Read(&response, absl::Seconds(30), &interrupted)) …
//   grpc::Status s = stream.Finish(ExperimentStream::End::kOrderly, …);
//
// Not thread-safe: one thread uses a stream. The stub must outlive it.
#ifndef UMWELT_AGENTS_HARNESS_EXPERIMENT_STREAM_H_
#define UMWELT_AGENTS_HARNESS_EXPERIMENT_STREAM_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "grpcpp/client_context.h"
#include "grpcpp/completion_queue.h"
#include "grpcpp/support/async_stream.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::harness {

// Codes after which resending the same experiments on a new stream can
// succeed: the connection or the call broke, or the server is restarting.
// (The server applies an experiment once and answers a repeat with the
// same Result.)
bool Transient(absl::StatusCode code);

class ExperimentStream {
 public:
  // Starts the call on `stub`; it ends by itself `lifetime` from now.
  ExperimentStream(v1::AgentService::Stub& stub, absl::Duration lifetime);
  // Cancels the call if it was not finished.
  ~ExperimentStream();
  ExperimentStream(const ExperimentStream&) = delete;
  ExperimentStream& operator=(const ExperimentStream&) = delete;

  // Each wait below is cut into slices of 100 ms, so that `interrupted`
  // (may be null; a signal handler sets it) turning true ends it soon.

  // Waits for the call to start; false when it could not (or was
  // interrupted).
  bool Started(absl::Duration timeout,
               const std::atomic<bool>* interrupted = nullptr);
  // Writes one request; false when the write failed, timed out or was
  // interrupted.
  bool Write(const v1::ExperimentStreamRequest& request, absl::Duration timeout,
             const std::atomic<bool>* interrupted = nullptr);

  enum class ReadOutcome { kMessage, kClosed, kTimeout, kInterrupted };
  // Reads the next response.
  ReadOutcome Read(v1::ExperimentStreamResponse* response,
                   absl::Duration timeout,
                   const std::atomic<bool>* interrupted);

  void Cancel() { ctx_.TryCancel(); }

  // How Finish ends the call.
  enum class End {
    kOrderly,  // tell the server no more requests follow, then finish
    kFailed,   // an operation failed: collect the status the call ended with
    kCancel,   // cancel first (the status is then CANCELLED)
  };
  // Ends the call and returns its status. Whatever the mode, the call is
  // cancelled when it does not end within `timeout`.
  grpc::Status Finish(End end, absl::Duration timeout);

 private:
  using Call =
      grpc::ClientAsyncReaderWriterInterface<v1::ExperimentStreamRequest,
                                             v1::ExperimentStreamResponse>;
  enum Op : intptr_t { kStart = 1, kWrite, kRead, kWritesDone, kFinish };
  static void* Tag(Op op) { return reinterpret_cast<void*>(op); }

  // Waits until `op` completes and returns its ok bit; nullopt when the
  // deadline passes first (the operation stays outstanding). Other
  // operations that complete meanwhile are recorded as done.
  std::optional<bool> Await(Op op, absl::Time deadline);
  // As Await, in slices; kInterrupted when `interrupted` turned true.
  ReadOutcome AwaitSliced(Op op, absl::Time deadline,
                          const std::atomic<bool>* interrupted);

  grpc::ClientContext ctx_;
  grpc::CompletionQueue cq_;
  std::unique_ptr<Call> call_;
  std::set<Op> pending_;
  bool finished_ = false;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_EXPERIMENT_STREAM_H_
