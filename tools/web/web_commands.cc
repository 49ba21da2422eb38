#include "tools/web/web_commands.h"

#include <pthread.h>
#include <signal.h>

#include "client/config_file.h"
#include "client/exit_codes.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "tools/web/gateway.h"
#include "wire/signals.h"

namespace umwelt::web {

WebCommands::WebCommands(CLI::App& app) {
  web_ = app.add_subcommand(
      "web",
      "serve the live web viewer: the server's sessions as they run, and "
      "recordings to replay, in a browser");
  web_->add_option("--listen", listen_,
                   "HOST:PORT to serve on (port 0: any free port)")
      ->capture_default_str();
  web_->add_flag("--insecure-listen", insecure_listen_,
                 "allow a --listen address that is not loopback (plain "
                 "HTTP: whoever reaches it can watch the public sessions)");
  web_->add_option("--recordings", recordings_,
                   "serve the recording files in DIR (no server needed); "
                   "without it, the server's recordings")
      ->check(CLI::ExistingDirectory);
  web_->add_option("--window", window_, "ticks per window of the charts")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1000000u));
  web_->add_option("--valences", valences_file_,
                   "the motivation model that says which interactions count "
                   "as negative valence (umwelt-el --valences; default the "
                   "paper's)")
      ->check(CLI::ExistingFile);
  web_->add_option("--max-viewers", max_viewers_,
                   "streams open at once (browsers watching, replays "
                   "loading)")
      ->capture_default_str()
      ->check(CLI::Range(1u, 4096u));
  web_->add_option("--send-buffer-kb", send_buffer_kb_,
                   "each connection's kernel send buffer; 0: the kernel's "
                   "own (it grows to megabytes, which a viewer that stops "
                   "reading fills before the gateway resynchronises it)")
      ->capture_default_str()
      ->check(CLI::Range(0u, 65536u));
  web_->add_option("--recording-cache-mb", cache_mb_,
                   "memory for recordings being replayed")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 20));
  web_->add_option("--parent-pid", parent_pid_,
                   "stop (as on SIGTERM) when process PID, which started "
                   "this gateway, ends")
      ->check(CLI::Range(1, 1 << 30));
  web_->add_option("--log-level", log_level_, "the gateway's log level")
      ->capture_default_str()
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}));
  web_->footer(
      "The page asks for a session's watch token when it needs one and sends "
      "it in a request header, never in a URL; the gateway logs no header. "
      "With --watch-token-file or --admin-token-file the gateway's own token "
      "is used when the page sends none. Stop with Ctrl-C.");
}

std::optional<int> WebCommands::Run(const client::ConnectOptions& connect,
                                    bool server_given, std::ostream& out,
                                    std::ostream& err) {
  if (!web_->parsed()) return std::nullopt;
  spdlog::set_default_logger(spdlog::stderr_color_mt("umwelt-web"));
  spdlog::set_level(spdlog::level::from_str(log_level_));

  GatewayOptions options;
  options.listen = listen_;
  options.insecure_listen = insecure_listen_;
  options.max_viewers = max_viewers_;
  options.send_buffer_bytes = size_t{send_buffer_kb_} << 10;
  options.recordings_dir = recordings_;
  options.use_server = server_given || recordings_.empty();
  options.feed.window = window_;
  options.library.window = window_;
  options.library.cache_bytes = size_t{cache_mb_} << 20;
  if (!valences_file_.empty()) {
    auto text = client::ReadTextFile(valences_file_);
    auto valences = text.ok() ? el::ParseValences(*text, valences_file_)
                              : absl::StatusOr<el::Valences>(text.status());
    if (!valences.ok()) {
      err << "umwelt web: " << valences.status().message() << std::endl;
      return client::kExitUsage;
    }
    options.feed.valences = *valences;
    options.library.valences = *valences;
  }

  // SIGINT and SIGTERM are taken by sigwait below; blocked before any
  // thread starts, so that every thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  if (parent_pid_ > 0) wire::EndWithParent(parent_pid_);
  // A browser that goes away mid-write must not end the process.
  signal(SIGPIPE, SIG_IGN);

  auto gateway = Gateway::Start(options, connect);
  if (!gateway.ok()) {
    err << "umwelt web: " << gateway.status().message() << std::endl;
    return absl::IsInvalidArgument(gateway.status()) ? client::kExitUsage
                                                     : client::kExitError;
  }
  out << "serving http://" << (*gateway)->address() << std::endl;
  if (options.use_server) {
    out << "sessions from the umwelt server at " << connect.server;
  } else {
    out << "no server";
  }
  out << "; recordings from "
      << (recordings_.empty() ? std::string("the server") : recordings_)
      << std::endl;
  int sig = 0;
  sigwait(&signals, &sig);
  (*gateway)->Stop();
  return client::kExitOk;
}

}  // namespace umwelt::web
