// Human-readable summaries of umwelt.v1 messages for the command line, and
// their JSON form (protobuf's canonical JSON mapping). Pure functions; safe
// from any thread. Every multi-line result ends with '\n'.
#ifndef UMWELT_CLIENT_DESCRIBE_H_
#define UMWELT_CLIENT_DESCRIBE_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/message.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::client {

// The message as indented JSON with every field shown, defaults included
// (protobuf's JsonPrintOptions: add_whitespace, always_print_primitive_fields).
std::string ToJson(const google::protobuf::Message& message);

// "NOT_FOUND: no session 's-9' …": the code's name and the message.
std::string DescribeStatus(const absl::Status& status);

// Versions, protocol, capabilities, built-in mazes and limits.
std::string DescribeServerInfo(const v1::GetServerInfoResponse& info,
                               absl::string_view server);

// "builtin paper-8x10", "text 12x9", "generated 64x64 seed 3 density 0.2".
std::string DescribeMazeSource(const v1::MazeSource& maze, uint32_t width,
                               uint32_t height);

// A few lines: id, name, status and tick, maze, clock, agents.
std::string DescribeSessionSummary(const v1::SessionInfo& session);

// Everything: status, tick, agents with scores and lagging, watchers, maze
// size, the config.
std::string DescribeSession(const v1::SessionInfo& session);

// One line per session under a header; "no sessions" when there are none.
std::string DescribeSessionList(const v1::ListSessionsResponse& list);

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_DESCRIBE_H_
