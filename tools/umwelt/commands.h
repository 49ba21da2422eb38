// The commands of the `umwelt` tool. Each returns the process exit code:
// kExitOk, kExitError (a call failed: the message names the status code
// and the server's sentence) or kExitUsage (the command line or a file it
// names is wrong). Output goes to `out`, messages to `err`.
#ifndef UMWELT_TOOLS_UMWELT_COMMANDS_H_
#define UMWELT_TOOLS_UMWELT_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/time/time.h"
#include "client/connection.h"
#include "client/exit_codes.h"

namespace umwelt::client {

// Asks the server's health service (grpc.health.v1, the whole server):
// prints SERVING or NOT_SERVING (while it drains before stopping); kExitOk
// only for SERVING. For container health checks and probes.
int HealthCommand(const ConnectOptions& connect, std::ostream& out,
                  std::ostream& err);

int ServerInfoCommand(const ConnectOptions& connect, bool json,
                      std::ostream& out, std::ostream& err);

// Flags of `session create`; each one that is set overrides the config
// file.
struct CreateSessionFlags {
  std::string config_file;
  std::string maze;
  std::string maze_file;
  std::optional<uint64_t> seed;
  std::optional<uint64_t> ticks;
  std::optional<uint32_t> agents;
  std::optional<std::string> clock;  // "lockstep" or "realtime"
  std::optional<uint32_t> deadline_ms;
  std::optional<uint32_t> period_ms;
  std::optional<std::string> name;
  bool json = false;
  // --watch-token: watch_access WATCH_ACCESS_TOKEN.
  bool watch_token = false;
  // Where to write the watch token (mode 0600); empty: print it as
  // "watch token: …" after the summary (not with --json).
  std::string watch_token_out;
};

int CreateSessionCommand(const ConnectOptions& connect,
                         const CreateSessionFlags& flags, std::ostream& out,
                         std::ostream& err);
int ListSessionsCommand(const ConnectOptions& connect, bool json,
                        std::ostream& out, std::ostream& err);
int ShowSessionCommand(const ConnectOptions& connect, const std::string& id,
                       bool json, std::ostream& out, std::ostream& err);
int CloseSessionCommand(const ConnectOptions& connect, const std::string& id,
                        bool json, std::ostream& out, std::ostream& err);

struct WatchFlags {
  std::string session_id;
  std::optional<uint64_t> from_tick;
  // Print the frame of the current state (or of from_tick) and exit.
  bool once = false;
  // Plain lines even when stdout is a terminal.
  bool lines = false;
  // The stream's deadline.
  absl::Duration max_duration = absl::Hours(24);
  // Whether `out` is a terminal (frames) or not (lines).
  bool terminal = false;
  // The terminal's size, 0 when unknown: the maze is cropped to fit.
  int terminal_columns = 0;
  int terminal_rows = 0;
};

int WatchCommand(const ConnectOptions& connect, const WatchFlags& flags,
                 std::ostream& out, std::ostream& err);

// The command line of the commands above: server-info, health, session
// create|list|show|close, watch. Follows ExperimentCommands
// (sweep_commands.h): the constructor adds the subcommands, Run runs the
// one that was chosen.
class SessionCommands {
 public:
  explicit SessionCommands(CLI::App& app);
  // After app.parse(): the exit code of the chosen subcommand, if it is one
  // of these.
  std::optional<int> Run(const ConnectOptions& connect, std::ostream& out,
                         std::ostream& err);

 private:
  void AddCreate(CLI::App& session);
  void AddWatch(CLI::App& app);

  bool json_ = false;
  CLI::App* info_ = nullptr;
  CLI::App* health_ = nullptr;
  CLI::App* create_cmd_ = nullptr;
  CLI::App* list_ = nullptr;
  CLI::App* show_ = nullptr;
  CLI::App* close_ = nullptr;
  CLI::App* watch_cmd_ = nullptr;

  CreateSessionFlags create_;
  uint64_t seed_ = 0, ticks_ = 0;
  uint32_t agents_ = 0, deadline_ms_ = 0, period_ms_ = 0;
  std::string clock_, name_;
  CLI::Option* seed_opt_ = nullptr;
  CLI::Option* ticks_opt_ = nullptr;
  CLI::Option* agents_opt_ = nullptr;
  CLI::Option* clock_opt_ = nullptr;
  CLI::Option* deadline_opt_ = nullptr;
  CLI::Option* period_opt_ = nullptr;
  CLI::Option* name_opt_ = nullptr;
  std::string session_id_;

  WatchFlags watch_;
  uint64_t from_tick_ = 0;
  double max_seconds_ = 86400;
  CLI::Option* from_opt_ = nullptr;
};

}  // namespace umwelt::client

#endif  // UMWELT_TOOLS_UMWELT_COMMANDS_H_
