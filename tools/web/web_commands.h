// The web command of the `umwelt` tool (the pattern of ExperimentCommands,
// tools/umwelt/sweep_commands.h):
//
//   umwelt [--server ADDR] [TLS and token flags] web
//          [--listen 127.0.0.1:8080] [--insecure-listen]
//          [--recordings DIR] [--window N] [--valences FILE]
//          [--max-viewers N] [--recording-cache-mb N] [--parent-pid PID]
//          [--log-level L]
//
// Serves the live web viewer (tools/web/gateway.h) until SIGINT or
// SIGTERM. The first line on stdout is "serving http://HOST:PORT". With
// --recordings and without --server it needs no server at all.
// Exit codes: 0 stopped by a signal, 1 the address cannot be bound,
// 2 a usage error.
#ifndef UMWELT_TOOLS_WEB_WEB_COMMANDS_H_
#define UMWELT_TOOLS_WEB_WEB_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "CLI/CLI.hpp"
#include "client/connection.h"

namespace umwelt::web {

class WebCommands {
 public:
  explicit WebCommands(CLI::App& app);

  // After app.parse(): runs `web` if it was chosen and returns its exit
  // code. `connect.server` counts only when `server_given` or when there
  // is no --recordings.
  std::optional<int> Run(const client::ConnectOptions& connect,
                         bool server_given, std::ostream& out,
                         std::ostream& err);

 private:
  CLI::App* web_ = nullptr;
  std::string listen_ = "127.0.0.1:8080";
  bool insecure_listen_ = false;
  std::string recordings_;
  uint32_t window_ = 50;
  std::string valences_file_;
  uint32_t max_viewers_ = 32;
  uint32_t cache_mb_ = 1024;
  uint32_t send_buffer_kb_ = 0;
  int parent_pid_ = 0;
  std::string log_level_ = "warn";
};

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_WEB_COMMANDS_H_
