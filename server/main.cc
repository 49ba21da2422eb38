// umwelt-server: the authoritative maze server.
//
//   umwelt-server [--listen 127.0.0.1:50051] [--log-level info]
//                 [--record-dir umwelt-recordings | --no-record] [limits…]
//                 [--tls-cert FILE --tls-key FILE [--tls-client-ca FILE]]
//                 [--insecure-listen] [--admin-token-file FILE | --open-admin]
//
// The first line on stdout is "listening on HOST:PORT". SIGINT and SIGTERM
// stop it cleanly: health goes NOT_SERVING and new sessions are refused at
// once, running sessions may finish for up to --drain-timeout seconds (a
// second signal cuts that short), then the rest end, calls drain, exit 0.
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <iostream>

#include "CLI/CLI.hpp"
#include "server/service/server.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "umwelt/version.h"
#include "wire/signals.h"

namespace {

int signal_pipe[2] = {-1, -1};

void OnSignal(int sig) {
  const unsigned char byte = static_cast<unsigned char>(sig);
  // Nothing else is async-signal-safe here; a full pipe loses nothing.
  (void)!write(signal_pipe[1], &byte, 1);
}

using umwelt::service::ServerConfig;

// Every flag, as parsed; Configure turns them into a ServerConfig.
struct Flags {
  ServerConfig config;
  std::string log_level = "info";
  double ttl_s = 600;
  umwelt::service::TlsConfig tls;
  std::string admin_token_file;
  double keepalive_s = 60, keepalive_timeout_s = 20;
  double max_age_s = 0, max_age_grace_s = 30;
  double drain_s = 0;
  int parent_pid = 0;
  bool no_record = false;
  std::string record_sync;
};

void AddLimitOptions(CLI::App& app, Flags& f) {
  auto& limits = f.config.registry.limits;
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
  app.add_option("--max-annotation-bytes", limits.max_annotation_bytes,
                 "largest annotation an agent may attach to an experiment, "
                 "serialized; 0: none accepted")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1u << 16));
  // A standalone server limits each connection: generous for one agent
  // (a lockstep agent on loopback makes about 50 000 ticks/s), to be
  // raised for clients that batch many agents on one connection.
  limits.max_experiments_per_second = 100'000;
  app.add_option("--max-experiments-per-second",
                 limits.max_experiments_per_second,
                 "experiments one connection may send per second (bursts "
                 "of one second's worth); 0: no limit")
      ->capture_default_str()
      ->check(CLI::Range(0u, 100'000'000u));
}

void AddSessionOptions(CLI::App& app, Flags& f) {
  app.add_option("--session-ttl", f.ttl_s,
                 "seconds an ended session stays readable before it is reaped")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--tick-history", f.config.registry.session.tick_history,
                 "ticks each session keeps for late watchers")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  app.add_option("--watcher-buffer", f.config.registry.session.watcher_buffer,
                 "messages a watcher may fall behind before it is dropped")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  f.config.record.dir = "umwelt-recordings";
  auto* record_dir_opt =
      app.add_option("--record-dir", f.config.record.dir,
                     "records every session into this directory, one file "
                     "per session named SESSION_ID.umwrec (created if "
                     "missing; relative to the working directory)")
          ->capture_default_str();
  app.add_flag("--no-record", f.no_record, "record nothing")
      ->excludes(record_dir_opt);
  app.add_option("--record-queue", f.config.record.queue_entries,
                 "entries a session's recording may fall behind the disk "
                 "before it stops (the file keeps what came before)")
      ->capture_default_str()
      ->check(CLI::Range(16u, 1u << 24));
  app.add_option("--record-queue-total", f.config.record.total_queue_entries,
                 "entries all the recordings together may fall behind the "
                 "disk; past it, the recording that would add one stops the "
                 "same way (a bound on the memory they take)")
      ->capture_default_str()
      ->check(CLI::Range(16u, 1u << 26));
  f.record_sync =
      umwelt::service::RecordSyncName(f.config.record.sync_every_ticks);
  app.add_option("--record-sync", f.record_sync,
                 "when recordings are put on the disk (fdatasync): none "
                 "(the operating system decides), tick (after every write "
                 "of a tick) or N (every N ticks); docs/recordings.md")
      ->capture_default_str()
      ->check([](const std::string& v) {
        auto n = umwelt::service::ParseRecordSync(v);
        return n.ok() ? std::string() : std::string(n.status().message());
      });
}

void AddSecurityOptions(CLI::App& app, Flags& f) {
  auto* cert = app.add_option("--tls-cert", f.tls.cert_file,
                              "PEM certificate chain: serve TLS")
                   ->check(CLI::ExistingFile);
  auto* key = app.add_option("--tls-key", f.tls.key_file,
                             "PEM private key of --tls-cert")
                  ->check(CLI::ExistingFile);
  auto* client_ca =
      app.add_option("--tls-client-ca", f.tls.client_ca_file,
                     "PEM CA bundle: mutual TLS, clients must present a "
                     "certificate signed by one of these")
          ->check(CLI::ExistingFile);
  cert->needs(key);
  key->needs(cert);
  client_ca->needs(cert);
  app.add_flag("--insecure-listen", f.config.insecure_listen,
               "allow plaintext on an address other than loopback (a "
               "private network only)");
  app.add_option("--admin-token-file", f.admin_token_file,
                 "file holding the admin token that CreateSession, "
                 "CloseSession and ForkSession need (at least 16 "
                 "characters); unset: open to every caller, which with TLS "
                 "off loopback needs --open-admin")
      ->check(CLI::ExistingFile);
  app.add_flag("--open-admin", f.config.open_admin,
               "with TLS on an address other than loopback, serve without "
               "--admin-token-file or --tls-client-ca: anyone who reaches "
               "the server may create, close and fork sessions");
}

