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
//     (client/sweep/commands.h)
//     replay FILE [--speed N] [--from-tick N] [--to-tick N] [--summary]
//                 [--export jsonl] [--salvage] [--lines]
//     verify FILE
//     fork FILE --at-tick T [--name TEXT] [--json]
//     recordings [--json]
//
// Exit codes: 0 success, 1 a call failed (the message names the status
// code and the server's sentence), 2 a usage error (the command line, or
// a file it names).
#include <sys/ioctl.h>
#include <unistd.h>

#include <cstdint>
#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "client/commands.h"
#include "client/connection.h"
#include "client/recording_commands.h"
#include "client/sweep/commands.h"

namespace {

using umwelt::client::kExitOk;
using umwelt::client::kExitUsage;

// A whole number of at least 1 (CLI11's PositiveNumber prints its range
// as a 300-digit double).
CLI::Validator AtLeastOne() {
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
CLI::Validator WholeNumber() {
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

int Run(int argc, char** argv) {
  umwelt::client::ConnectionOptions connection;
  double timeout_s = 10;

  CLI::App app{
      "umwelt: create, inspect and watch sessions of an Umwelt maze server"};
  app.set_version_flag(
      "--version", std::string("umwelt ") + UMWELT_VERSION + " (protocol " +
                       umwelt::client::kProtocol + " revision " +
                       std::to_string(umwelt::client::kProtocolRevision) + ")");
  app.fallthrough();
  app.require_subcommand(1);
  // --server: for sweep and reproduce, run the trials there instead of on
  // an embedded server.
  umwelt::client::AddConnectionFlags(app, &connection);
  app.add_option("--timeout", timeout_s,
                 "seconds to wait for the answer to each call")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 86400.0));

  bool json = false;

  auto* info = app.add_subcommand(
      "server-info", "the server's versions, capabilities, mazes and limits");
  info->add_flag("--json", json, "print the response as JSON");

  auto* health = app.add_subcommand(
      "health",
      "the server's health (grpc.health.v1): prints SERVING and exits 0, or "
      "NOT_SERVING (draining) and exits 1");

  auto* session = app.add_subcommand("session", "create and manage sessions");
  session->require_subcommand(1);

  umwelt::client::CreateSessionFlags create;
  uint64_t seed = 0, ticks = 0;
  uint32_t agents = 0, deadline_ms = 0, period_ms = 0;
  std::string clock, name;
  auto* create_cmd = session->add_subcommand(
      "create",
      "create a session; prints its id on the first line, then a summary");
  create_cmd
      ->add_option("--config", create.config_file,
                   "a SessionConfig in protobuf text format (.txtpb, "
                   ".textproto, .pbtxt, .cfg) or JSON (.json, or content "
                   "starting with '{'); the flags below override it")
      ->check(CLI::ExistingFile);
  auto* maze_opt = create_cmd->add_option(
      "--maze", create.maze,
      "a built-in maze, e.g. paper-8x10 (server-info lists them)");
  auto* maze_file_opt =
      create_cmd
          ->add_option("--maze-file", create.maze_file,
                       "a maze in the text format ('#' wall, '.' free, 'f' "
                       "food, 'S' start)")
          ->check(CLI::ExistingFile);
  maze_opt->excludes(maze_file_opt);
  auto* seed_opt =
      create_cmd->add_option("--seed", seed, "the world's RNG seed")
          ->check(WholeNumber());
  auto* ticks_opt =
      create_cmd->add_option("--ticks", ticks, "the tick limit (default 1000)")
          ->check(AtLeastOne());
  auto* agents_opt =
      create_cmd
          ->add_option(
              "--agents", agents,
              "agents that must join before the first tick (default 1)")
          ->check(AtLeastOne());
  auto* clock_opt =
      create_cmd
          ->add_option("--clock", clock,
                       "lockstep (a tick when every agent has sent its "
                       "experiment) or realtime (a tick every period)")
          ->check(CLI::IsMember({"lockstep", "realtime"}, CLI::ignore_case));
  auto* deadline_opt =
      create_cmd
          ->add_option("--deadline-ms", deadline_ms,
                       "lockstep: how long a tick waits for absent agents")
          ->check(AtLeastOne());
  auto* period_opt =
      create_cmd
          ->add_option("--period-ms", period_ms, "realtime: the tick period")
          ->check(AtLeastOne());
  auto* name_opt = create_cmd->add_option("--name", name, "a label for people");
  create_cmd->add_flag("--json", create.json,
                       "print the new session's SessionInfo as JSON instead");
  create_cmd->add_flag("--watch-token", create.watch_token,
                       "only callers with the session's watch token may "
                       "watch it (watch_access WATCH_ACCESS_TOKEN); the token "
                       "is printed, or written to --watch-token-out");
  create_cmd->add_option("--watch-token-out", create.watch_token_out,
                         "write the session's watch token to this file "
                         "(mode 0600) instead of printing it");

  auto* list_cmd = session->add_subcommand("list", "the server's sessions");
  list_cmd->add_flag("--json", json, "print the response as JSON");

  std::string session_id;
  auto* show_cmd = session->add_subcommand(
      "show", "a session: status, tick, agents and scores, config");
  show_cmd->add_option("id", session_id, "the session id")->required();
  show_cmd->add_flag("--json", json, "print the SessionInfo as JSON");

  auto* close_cmd =
      session->add_subcommand("close", "end a session (status CLOSED)");
  close_cmd->add_option("id", session_id, "the session id")->required();
  close_cmd->add_flag("--json", json, "print the SessionInfo as JSON");

  umwelt::client::WatchFlags watch;
  uint64_t from_tick = 0;
  double max_seconds = 86400;
  auto* watch_cmd = app.add_subcommand(
      "watch",
      "follow a session's ticks: frames redrawn in place on a terminal, one "
      "line per tick otherwise");
  watch_cmd->add_option("session", watch.session_id, "the session id")
      ->required();
  auto* from_opt =
      watch_cmd
          ->add_option(
              "--from-tick", from_tick,
              "start at this tick (from the newest keyframe at or before it)")
          ->check(WholeNumber());
  watch_cmd->add_flag("--once", watch.once,
                      "print the frame of the current state (or of "
                      "--from-tick) and exit");
  watch_cmd->add_flag("--lines", watch.lines,
                      "one plain line per tick even on a terminal");
  watch_cmd->footer(
      "Frames: '#' wall (the border is the wall around the grid), '.' free, "
      "'*' food; the first agent is an arrow showing its heading (^ north, "
      "> east, v south, < west), the n-th agent (n >= 2) the digit n (then "
      "a-z for 10-35). Exit status: 0 when the session ended, 1 when the "
      "stream failed or was dropped (too slow, server stopping).");
  watch_cmd
      ->add_option("--max-seconds", max_seconds,
                   "stop watching after this long")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e9));

  umwelt::sweep::ExperimentCommands experiments(app);
  umwelt::client::ReplayFlags replay;
  double speed = 0;
  uint64_t replay_from = 0, replay_to = 0;
  auto* replay_cmd = app.add_subcommand(
      "replay",
      "show a recording as watch shows a live session (frames on a "
      "terminal, lines otherwise), or summarise or export it");
  replay_cmd->add_option("file", replay.file, "a recording (.umwrec)")
      ->required();
  auto* speed_opt =
      replay_cmd
          ->add_option("--speed", speed,
                       "ticks per second; 0 as fast as possible (default: "
                       "10 in frames, 0 in lines)")
          ->check(CLI::Range(0.0, 1e6));
  auto* replay_from_opt =
      replay_cmd
          ->add_option("--from-tick", replay_from,
                       "start at the newest keyframe at or before this tick, "
                       "paced from this tick on")
          ->check(WholeNumber());
  auto* replay_to_opt =
      replay_cmd->add_option("--to-tick", replay_to, "stop after this tick")
          ->check(WholeNumber());
  replay_cmd->add_flag("--summary", replay.summary,
                       "print config, agents, ticks, scores and whether the "
                       "file is complete");
  replay_cmd
      ->add_option("--export", replay.export_format,
                   "jsonl: one JSON object (a Tick) per line on stdout")
      ->check(CLI::IsMember({"jsonl"}));
  replay_cmd->add_flag("--salvage", replay.salvage,
                       "skip damaged ranges of the file instead of stopping");
  replay_cmd->add_flag("--lines", replay.lines,
                       "one plain line per tick even on a terminal");
  replay_cmd->footer(
      "Exit status: 0; 1 when the file is damaged mid-file (what comes "
      "before is shown; the error names the byte offset); 2 when it cannot "
      "be read at all. A file cut short (a server killed) is a warning.");

  std::string verify_file;
  auto* verify_cmd = app.add_subcommand(
      "verify",
      "re-simulate a recording from its header and input log and check "
      "every tick's state hash");
  verify_cmd->add_option("file", verify_file, "a recording (.umwrec)")
      ->required();
  verify_cmd->footer(
      "Exit status: 0 when every hash is identical, 1 naming the first "
      "divergent tick, 2 for an unreadable or damaged file.");

  umwelt::client::ForkFlags fork;
  auto* fork_cmd = app.add_subcommand(
      "fork",
      "open a live session on the server in a recording's state at a tick; "
      "agents then join it as usual and take over the recorded bodies");
  fork_cmd->add_option("file", fork.file, "a recording (.umwrec)")->required();
  fork_cmd->add_option("--at-tick", fork.at_tick, "the tick to start at")
      ->required()
      ->check(WholeNumber());
  fork_cmd->add_option("--name", fork.name, "a label for the new session");
  fork_cmd->add_flag("--json", fork.json,
                     "print the new session's SessionInfo as JSON");

  auto* recordings_cmd = app.add_subcommand(
      "recordings", "the recordings the server keeps (its --record-dir)");
  recordings_cmd->add_flag("--json", json, "print the response as JSON");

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
  auto& out = std::cout;
  auto& err = std::cerr;
  if (health->parsed()) {
    return umwelt::client::HealthCommand(connect, out, err);
  }
  if (info->parsed()) {
    return umwelt::client::ServerInfoCommand(connect, json, out, err);
  }
  if (create_cmd->parsed()) {
    if (seed_opt->count() > 0) create.seed = seed;
    if (ticks_opt->count() > 0) create.ticks = ticks;
    if (agents_opt->count() > 0) create.agents = agents;
    if (clock_opt->count() > 0) create.clock = clock;
    if (deadline_opt->count() > 0) create.deadline_ms = deadline_ms;
    if (period_opt->count() > 0) create.period_ms = period_ms;
    if (name_opt->count() > 0) create.name = name;
    return umwelt::client::CreateSessionCommand(connect, create, out, err);
  }
  if (list_cmd->parsed()) {
    return umwelt::client::ListSessionsCommand(connect, json, out, err);
  }
  if (show_cmd->parsed()) {
    return umwelt::client::ShowSessionCommand(connect, session_id, json, out,
                                              err);
  }
  if (close_cmd->parsed()) {
    return umwelt::client::CloseSessionCommand(connect, session_id, json, out,
                                               err);
  }
  if (watch_cmd->parsed()) {
    if (from_opt->count() > 0) watch.from_tick = from_tick;
    watch.max_duration = absl::Seconds(max_seconds);
    watch.terminal = isatty(STDOUT_FILENO) == 1;
    struct winsize ws {};
    if (watch.terminal && ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0) {
      watch.terminal_columns = ws.ws_col;
      watch.terminal_rows = ws.ws_row;
    }
    return umwelt::client::WatchCommand(connect, watch, out, err);
  }
  if (replay_cmd->parsed()) {
    if (speed_opt->count() > 0) replay.speed = speed;
    if (replay_from_opt->count() > 0) replay.from_tick = replay_from;
    if (replay_to_opt->count() > 0) replay.to_tick = replay_to;
    replay.terminal = isatty(STDOUT_FILENO) == 1;
    struct winsize ws {};
    if (replay.terminal && ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0) {
      replay.terminal_columns = ws.ws_col;
      replay.terminal_rows = ws.ws_row;
    }
    return umwelt::client::ReplayCommand(replay, out, err);
  }
  if (verify_cmd->parsed()) {
    return umwelt::client::VerifyCommand(verify_file, out, err);
  }
  if (fork_cmd->parsed()) {
    return umwelt::client::ForkCommand(connect, fork, out, err);
  }
  if (recordings_cmd->parsed()) {
    return umwelt::client::ListRecordingsCommand(connect, json, out, err);
  }
  std::cerr << app.help();
  return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
