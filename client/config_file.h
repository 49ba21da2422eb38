// Session config files: a SessionConfig written in protobuf text format or
// in JSON, read with protobuf's own parsers (one schema, no second config
// language).
//
//   # session.txtpb
//   name: "paper, seed 7"
//   seed: 7
//   tick_limit: 1000
//   clock { mode: CLOCK_MODE_LOCKSTEP deadline_ms: 2000 }
//
//   auto config = LoadSessionConfig("session.txtpb");
//   if (!config.ok()) std::cerr << config.status().message();
//   // "session.txtpb:3:1: Message type "umwelt.v1.SessionConfig" has no
//   //  field named "tick_limt"."
//
// Only the syntax and the field names are checked here; the values are
// checked by the server when it creates the session. Pure functions apart
// from LoadSessionConfig's file read; safe from any thread.
#ifndef UMWELT_CLIENT_CONFIG_FILE_H_
#define UMWELT_CLIENT_CONFIG_FILE_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/message.h"
#include "umwelt/v1/session.pb.h"

namespace umwelt::client {

enum class ConfigFormat {
  // Text format, unless the first character that is not white space is
  // '{' (JSON).
  kAuto,
  kText,
  kJson,
};

// The format a file's name implies: ".json" is JSON; ".txtpb",
// ".textproto", ".textpb", ".pbtxt" and ".cfg" are text format; any other
// name is kAuto.
ConfigFormat FormatForPath(absl::string_view path);

// Parses `text`; `source` names it in errors (a file name). Errors are
// INVALID_ARGUMENT with the message "SOURCE:LINE:COLUMN: what is wrong"
// (1-based; for JSON the position of the offending token or field name,
// found in `text`); an unknown field is an error in both formats.
absl::StatusOr<v1::SessionConfig> ParseSessionConfig(absl::string_view text,
                                                     absl::string_view source,
                                                     ConfigFormat format);

// The same for any message type (sweep specs, say): parses `text` into
// `message`, which is cleared first. Errors as for ParseSessionConfig.
absl::Status ParseConfigMessage(absl::string_view text,
                                absl::string_view source, ConfigFormat format,
                                google::protobuf::Message* message);

// Reads and parses the file at `path`, in the format its name implies (or
// by content). NOT_FOUND / PERMISSION_DENIED / INVALID_ARGUMENT naming the
// path when it cannot be read; parse errors as for ParseSessionConfig.
absl::StatusOr<v1::SessionConfig> LoadSessionConfig(const std::string& path);

// The whole file at `path`: NOT_FOUND, PERMISSION_DENIED or
// INVALID_ARGUMENT (a directory, a read error) with a message naming it.
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_CONFIG_FILE_H_