void AddConnectionOptions(CLI::App& app, Flags& f) {
  app.add_option("--keepalive-time", f.keepalive_s,
                 "seconds between keepalive pings to an idle connection")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 86400.0));
  app.add_option("--keepalive-timeout", f.keepalive_timeout_s,
                 "seconds to wait for a ping's answer before dropping the "
                 "connection")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--max-connection-age", f.max_age_s,
                 "seconds after which a connection is asked to reconnect "
                 "(clients resume); 0: never")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--max-connection-age-grace", f.max_age_grace_s,
                 "seconds calls on an aged connection may still take")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--drain-timeout", f.drain_s,
                 "on SIGTERM, seconds running sessions may go on (health "
                 "NOT_SERVING, no new sessions) before they are closed")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--parent-pid", f.parent_pid,
                 "stop (as on SIGTERM) when process PID, which started this "
                 "server, ends; for programs that start a server of their own")
      ->check(CLI::Range(1, 1 << 30));
}

// The parsed flags into f.config; false (having said why) when the admin
// token file is not fit.
bool Configure(Flags& f) {
  ServerConfig& config = f.config;
  if (f.no_record) config.record.dir.clear();
  config.record.sync_every_ticks =
      *umwelt::service::ParseRecordSync(f.record_sync);
  config.registry.session_ttl = absl::Seconds(f.ttl_s);
  if (!f.tls.cert_file.empty()) config.tls = f.tls;
  if (!f.admin_token_file.empty()) {
    auto token = umwelt::service::ReadAdminToken(f.admin_token_file);
    if (!token.ok()) {
      std::cerr << "umwelt-server: " << token.status().message() << "\n";
      return false;
    }
    config.admin_token = *std::move(token);
  }
  config.keepalive_time = absl::Seconds(f.keepalive_s);
  config.keepalive_timeout = absl::Seconds(f.keepalive_timeout_s);
  if (f.max_age_s > 0) config.max_connection_age = absl::Seconds(f.max_age_s);
  config.max_connection_age_grace = absl::Seconds(f.max_age_grace_s);
  return true;
}

// The handler only writes the signal's number to a pipe (a thread of a
// library may be the one the signal is delivered to); the shutdown runs
// as ordinary code in main, which waits on the pipe.
bool CatchSignals() {
  if (pipe(signal_pipe) != 0) return false;
  umwelt::wire::HandleStopSignals(OnSignal);
  return true;
}

void LogStarted(umwelt::service::Server& server, const Flags& f) {
  std::cout << "listening on " << server.address() << std::endl;
  spdlog::info("umwelt-server {} listening on {} ({}{})", umwelt::kVersion,
               server.address(), server.tls() ? "TLS" : "plaintext",
               f.tls.client_ca_file.empty() ? "" : ", client certificates");
  if (f.config.record.dir.empty()) {
    spdlog::info("recording nothing (--no-record)");
  } else {
    spdlog::info(
        "recording every session into {} (--record-sync {})",
        f.config.record.dir,
        umwelt::service::RecordSyncName(f.config.record.sync_every_ticks));
  }
}

// Waits for SIGINT or SIGTERM, drains for up to `drain_s` (a second
// signal cuts it short), and shuts the server down.
void ServeUntilSignalled(umwelt::service::Server& server, double drain_s) {
  unsigned char sig = 0;
  while (read(signal_pipe[0], &sig, 1) < 0 && errno == EINTR) {
  }
  const char* name = sig == SIGINT ? "SIGINT" : "SIGTERM";
  server.StartDrain();
  if (drain_s > 0 && server.RunningSessions() > 0) {
    spdlog::info(
        "received {}: health NOT_SERVING; {} running session(s) may go on "
        "for up to {} s (signal again to stop now)",
        name, server.RunningSessions(), drain_s);
    const absl::Time until = absl::Now() + absl::Seconds(drain_s);
    struct pollfd fd = {.fd = signal_pipe[0], .events = POLLIN, .revents = 0};
    while (server.RunningSessions() > 0 && absl::Now() < until) {
      if (poll(&fd, 1, 100) > 0) break;  // a second signal
    }
  }
  spdlog::info("received {}, shutting down", name);
  server.Shutdown(absl::Seconds(2));
  spdlog::info("stopped");
}

int Run(int argc, char** argv) {
  Flags flags;
  CLI::App app{"umwelt-server: the authoritative Umwelt maze server"};
  app.set_version_flag("--version", umwelt::kVersion);
  app.add_option("--listen", flags.config.listen,
                 "HOST:PORT to listen on; port 0 picks a free one")
      ->capture_default_str();
  app.add_option("--log-level", flags.log_level,
                 "trace, debug, info, warn, error, critical or off")
      ->capture_default_str()
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}));
  AddLimitOptions(app, flags);
  AddSessionOptions(app, flags);
  AddSecurityOptions(app, flags);
  AddConnectionOptions(app, flags);
  CLI11_PARSE(app, argc, argv);
  if (!Configure(flags)) return 2;

  spdlog::set_default_logger(spdlog::stderr_color_mt("umwelt-server"));
  spdlog::set_level(spdlog::level::from_str(flags.log_level));
  if (!CatchSignals()) {
    std::cerr << "umwelt-server: cannot create a pipe for signals\n";
    return 1;
  }
  if (flags.parent_pid > 0) umwelt::wire::EndWithParent(flags.parent_pid);
  auto server = umwelt::service::Server::Start(flags.config);
  if (!server.ok()) {
    std::cerr << "umwelt-server: " << server.status().message() << "\n";
    return 1;
  }
  LogStarted(**server, flags);
  ServeUntilSignalled(**server, flags.drain_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
