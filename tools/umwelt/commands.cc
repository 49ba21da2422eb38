#include "tools/umwelt/commands.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/config_file.h"
#include "client/describe.h"
#include "client/render.h"
#include "client/tick_display.h"
#include "client/world_view.h"
#include "tools/umwelt/cli_checks.h"
#include "wire/convert.h"
#include "world/maze.h"

namespace umwelt::client {
namespace {

int Fail(std::ostream& err, const absl::Status& status) {
  err << "umwelt: " << DescribeStatus(status) << std::endl;
  return kExitError;
}

int UsageError(std::ostream& err, absl::string_view what) {
  err << "umwelt: " << what << std::endl;
  return kExitUsage;
}

// The config a `session create` command line describes: the file, then
// the flags over it. Errors are the user's (exit code 2).
absl::StatusOr<v1::SessionConfig> BuildConfig(const CreateSessionFlags& f) {
  v1::SessionConfig config;
  if (!f.config_file.empty()) {
    auto loaded = LoadSessionConfig(f.config_file);
    if (!loaded.ok()) return loaded.status();
    config = *std::move(loaded);
  }
  if (!f.maze.empty()) config.mutable_maze()->set_builtin(f.maze);
  if (!f.maze_file.empty()) {
    auto text = ReadTextFile(f.maze_file);
    if (!text.ok()) return text.status();
    // Checked here so that the error names the file; the server checks
    // again, against its limits.
    const world::MazeLimits any{
        .max_side = std::numeric_limits<int32_t>::max() / 2,
        .max_cells = std::numeric_limits<int64_t>::max() / 4};
    auto maze = world::Maze::Parse(*text, f.maze_file, any);
    if (!maze.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(f.maze_file, ": ", maze.status().message()));
    }
    config.mutable_maze()->set_text(*std::move(text));
  }
  if (f.seed) config.set_seed(*f.seed);
  if (f.ticks) config.set_tick_limit(*f.ticks);
  if (f.agents) config.set_agents(*f.agents);
  if (f.clock) {
    const std::string mode = absl::AsciiStrToLower(*f.clock);
    if (mode == "lockstep") {
      config.mutable_clock()->set_mode(v1::CLOCK_MODE_LOCKSTEP);
    } else if (mode == "realtime") {
      config.mutable_clock()->set_mode(v1::CLOCK_MODE_REALTIME);
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          "--clock ", *f.clock, ": expected lockstep or realtime"));
    }
  }
  if (f.deadline_ms) config.mutable_clock()->set_deadline_ms(*f.deadline_ms);
  if (f.period_ms) config.mutable_clock()->set_period_ms(*f.period_ms);
  if (f.name) config.set_name(*f.name);
  if (f.watch_token || !f.watch_token_out.empty()) {
    config.set_watch_access(v1::WATCH_ACCESS_TOKEN);
  }
  return config;
}

// --once: the state at from_tick (default: now), drawn once.
int WatchOnce(const Connection& conn, const WatchFlags& flags,
              const v1::SessionInfo& info, std::ostream& out,
              std::ostream& err) {
  v1::StreamTicksRequest req;
  req.set_session_id(flags.session_id);
  if (flags.from_tick) req.set_from_tick(*flags.from_tick);
  auto reader = conn.StreamTicks(req, absl::Now() + conn.options().timeout);

  WorldView view;
  auto reached = [&] {
    return view.synced() &&
           (!flags.from_tick || view.tick() >= *flags.from_tick);
  };
  v1::StreamTicksResponse msg;
  while (!reached() && reader->Read(&msg)) {
    if (msg.has_keyframe()) {
      if (absl::Status s = view.Reset(msg.keyframe()); !s.ok()) {
        reader->Stop();  // the keyframe is the error
        return Fail(err, s);
      }
    } else if (msg.has_tick()) {
      if (absl::Status s = view.Apply(msg.tick()); !s.ok()) {
        err << "umwelt: warning: " << s.message() << std::endl;
      }
    } else if (msg.has_end()) {
      break;
    }
  }
  if (!view.synced()) {
    if (absl::Status s = reader->Finish(); !s.ok()) return Fail(err, s);
    return Fail(err, absl::UnknownError(
                         "the tick stream ended before its first keyframe"));
  }
  reader->Stop();
  RenderOptions render;
  render.tick_limit = info.config().tick_limit();
  out << RenderFrame(view, render);
  out.flush();
  return kExitOk;
}

}  // namespace

