#include "client/commands.h"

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
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/client_context.h"
#include "server/wire/convert.h"
#include "server/world/maze.h"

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

// The session `id`, or the error of GetSession.
absl::StatusOr<v1::SessionInfo> GetSession(const Connection& conn,
                                           const std::string& id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, conn.options().timeout);
  v1::GetSessionRequest req;
  req.set_session_id(id);
  v1::GetSessionResponse resp;
  grpc::Status status = conn.sessions().GetSession(&ctx, req, &resp);
  if (!status.ok()) return conn.Error(status);
  return std::move(*resp.mutable_session());
}

// --once: the state at from_tick (default: now), drawn once.
int WatchOnce(const Connection& conn, const WatchFlags& flags,
              const v1::SessionInfo& info, std::ostream& out,
              std::ostream& err) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, conn.options().timeout);
  AddWatchToken(&ctx, conn.options());
  v1::StreamTicksRequest req;
  req.set_session_id(flags.session_id);
  if (flags.from_tick) req.set_from_tick(*flags.from_tick);
  auto reader = conn.sessions().StreamTicks(&ctx, req);

  WorldView view;
  auto reached = [&] {
    return view.synced() &&
           (!flags.from_tick || view.tick() >= *flags.from_tick);
  };
  v1::StreamTicksResponse msg;
  while (!reached() && reader->Read(&msg)) {
    if (msg.has_keyframe()) {
      if (absl::Status s = view.Reset(msg.keyframe()); !s.ok()) {
        ctx.TryCancel();
        static_cast<void>(
            reader->Finish());  // cancelled: the keyframe is the error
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
    grpc::Status status = reader->Finish();
    if (!status.ok()) return Fail(err, conn.Error(status));
    return Fail(err, absl::UnknownError(
                         "the tick stream ended before its first keyframe"));
  }
  ctx.TryCancel();
  static_cast<void>(reader->Finish());  // CANCELLED: we stopped reading
  RenderOptions render;
  render.tick_limit = info.config().tick_limit();
  out << RenderFrame(view, render);
  out.flush();
  return kExitOk;
}

}  // namespace

int HealthCommand(const ConnectOptions& connect, std::ostream& out,
                  std::ostream& err) {
  auto stub = grpc::health::v1::Health::NewStub(MakeChannel(connect));
  grpc::ClientContext ctx;
  SetDeadline(&ctx, connect.timeout);
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  grpc::Status status = stub->Check(&ctx, req, &resp);
  if (!status.ok()) {
    return Fail(err, CallError(status, connect.server, connect.timeout));
  }
  out << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(
             resp.status())
      << "\n";
  return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING
             ? kExitOk
             : kExitError;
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

  grpc::ClientContext ctx;
  SetDeadline(&ctx, connect.timeout);
  AddAdminToken(&ctx, connect);
  v1::CreateSessionRequest req;
  *req.mutable_config() = *std::move(config);
  v1::CreateSessionResponse resp;
  grpc::Status status = (*conn)->sessions().CreateSession(&ctx, req, &resp);
  if (!status.ok()) return Fail(err, (*conn)->Error(status));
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
  grpc::ClientContext ctx;
  SetDeadline(&ctx, connect.timeout);
  v1::ListSessionsResponse resp;
  grpc::Status status =
      (*conn)->sessions().ListSessions(&ctx, v1::ListSessionsRequest(), &resp);
  if (!status.ok()) return Fail(err, (*conn)->Error(status));
  out << (json ? ToJson(resp) : DescribeSessionList(resp));
  return kExitOk;
}

int ShowSessionCommand(const ConnectOptions& connect, const std::string& id,
                       bool json, std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return Fail(err, conn.status());
  auto info = GetSession(**conn, id);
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
  auto before = GetSession(**conn, id);
  if (!before.ok()) return Fail(err, before.status());
  const bool was_running = before->status() == v1::EPISODE_STATUS_WAITING ||
                           before->status() == v1::EPISODE_STATUS_RUNNING;
  grpc::ClientContext ctx;
  SetDeadline(&ctx, connect.timeout);
  AddAdminToken(&ctx, connect);
  v1::CloseSessionRequest req;
  req.set_session_id(id);
  v1::CloseSessionResponse resp;
  grpc::Status status = (*conn)->sessions().CloseSession(&ctx, req, &resp);
  if (!status.ok()) return Fail(err, (*conn)->Error(status));
  const v1::SessionInfo& s = resp.session();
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
  auto info = GetSession(**conn, flags.session_id);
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

  grpc::ClientContext ctx;
  SetDeadline(&ctx, flags.max_duration);
  AddWatchToken(&ctx, connect);
  v1::StreamTicksRequest req;
  req.set_session_id(flags.session_id);
  if (flags.from_tick) req.set_from_tick(*flags.from_tick);
  auto reader = (*conn)->sessions().StreamTicks(&ctx, req);

  TickDisplay display(options, &out, &err);
  v1::StreamTicksResponse msg;
  while (reader->Read(&msg)) {
    if (absl::Status s = display.Take(msg); !s.ok()) {
      display.Close();
      ctx.TryCancel();
      static_cast<void>(
          reader->Finish());  // cancelled: the stream is the error
      return Fail(err, s);
    }
    if (display.end()) break;
  }
  display.Close();
  grpc::Status status = reader->Finish();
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
  if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    return Fail(err, absl::DeadlineExceededError(absl::StrCat(
                         "stopped watching ", flags.session_id, " after ",
                         absl::FormatDuration(flags.max_duration),
                         " (--max-seconds); continue with --from-tick ",
                         display.view().tick())));
  }
  if (!status.ok()) return Fail(err, (*conn)->Error(status));
  return Fail(err, absl::UnknownError(
                       "the server ended the tick stream without saying why "
                       "(no StreamEnd)"));
}

}  // namespace umwelt::client
