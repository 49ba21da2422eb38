// Small pieces the `umwelt` tool's command groups share: CLI11 validators
// for whole numbers, and the terminal's size.
#ifndef UMWELT_TOOLS_UMWELT_CLI_CHECKS_H_
#define UMWELT_TOOLS_UMWELT_CLI_CHECKS_H_

#include <sys/ioctl.h>
#include <unistd.h>

#include <cstdint>
#include <string>

#include "CLI/CLI.hpp"

namespace umwelt::client {

// A whole number of at least 1 (CLI11's PositiveNumber prints its range
// as a 300-digit double).
inline CLI::Validator AtLeastOne() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        uint64_t n = 0;
        if (value.empty() || value[0] == '-' ||
            !CLI::detail::lexical_cast(value, n) || n == 0) {
          return "must be a whole number, at least 1 (got " + value + ")";
        }
        return std::string();
      },
      "N>=1");
}

// A whole number, 0 or more (a leading '-' would wrap around).
inline CLI::Validator WholeNumber() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        uint64_t n = 0;
        if (value.empty() || value[0] == '-' ||
            !CLI::detail::lexical_cast(value, n)) {
          return "must be a whole number, 0 or more (got " + value + ")";
        }
        return std::string();
      },
      "N>=0");
}

// Whether stdout is a terminal, and its size (0 when unknown).
struct Terminal {
  bool is_terminal = false;
  int columns = 0;
  int rows = 0;
};
inline Terminal StdoutTerminal() {
  Terminal t;
  t.is_terminal = isatty(STDOUT_FILENO) == 1;
  struct winsize ws {};
  if (t.is_terminal && ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0) {
    t.columns = ws.ws_col;
    t.rows = ws.ws_row;
  }
  return t;
}

}  // namespace umwelt::client

#endif  // UMWELT_TOOLS_UMWELT_CLI_CHECKS_H_
