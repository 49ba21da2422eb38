// The recording commands of the `umwelt` tool: replay, verify, fork and
// recordings (the server's list). Exit codes as in commands.h, with one
// more meaning for verify: 1 when the re-simulation diverges. Output goes
// to `out`, messages to `err`.
#ifndef UMWELT_TOOLS_UMWELT_RECORDING_COMMANDS_H_
#define UMWELT_TOOLS_UMWELT_RECORDING_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "CLI/CLI.hpp"
#include "client/connection.h"

namespace umwelt::client {

struct ReplayFlags {
  std::string file;
  // Ticks per second; 0 shows them as fast as the output takes them.
  // Unset: 10 in frames, 0 in lines.
  std::optional<double> speed;
  // Start at the newest keyframe at or before this tick (as watch does)
  // and pace from this tick on.
  std::optional<uint64_t> from_tick;
  // Stop after this tick.
  std::optional<uint64_t> to_tick;
  // Print config, agents, ticks, scores and completeness instead.
  bool summary = false;
  // "jsonl": one JSON object (a Tick) per line instead.
  std::string export_format;
  // Skip damaged ranges instead of stopping at the first.
  bool salvage = false;
  bool lines = false;
  bool terminal = false;
  int terminal_columns = 0;
  int terminal_rows = 0;
};

// 0; 2 when the file cannot be opened or is not a recording; 1 when it is
// damaged mid-file (what came before is shown, the error names the byte
// offset). A torn tail is a warning.
int ReplayCommand(const ReplayFlags& flags, std::ostream& out,
                  std::ostream& err);

// Re-simulates the recording from its header and input log with the world
// core and checks every state hash: 0 when all are identical, 1 naming the
// first divergent tick, 2 for an unreadable or damaged file.
int VerifyCommand(const std::string& file, std::ostream& out,
                  std::ostream& err);

struct ForkFlags {
  std::string file;
  uint64_t at_tick = 0;
  std::string name;
  bool json = false;
};

// Re-simulates the recording to tick `at_tick` and opens a live session in
// that state on the server (RecordingService.ForkSession); prints the new
// session's id on the first line. 2 for an unreadable file or a tick the
// recording does not hold; 1 when the server refuses.
int ForkCommand(const ConnectOptions& connect, const ForkFlags& flags,
                std::ostream& out, std::ostream& err);

// The server's recordings (RecordingService.ListRecordings).
int ListRecordingsCommand(const ConnectOptions& connect, bool json,
                          std::ostream& out, std::ostream& err);

// The command line of the commands above (the pattern of
// ExperimentCommands, sweep_commands.h).
class RecordingCommands {
 public:
  explicit RecordingCommands(CLI::App& app);
  std::optional<int> Run(const ConnectOptions& connect, std::ostream& out,
                         std::ostream& err);

 private:
  void AddReplay(CLI::App& app);

  bool json_ = false;
  CLI::App* replay_cmd_ = nullptr;
  CLI::App* verify_cmd_ = nullptr;
  CLI::App* fork_cmd_ = nullptr;
  CLI::App* recordings_cmd_ = nullptr;
  ReplayFlags replay_;
  double speed_ = 0;
  uint64_t from_tick_ = 0, to_tick_ = 0;
  CLI::Option* speed_opt_ = nullptr;
  CLI::Option* from_opt_ = nullptr;
  CLI::Option* to_opt_ = nullptr;
  std::string verify_file_;
  ForkFlags fork_;
};

}  // namespace umwelt::client

#endif  // UMWELT_TOOLS_UMWELT_RECORDING_COMMANDS_H_
