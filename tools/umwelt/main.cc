// umwelt: the command-line tool of the Umwelt maze service.
//
//   umwelt [--server HOST:PORT] [--timeout SECONDS] [--tls-ca FILE]
//          [--tls-cert FILE --tls-key FILE] [--admin-token-file FILE]
//          [--watch-token-file FILE] COMMAND …
//     server-info [--json]
//     health
//     session create [--config FILE] [--maze NAME | --maze-file FILE]
//                    [--seed N] [--ticks N] [--agents N]
//                    [--clock lockstep|realtime] [--deadline-ms N]
//                    [--period-ms N] [--name TEXT] [--json]
//     session list [--json]
//     session show ID [--json]
//     session close ID [--json]
//     watch SESSION [--from-tick N] [--once] [--lines] [--max-seconds S]
//     sweep SPEC [--out DIR] [--resume] [--shard I/N] [--agent-cmd CMD]
//     merge --out DIR SHARD_DIR…
//     reproduce [--out DIR] [--reps N] [--concurrency N] [--resume]
//     (tools/umwelt/sweep_commands.h)
//     replay FILE [--speed N] [--from-tick N] [--to-tick N] [--summary]
//                 [--export jsonl] [--salvage] [--lines]
//     verify FILE
//     fork FILE --at-tick T [--name TEXT] [--json]
//     recordings [--json]
//     trace FILE|SESSION [--out trace.png] [--agent ID] [--from-tick N]
//           [--to-tick N] [--valences FILE] [--ticks-per-row N]
//           (tools/umwelt/trace_commands.h)
//     web [--listen HOST:PORT] [--insecure-listen] [--recordings DIR]
//         [--window N] [--valences FILE] [--max-viewers N]
//         (tools/web/web_commands.h)
//
// Exit codes: 0 success, 1 a call failed (the message names the status
// code and the server's sentence), 2 a usage error (the command line, or
// a file it names).
#include <cstdint>
#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "client/connection.h"
#include "tools/umwelt/commands.h"
#include "tools/umwelt/recording_commands.h"
#include "tools/umwelt/sweep_commands.h"
#include "tools/umwelt/trace_commands.h"
#include "tools/web/web_commands.h"

namespace {

using umwelt::client::kExitOk;
using umwelt::client::kExitUsage;

int Run(int argc, char** argv) {
  umwelt::client::ConnectionFlags connection;
  double timeout_s = 10;

  CLI::App app{
      "umwelt: create, inspect and watch sessions of an Umwelt maze server"};
  app.set_version_flag(
      "--version", std::string("umwelt ") + umwelt::kVersion + " (protocol " +
                       umwelt::kProtocol + " revision " +
                       std::to_string(umwelt::kProtocolRevision) + ")");
  app.fallthrough();
  app.require_subcommand(1);
  // --server: for sweep and reproduce, run the trials there instead of on
  // an embedded server.
  umwelt::client::AddConnectionFlags(app, &connection);
  app.add_option("--timeout", timeout_s,
                 "seconds to wait for the answer to each call")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 86400.0));

  umwelt::client::SessionCommands sessions(app);
  umwelt::experiments::ExperimentCommands experiments(app);
  umwelt::client::RecordingCommands recordings(app);
  umwelt::client::TraceCommands traces(app);
  umwelt::web::WebCommands web(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Help and version exit 0; every other parse error is a usage error.
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  auto resolved =
      umwelt::client::ResolveConnection(connection, absl::Seconds(timeout_s));
  if (!resolved.ok()) {
    std::cerr << "umwelt: " << resolved.status().message() << "\n";
    return kExitUsage;
  }
  const umwelt::client::ConnectOptions& connect = *resolved;

  if (auto code = experiments.Run(connect, app.count("--server") > 0)) {
    return *code;
  }
  if (auto code = sessions.Run(connect, std::cout, std::cerr)) return *code;
  if (auto code = recordings.Run(connect, std::cout, std::cerr)) return *code;
  if (auto code = traces.Run(connect, std::cout, std::cerr)) return *code;
  if (auto code =
          web.Run(connect, app.count("--server") > 0, std::cout, std::cerr)) {
    return *code;
  }
  std::cerr << app.help();
  return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
