// The commands of the `umwelt` tool. Each returns the process exit code:
// kExitOk, kExitError (a call failed: the message names the status code
// and the server's sentence) or kExitUsage (the command line or a file it
// names is wrong). Output goes to `out`, messages to `err`.
#ifndef UMWELT_CLIENT_COMMANDS_H_
#define UMWELT_CLIENT_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "absl/time/time.h"
#include "client/connection.h"

namespace umwelt::client {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;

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

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_COMMANDS_H_
