// Session config files for `--create --config FILE`: a umwelt.v1
// SessionConfig in protobuf text format or JSON, read with protobuf's own
// parsers (one schema, no second config language).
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

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "umwelt/v1/session.pb.h"

namespace umwelt::harness {

// Parses `text`, JSON when its first character other than white space is
// '{', else text format. INVALID_ARGUMENT "SOURCE:LINE:COLUMN: what is
// wrong" for text format, "SOURCE: what is wrong" for JSON; unknown fields
// are errors in both.
absl::StatusOr<v1::SessionConfig> ParseSessionConfig(absl::string_view text,
                                                     absl::string_view source);

// Reads and parses the file at `path`. INVALID_ARGUMENT naming the path when
// it cannot be read.
absl::StatusOr<v1::SessionConfig> LoadSessionConfig(const std::string& path);

// The whole file at `path`; INVALID_ARGUMENT naming it when it cannot be
// read.
absl::StatusOr<std::string> ReadFile(const std::string& path);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CONFIG_FILE_H_
