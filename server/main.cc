// umwelt-server: the authoritative maze server.
//
//   umwelt-server [--listen 127.0.0.1:50051] [--log-level info]
//                 [--record-dir umwelt-recordings | --no-record] [limits…]
//
// The first line on stdout is "listening on HOST:PORT". SIGINT and SIGTERM
// stop it cleanly: health goes NOT_SERVING, sessions end, calls drain, exit 0.
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <iostream>

#include "CLI/CLI.hpp"
#include "server/service/server.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"

namespace {

int signal_pipe[2] = {-1, -1};

void OnSignal(int sig) {
  const unsigned char byte = static_cast<unsigned char>(sig);
  // Nothing else is async-signal-safe here; a full pipe loses nothing.
  (void)!write(signal_pipe[1], &byte, 1);
}

int Run(int argc, char** argv) {
  using umwelt::service::ServerConfig;
  ServerConfig config;
  auto& limits = config.registry.limits;
  std::string log_level = "info";
  double ttl_s = 600;

  CLI::App app{"umwelt-server: the authoritative Umwelt maze server"};
  app.set_version_flag("--version", umwelt::service::kServerVersion);
  app.add_option("--listen", config.listen,
                 "HOST:PORT to listen on; port 0 picks a free one")
      ->capture_default_str();
  app.add_option("--log-level", log_level,
                 "trace, debug, info, warn, error, critical or off")
      ->capture_default_str()
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--max-sessions", limits.max_sessions,
                 "sessions running at once")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1000000u));
  app.add_option("--max-agents-per-session", limits.max_agents_per_session)
      ->capture_default_str()
      ->check(CLI::Range(1u, 4096u));
  app.add_option("--max-watchers-per-session", limits.max_watchers_per_session)
      ->capture_default_str()
      ->check(CLI::Range(0u, 4096u));
  app.add_option("--max-maze-side", limits.maze.max_side,
                 "largest maze width or height, in cells")
      ->capture_default_str()
      ->check(CLI::Range(2, 1 << 16));
  app.add_option("--max-maze-cells", limits.maze.max_cells,
                 "largest maze, in cells")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{4}, int64_t{1} << 28));
  app.add_option("--max-tick-limit", limits.max_tick_limit,
                 "largest tick limit a session may ask for")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 40));
  app.add_option("--max-message-bytes", limits.max_message_bytes,
                 "largest request message")
      ->capture_default_str()
      ->check(CLI::Range(1024u, 1u << 30));
  app.add_option("--max-batch", limits.max_batch,
                 "experiments in one ExperimentStream request")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 20));
  app.add_option("--session-ttl", ttl_s,
                 "seconds an ended session stays readable before it is reaped")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--tick-history", config.registry.session.tick_history,
                 "ticks each session keeps for late watchers")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  app.add_option("--watcher-buffer", config.registry.session.watcher_buffer,
                 "messages a watcher may fall behind before it is dropped")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  config.record.dir = "umwelt-recordings";
  bool no_record = false;
  auto* record_dir_opt =
      app.add_option("--record-dir", config.record.dir,
                     "records every session into this directory, one file "
                     "per session named SESSION_ID.umwrec (created if "
                     "missing; relative to the working directory)")
          ->capture_default_str();
  app.add_flag("--no-record", no_record, "record nothing")
      ->excludes(record_dir_opt);
  app.add_option("--record-queue", config.record.queue_entries,
                 "entries a session's recording may fall behind the disk "
                 "before it stops (the file keeps what came before)")
      ->capture_default_str()
      ->check(CLI::Range(16u, 1u << 24));
  CLI11_PARSE(app, argc, argv);
  if (no_record) config.record.dir.clear();
  config.registry.session_ttl = absl::Seconds(ttl_s);

  spdlog::set_default_logger(spdlog::stderr_color_mt("umwelt-server"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  // The handler only writes the signal's number to a pipe (a thread of a
  // library may be the one the signal is delivered to); the shutdown runs
  // as ordinary code in main, which waits on the pipe.
  if (pipe(signal_pipe) != 0) {
    std::cerr << "umwelt-server: cannot create a pipe for signals\n";
    return 1;
  }
  struct sigaction action = {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  auto server = umwelt::service::Server::Start(config);
  if (!server.ok()) {
    std::cerr << "umwelt-server: " << server.status().message() << "\n";
    return 1;
  }
  std::cout << "listening on " << (*server)->address() << std::endl;
  spdlog::info("umwelt-server {} listening on {}",
               umwelt::service::kServerVersion, (*server)->address());
  if (config.record.dir.empty()) {
    spdlog::info("recording nothing (--no-record)");
  } else {
    spdlog::info("recording every session into {}", config.record.dir);
  }

  unsigned char sig = 0;
  while (read(signal_pipe[0], &sig, 1) < 0 && errno == EINTR) {
  }
  spdlog::info("received {}, shutting down",
               sig == SIGINT ? "SIGINT" : "SIGTERM");
  (*server)->Shutdown(absl::Seconds(2));
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
