// Whether the server lets a browser's token read a stream, found by
// opening the stream and stopping it after its first message. The tick
// feeds check watch tokens this way (StreamTicks), the recording library
// the tokens of protected recordings (StreamRecording).
//
//   grpc::ClientContext ctx;
//   client::SetDeadline(&ctx, absl::Seconds(10));
//   AddStreamToken(&ctx, token, conn.options());
//   auto reader = stub->StreamTicks(&ctx, request);
//   return FirstMessageOrError<v1::StreamTicksResponse>(ctx, *reader, conn);
#ifndef UMWELT_TOOLS_WEB_STREAM_CHECK_H_
#define UMWELT_TOOLS_WEB_STREAM_CHECK_H_

#include <string>

#include "absl/status/status.h"
#include "client/connection.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/status.h"
#include "grpcpp/support/sync_stream.h"

namespace umwelt::web {

// `token` as the call's bearer token; the gateway's own watch token (from
// its flags) when it is empty.
inline void AddStreamToken(grpc::ClientContext* ctx, const std::string& token,
                           const client::ConnectOptions& options) {
  if (token.empty()) {
    client::AddWatchToken(ctx, options);
  } else {
    ctx->AddMetadata("authorization", "Bearer " + token);
  }
}

// Reads the stream begun on `ctx` up to its first message, then cancels
// it. OK when the server sent one, or ended the stream at once without an
// error (an old session); else the server's error, as `conn` describes it.
template <typename Response>
absl::Status FirstMessageOrError(grpc::ClientContext& ctx,
                                 grpc::ClientReader<Response>& reader,
                                 const client::Connection& conn) {
  Response msg;
  if (reader.Read(&msg)) {
    ctx.TryCancel();
    while (reader.Read(&msg)) {
    }
    static_cast<void>(reader.Finish());  // CANCELLED: we stopped it
    return absl::OkStatus();
  }
  const grpc::Status status = reader.Finish();
  if (status.ok()) return absl::OkStatus();
  return conn.Error(status);
}

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_STREAM_CHECK_H_