int HealthCommand(const ConnectOptions& connect, std::ostream& out,
                  std::ostream& err) {
  auto health = Connection::Unchecked(connect)->CheckHealth();
  if (!health.ok()) return Fail(err, health.status());
  switch (*health) {
    case Health::kServing:
      out << "SERVING\n";
      return kExitOk;
    case Health::kNotServing:
      out << "NOT_SERVING\n";
      return kExitError;
    case Health::kUnknown:
      break;
  }
  out << "UNKNOWN\n";
  return kExitError;
}

int ServerInfoCommand(const ConnectOptions& connect, bool json,
                      std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  out << (json ? ToJson((*conn)->server_info())
               : DescribeServerInfo((*conn)->server_info(), connect.server));
  return kExitOk;
}

int CreateSessionCommand(const ConnectOptions& connect,
                         const CreateSessionFlags& flags, std::ostream& out,
                         std::ostream& err) {
  auto config = BuildConfig(flags);
  if (!config.ok()) return UsageError(err, config.status().message());
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());

  auto created = (*conn)->CreateSession(*config);
  if (!created.ok()) return Fail(err, created.status());
  const v1::CreateSessionResponse& resp = *created;
  if (!flags.watch_token_out.empty()) {
    // Created 0600 before the secret is written into it.
    const int fd = open(flags.watch_token_out.c_str(),
                        O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    const std::string line = resp.watch_token() + "\n";
    const bool written = fd >= 0 && write(fd, line.data(), line.size()) ==
                                        static_cast<ssize_t>(line.size());
    if (fd >= 0) close(fd);
    if (!written) {
      err << "umwelt: session " << resp.session().session_id()
          << " was created, but its watch token could not be written to "
          << flags.watch_token_out << ": " << std::strerror(errno) << "\n";
      return kExitError;
    }
  }
  if (flags.json) {
    out << ToJson(resp.session());
  } else {
    out << resp.session().session_id() << "\n"
        << DescribeSessionSummary(resp.session());
    if (!resp.watch_token().empty() && flags.watch_token_out.empty()) {
      out << "watch token: " << resp.watch_token() << "\n";
    }
  }
  return kExitOk;
}

int ListSessionsCommand(const ConnectOptions& connect, bool json,
                        std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  auto list = (*conn)->ListSessions();
  if (!list.ok()) return Fail(err, list.status());
  out << (json ? ToJson(*list) : DescribeSessionList(*list));
  return kExitOk;
}

int ShowSessionCommand(const ConnectOptions& connect, const std::string& id,
                       bool json, std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  auto info = (*conn)->GetSession(id);
  if (!info.ok()) return Fail(err, info.status());
  out << (json ? ToJson(*info) : DescribeSession(*info));
  return kExitOk;
}

int CloseSessionCommand(const ConnectOptions& connect, const std::string& id,
                        bool json, std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  // CloseSession answers alike whether it closed the session or found it
  // ended; the status before tells them apart.
  auto before = (*conn)->GetSession(id);
  if (!before.ok()) return Fail(err, before.status());
  const bool was_running = before->status() == v1::EPISODE_STATUS_WAITING ||
                           before->status() == v1::EPISODE_STATUS_RUNNING;
  auto closed = (*conn)->CloseSession(id);
  if (!closed.ok()) return Fail(err, closed.status());
  const v1::SessionInfo& s = *closed;
  if (json) {
    out << ToJson(s);
  } else if (was_running && s.status() == v1::EPISODE_STATUS_CLOSED) {
    out << "session " << s.session_id() << " closed at tick " << s.tick()
        << "\n";
  } else {
    // Closing an ended session changes nothing.
    out << "session " << s.session_id() << " had already ended ("
        << wire::EpisodeStatusName(s.status()) << " at tick " << s.tick()
        << ")\n";
  }
  return kExitOk;
}

