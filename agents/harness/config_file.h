// Session config files for `--create --config FILE`: a umwelt.v1
// SessionConfig in protobuf text format or JSON. Reading and parsing files
// is the client library's (client/config_file.h: the format from the file
// name or its content, errors as "FILE:LINE:COLUMN: what is wrong").
//
//   # paper.txtpb
//   maze { builtin: "paper-8x10" }
//   seed: 7
//   tick_limit: 1000
//   agents: 2
//
// JSON uses the proto3 JSON mapping: {"seed": "7", "tickLimit": "1000"}.
// Only the syntax and the field names are checked here; the server checks
// the values when it creates the session. Safe from any thread.
#ifndef UMWELT_AGENTS_HARNESS_CONFIG_FILE_H_
#define UMWELT_AGENTS_HARNESS_CONFIG_FILE_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "client/config_file.h"
#include "umwelt/v1/session.pb.h"

namespace umwelt::harness {

// Reads and parses the file at `path` (client::LoadSessionConfig):
// NOT_FOUND / PERMISSION_DENIED / INVALID_ARGUMENT naming the path when it
// cannot be read, INVALID_ARGUMENT "PATH:LINE:COLUMN: what is wrong" when
// it does not parse.
using client::LoadSessionConfig;

// Parses `text`, JSON when its first character other than white space is
// '{', else text format. INVALID_ARGUMENT "SOURCE:LINE:COLUMN: what is
// wrong" for text format, "SOURCE: what is wrong" (no position) for JSON;
// unknown fields are errors in both. Unlike LoadSessionConfig, which
// locates JSON errors too, this keeps the harness's earlier JSON wording;
// it is not used by the agents themselves.
absl::StatusOr<v1::SessionConfig> ParseSessionConfig(absl::string_view text,
                                                     absl::string_view source);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CONFIG_FILE_H_
