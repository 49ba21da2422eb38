// `umwelt trace`: the enaction trace of a recording or of a session on the
// server, as a PNG and a CSV beside it (experiments/trace.h draws them).
//
//   umwelt trace FILE.umwrec --out trace.png [--agent ID]
//                [--from-tick N] [--to-tick N] [--valences FILE]
//                [--ticks-per-row N] [--gnuplot PROGRAM]
//   umwelt --server HOST:PORT trace SESSION --out trace.png …
//
// A SESSION (anything that is not a file) is read from its tick stream
// from tick 0 (or --from-tick) up to the last tick it had resolved when
// the command started. Exit codes as in commands.h: 2 for a bad flag, a
// file that is not a recording, an agent that is not there or a range
// with no tick; 1 when a call fails, the recording is damaged mid-file
// or gnuplot cannot draw.
#ifndef UMWELT_TOOLS_UMWELT_TRACE_COMMANDS_H_
#define UMWELT_TOOLS_UMWELT_TRACE_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "CLI/CLI.hpp"
#include "client/connection.h"

namespace umwelt::client {

struct TraceFlags {
  std::string source;  // a recording file, or a session id
  std::string out = "trace.png";
  std::string agent;  // empty: every agent
  std::optional<uint64_t> from_tick;
  std::optional<uint64_t> to_tick;
  std::string valences_file;  // empty: the paper's
  uint32_t ticks_per_row = 100;
  std::string gnuplot = "gnuplot";
};

int TraceCommand(const ConnectOptions& connect, const TraceFlags& flags,
                 std::ostream& out, std::ostream& err);

// The command line of `trace` (the pattern of RecordingCommands).
class TraceCommands {
 public:
  explicit TraceCommands(CLI::App& app);
  std::optional<int> Run(const ConnectOptions& connect, std::ostream& out,
                         std::ostream& err);

 private:
  CLI::App* trace_cmd_ = nullptr;
  TraceFlags flags_;
  uint64_t from_tick_ = 0, to_tick_ = 0;
  CLI::Option* from_opt_ = nullptr;
  CLI::Option* to_opt_ = nullptr;
};

}  // namespace umwelt::client

#endif  // UMWELT_TOOLS_UMWELT_TRACE_COMMANDS_H_