int WatchCommand(const ConnectOptions& connect, const WatchFlags& flags,
                 std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  auto info = (*conn)->GetSession(flags.session_id);
  if (!info.ok()) return Fail(err, info.status());
  if (flags.once) return WatchOnce(**conn, flags, *info, out, err);

  TickDisplay::Options options;
  options.style = flags.terminal && !flags.lines ? TickDisplay::Style::kFrames
                                                 : TickDisplay::Style::kLines;
  options.render.tick_limit = info->config().tick_limit();
  if (flags.terminal_columns > 0 && flags.terminal_rows > 0) {
    // Room for the border, and for the status line, one line per agent,
    // the legend and a warning.
    const int agents = std::max<int>(
        {info->agents_size(), static_cast<int>(info->config().agents()), 1});
    options.render.max_columns = std::max(1, flags.terminal_columns - 2);
    options.render.max_rows =
        std::max(1, flags.terminal_rows - 2 - (agents + 4));
  }

  v1::StreamTicksRequest req;
  req.set_session_id(flags.session_id);
  if (flags.from_tick) req.set_from_tick(*flags.from_tick);
  auto reader = (*conn)->StreamTicks(req, absl::Now() + flags.max_duration);

  TickDisplay display(options, &out, &err);
  v1::StreamTicksResponse msg;
  while (reader->Read(&msg)) {
    if (absl::Status s = display.Take(msg); !s.ok()) {
      display.Close();
      reader->Stop();  // the stream is the error
      return Fail(err, s);
    }
    if (display.end()) break;
  }
  display.Close();
  const absl::Status status = reader->Finish();
  if (const auto& end = display.end()) {
    switch (end->reason()) {
      case v1::StreamEnd::REASON_SESSION_ENDED:
        return kExitOk;
      case v1::StreamEnd::REASON_TOO_SLOW:
        return Fail(err,
                    absl::ResourceExhaustedError(absl::StrCat(
                        "dropped by the server: ", end->message(),
                        " (e.g. --from-tick ", display.view().tick(), ")")));
      case v1::StreamEnd::REASON_SERVER_STOPPING:
        return Fail(err, absl::UnavailableError(absl::StrCat(
                             "the server is stopping: ", end->message())));
      default:
        return Fail(
            err, absl::UnknownError(absl::StrCat(
                     "the tick stream ended (reason ",
                     static_cast<int>(end->reason()), "): ", end->message())));
    }
  }
  if (absl::IsDeadlineExceeded(status)) {
    return Fail(err, absl::DeadlineExceededError(absl::StrCat(
                         "stopped watching ", flags.session_id, " after ",
                         absl::FormatDuration(flags.max_duration),
                         " (--max-seconds); continue with --from-tick ",
                         display.view().tick())));
  }
  if (!status.ok()) return Fail(err, status);
  return Fail(err, absl::UnknownError(
                       "the server ended the tick stream without saying why "
                       "(no StreamEnd)"));
}

// The command line ----------------------------------------------------------

SessionCommands::SessionCommands(CLI::App& app) {
  info_ = app.add_subcommand(
      "server-info", "the server's versions, capabilities, mazes and limits");
  info_->add_flag("--json", json_, "print the response as JSON");

  health_ = app.add_subcommand(
      "health",
      "the server's health (grpc.health.v1): prints SERVING and exits 0, or "
      "NOT_SERVING (draining) and exits 1");

  CLI::App* session =
      app.add_subcommand("session", "create and manage sessions");
  session->require_subcommand(1);
  AddCreate(*session);
  list_ = session->add_subcommand("list", "the server's sessions");
  list_->add_flag("--json", json_, "print the response as JSON");

  show_ = session->add_subcommand(
      "show", "a session: status, tick, agents and scores, config");
  show_->add_option("id", session_id_, "the session id")->required();
  show_->add_flag("--json", json_, "print the SessionInfo as JSON");

  close_ = session->add_subcommand("close", "end a session (status CLOSED)");
  close_->add_option("id", session_id_, "the session id")->required();
  close_->add_flag("--json", json_, "print the SessionInfo as JSON");

  AddWatch(app);
}

