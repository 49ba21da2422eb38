// libFuzzer target: the maze text format (Maze::Parse), which clients send
// in SessionConfig.maze.text. Whatever the input, parsing ends in a maze or
// an INVALID_ARGUMENT / RESOURCE_EXHAUSTED error — never a crash, a hang or
// unbounded memory — and a parsed maze prints as text that parses to an
// equal maze.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "absl/status/status.h"
#include "world/maze.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // Small limits keep each input cheap; the parser's checks are the same.
  umwelt::world::MazeLimits limits;
  limits.max_side = 256;
  limits.max_cells = 1 << 14;
  auto maze = umwelt::world::Maze::Parse(text, "fuzz", limits);
  if (!maze.ok()) {
    const auto code = maze.status().code();
    if (code != absl::StatusCode::kInvalidArgument &&
        code != absl::StatusCode::kResourceExhausted) {
      std::abort();
    }
    if (maze.status().message().empty()) std::abort();
    return 0;
  }
  auto again = umwelt::world::Maze::Parse((*maze)->ToText(), "fuzz", limits);
  if (!again.ok() || (*again)->ToText() != (*maze)->ToText()) std::abort();
  return 0;
}
