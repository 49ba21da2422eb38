// libFuzzer target: session configs as clients and files give them, in
// text format and JSON (client::ParseSessionConfig), then resolved and
// checked as the server does (wire::Resolve: defaults, limits, the maze
// text). The first byte picks the format (auto, text, JSON). Whatever the
// input, the result is a config or an error with a message — never a
// crash, a hang or unbounded memory.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "absl/strings/string_view.h"
#include "client/config_file.h"
#include "google/protobuf/stubs/logging.h"
#include "wire/config.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);  // parse errors are expected
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using umwelt::client::ConfigFormat;
  if (size == 0) return 0;
  const ConfigFormat format = data[0] % 3 == 0   ? ConfigFormat::kAuto
                              : data[0] % 3 == 1 ? ConfigFormat::kText
                                                 : ConfigFormat::kJson;
  const absl::string_view text(reinterpret_cast<const char*>(data + 1),
                               size - 1);
  auto config = umwelt::client::ParseSessionConfig(text, "fuzz", format);
  if (!config.ok()) {
    if (config.status().message().empty()) std::abort();
    return 0;
  }
  // Smaller limits than a server's defaults keep each input cheap (a
  // generated maze of a million cells would take most of a second); the
  // checks are the same.
  umwelt::wire::Limits limits;
  limits.maze.max_side = 128;
  limits.maze.max_cells = 1 << 13;
  auto resolved = umwelt::wire::Resolve(*config, limits, 1);
  if (!resolved.ok() && resolved.status().message().empty()) std::abort();
  return 0;
}