void SessionCommands::AddCreate(CLI::App& session) {
  create_cmd_ = session.add_subcommand(
      "create",
      "create a session; prints its id on the first line, then a summary");
  create_cmd_
      ->add_option("--config", create_.config_file,
                   "a SessionConfig in protobuf text format (.txtpb, "
                   ".textproto, .pbtxt, .cfg) or JSON (.json, or content "
                   "starting with '{'); the flags below override it")
      ->check(CLI::ExistingFile);
  auto* maze_opt = create_cmd_->add_option(
      "--maze", create_.maze,
      "a built-in maze, e.g. paper-8x10 (server-info lists them)");
  auto* maze_file_opt =
      create_cmd_
          ->add_option("--maze-file", create_.maze_file,
                       "a maze in the text format ('#' wall, '.' free, 'f' "
                       "food, 'S' start)")
          ->check(CLI::ExistingFile);
  maze_opt->excludes(maze_file_opt);
  seed_opt_ = create_cmd_->add_option("--seed", seed_, "the world's RNG seed")
                  ->check(WholeNumber());
  ticks_opt_ =
      create_cmd_
          ->add_option("--ticks", ticks_, "the tick limit (default 1000)")
          ->check(AtLeastOne());
  agents_opt_ =
      create_cmd_
          ->add_option(
              "--agents", agents_,
              "agents that must join before the first tick (default 1)")
          ->check(AtLeastOne());
  clock_opt_ =
      create_cmd_
          ->add_option("--clock", clock_,
                       "lockstep (a tick when every agent has sent its "
                       "experiment) or realtime (a tick every period)")
          ->check(CLI::IsMember({"lockstep", "realtime"}, CLI::ignore_case));
  deadline_opt_ =
      create_cmd_
          ->add_option("--deadline-ms", deadline_ms_,
                       "lockstep: how long a tick waits for absent agents")
          ->check(AtLeastOne());
  period_opt_ =
      create_cmd_
          ->add_option("--period-ms", period_ms_, "realtime: the tick period")
          ->check(AtLeastOne());
  name_opt_ = create_cmd_->add_option("--name", name_, "a label for people");
  create_cmd_->add_flag("--json", create_.json,
                        "print the new session's SessionInfo as JSON instead");
  create_cmd_->add_flag("--watch-token", create_.watch_token,
                        "only callers with the session's watch token may "
                        "watch it (watch_access WATCH_ACCESS_TOKEN); the token "
                        "is printed, or written to --watch-token-out");
  create_cmd_->add_option("--watch-token-out", create_.watch_token_out,
                          "write the session's watch token to this file "
                          "(mode 0600) instead of printing it");
}

void SessionCommands::AddWatch(CLI::App& app) {
  watch_cmd_ = app.add_subcommand(
      "watch",
      "follow a session's ticks: frames redrawn in place on a terminal, one "
      "line per tick otherwise");
  watch_cmd_->add_option("session", watch_.session_id, "the session id")
      ->required();
  from_opt_ =
      watch_cmd_
          ->add_option(
              "--from-tick", from_tick_,
              "start at this tick (from the newest keyframe at or before it)")
          ->check(WholeNumber());
  watch_cmd_->add_flag("--once", watch_.once,
                       "print the frame of the current state (or of "
                       "--from-tick) and exit");
  watch_cmd_->add_flag("--lines", watch_.lines,
                       "one plain line per tick even on a terminal");
  watch_cmd_->footer(
      "Frames: '#' wall (the border is the wall around the grid), '.' free, "
      "'*' food; the first agent is an arrow showing its heading (^ north, "
      "> east, v south, < west), the n-th agent (n >= 2) the digit n (then "
      "a-z for 10-35). Exit status: 0 when the session ended, 1 when the "
      "stream failed or was dropped (too slow, server stopping).");
  watch_cmd_
      ->add_option("--max-seconds", max_seconds_,
                   "stop watching after this long")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e9));
}

std::optional<int> SessionCommands::Run(const ConnectOptions& connect,
                                        std::ostream& out, std::ostream& err) {
  if (health_->parsed()) return HealthCommand(connect, out, err);
  if (info_->parsed()) return ServerInfoCommand(connect, json_, out, err);
  if (create_cmd_->parsed()) {
    if (seed_opt_->count() > 0) create_.seed = seed_;
    if (ticks_opt_->count() > 0) create_.ticks = ticks_;
    if (agents_opt_->count() > 0) create_.agents = agents_;
    if (clock_opt_->count() > 0) create_.clock = clock_;
    if (deadline_opt_->count() > 0) create_.deadline_ms = deadline_ms_;
    if (period_opt_->count() > 0) create_.period_ms = period_ms_;
    if (name_opt_->count() > 0) create_.name = name_;
    return CreateSessionCommand(connect, create_, out, err);
  }
  if (list_->parsed()) return ListSessionsCommand(connect, json_, out, err);
  if (show_->parsed()) {
    return ShowSessionCommand(connect, session_id_, json_, out, err);
  }
  if (close_->parsed()) {
    return CloseSessionCommand(connect, session_id_, json_, out, err);
  }
  if (watch_cmd_->parsed()) {
    if (from_opt_->count() > 0) watch_.from_tick = from_tick_;
    watch_.max_duration = absl::Seconds(max_seconds_);
    const Terminal terminal = StdoutTerminal();
    watch_.terminal = terminal.is_terminal;
    watch_.terminal_columns = terminal.columns;
    watch_.terminal_rows = terminal.rows;
    return WatchCommand(connect, watch_, out, err);
  }
  return std::nullopt;
}

}  // namespace umwelt::client
