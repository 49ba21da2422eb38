// Running an agent against an umwelt server: connect and check the server,
// create a session or find the one named, join, play over ExperimentStream
// (resuming after broken connections), and read the final score.
//
//   AgentRunOptions options;
//   options.link.connect.server = "127.0.0.1:50051";
//   options.create = v1::SessionConfig();  // the paper's defaults
//   absl::StatusOr<Report> report = Run(policy, options);
//
// Errors caused by what the user asked for — a config the server refuses,
// a session that does not exist or has ended — are marked as usage errors
// (IsUsageError; the agent binaries exit with 2 for them); every other
// error is a runtime one (exit code 1).
#ifndef UMWELT_AGENTS_HARNESS_RUN_H_
#define UMWELT_AGENTS_HARNESS_RUN_H_

#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "agents/harness/grpc_link.h"
#include "agents/harness/metrics.h"
#include "agents/harness/play.h"
#include "agents/harness/policy.h"
#include "client/connection.h"

namespace umwelt::harness {

struct AgentRunOptions {
  GrpcLinkOptions link;
  PlayOptions play;
  // Join this session …
  std::optional<std::string> session_id;
  // … or create one from this config (exactly one of the two).
  std::optional<v1::SessionConfig> create;
};

// Runs `policy` as one agent. `observer` (may be null) sees the join, every
// tick and every window. Errors: INVALID_ARGUMENT for options without
// exactly one of session_id and create; the connect-time check's
// (client::Connection::Open); CreateSession's and Join's (usage errors when
// the config or the session is at fault); Play's.
absl::StatusOr<Report> Run(Policy& policy, const AgentRunOptions& options,
                           PlayObserver* observer = nullptr);

// The state of a session now, as a keyframe (StreamTicks without
// from_tick; the first message), e.g. to draw the final maze.
absl::StatusOr<v1::Keyframe> FetchKeyframe(
    const client::ConnectOptions& options, const std::string& session_id);

// Usage errors: marks `status` (which must not be OK) and tests for the
// mark. The mark survives copies of the status, not new statuses made from
// its message.
absl::Status AsUsageError(absl::Status status);
bool IsUsageError(const absl::Status& status);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_RUN_H_
