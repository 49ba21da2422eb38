#include "agents/harness/cli.h"

#include <atomic>
#include <iostream>
#include <optional>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "agents/harness/console.h"
#include "agents/harness/metrics.h"
#include "agents/harness/run.h"
#include "client/config_file.h"
#include "client/exit_codes.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "umwelt/version.h"
#include "wire/signals.h"

namespace umwelt::harness {
namespace {

constexpr char kExitCodes[] =
    "Exit codes: 0 the episode finished (TRUNCATED or CLOSED); 1 a runtime "
    "or RPC error (server unreachable or incompatible, connection lost "
    "beyond resumption, experiment refused, or interrupted: it leaves the "
    "session first); 2 a usage or config error (bad "
    "flags, unreadable or invalid --config/--valences, --metrics-out not "
    "writable, a config the server refuses, an unknown or ended --session).";

// Set by SIGINT and SIGTERM: the agent leaves its session and exits.
std::atomic<bool> interrupted{false};

void OnSignal(int) { interrupted.store(true); }

// Passes every event on to several observers.
class Fanout final : public PlayObserver {
 public:
  void Add(PlayObserver* o) { observers_.push_back(o); }
  void OnJoined(const v1::JoinResponse& join,
                const v1::SessionInfo& session) override {
    for (auto* o : observers_) o->OnJoined(join, session);
  }
  void OnTick(const TickRecord& record) override {
    for (auto* o : observers_) o->OnTick(record);
  }
  void OnWindow(const WindowReport& window) override {
    for (auto* o : observers_) o->OnWindow(window);
  }

 private:
  std::vector<PlayObserver*> observers_;
};

class CsvRows final : public PlayObserver {
 public:
  explicit CsvRows(MetricsCsv* csv) : csv_(csv) {}
  void OnTick(const TickRecord& record) override { csv_->WriteTick(record); }

 private:
  MetricsCsv* const csv_;
};

void SetUpLogging(const std::string& level) {
  auto logger = spdlog::stderr_color_mt("umwelt");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
}

// The session config --create and --embedded ask for.
absl::StatusOr<v1::SessionConfig> SessionConfigFor(const CommonFlags& f) {
  v1::SessionConfig config;
  if (!f.config.empty()) {
    auto loaded = client::LoadSessionConfig(f.config);
    if (!loaded.ok()) return loaded.status();
    config = *std::move(loaded);
  }
  if (f.ticks > 0) config.set_tick_limit(f.ticks);
  if (!f.maze.empty()) config.mutable_maze()->set_builtin(f.maze);
  if (f.agents > 0) config.set_agents(f.agents);
  if (f.world_seed_given) {
    config.set_seed(f.world_seed);
  } else if (f.embedded && !config.has_seed()) {
    config.set_seed(f.world_seed);  // the default, 1: a reproducible demo
  }
  if (f.embedded && config.agents() > 1) {
    return absl::InvalidArgumentError(
        "--embedded plays one agent; a session for several needs a server "
        "they can all reach (umwelt-server, then --create --agents N)");
  }
  return config;
}

// Checks combinations the flags alone cannot express.
absl::Status CheckFlags(const CommonFlags& f, const CLI::App& app) {
  const int modes =
      (f.session.empty() ? 0 : 1) + (f.create ? 1 : 0) + (f.embedded ? 1 : 0);
  if (modes != 1) {
    return absl::InvalidArgumentError(
        "give exactly one of --session ID (join a session), --create (create "
        "one on --server) and --embedded (play on an in-process server)");
  }
  if (!f.session.empty()) {
    for (const char* flag :
         {"--config", "--ticks", "--maze", "--agents", "--world-seed"}) {
      if (app.count(flag) > 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(flag,
                         " describes a new session; it goes with --create or "
                         "--embedded, not --session"));
      }
    }
  }
  for (const char* flag :
       {"--server", "--tls", "--tls-ca", "--tls-cert", "--tls-key",
        "--tls-server-name", "--admin-token-file", "--watch-token-file"}) {
    if (f.embedded && app.count(flag) > 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--embedded starts its own server on 127.0.0.1; drop ", flag));
    }
  }
  return absl::OkStatus();
}

int Fail(const std::string& program, const absl::Status& status, int code) {
  std::cerr << program << ": " << status.message() << "\n";
  return code;
}

// The flags that say which session to play in, or what a new one is.
void AddSessionFlags(CLI::App& app, CommonFlags& f) {
  app.add_option("--session", f.session, "join the session with this id");
  app.add_flag(
      "--create", f.create,
      "create a session on --server (paper defaults, changed by "
      "--config, --ticks, --maze, --agents, --world-seed) and join it");
  app.add_flag("--embedded", f.embedded,
               "start an in-process server on 127.0.0.1:0, create a session "
               "on it and play; prints every window, the totals and the final "
               "maze");
  app.add_option("--config", f.config,
                 "session config file, protobuf text format or JSON "
                 "(umwelt.v1.SessionConfig)")
      ->check(CLI::ExistingFile);
  app.add_option("--ticks", f.ticks, "the session's tick limit")
      ->check(CLI::PositiveNumber);
  app.add_option("--maze", f.maze, "built-in maze: paper-8x10, open-8x10");
  app.add_option("--agents", f.agents,
                 "how many agents must join before the session starts")
      ->check(CLI::PositiveNumber);
  app.add_option("--world-seed", f.world_seed,
                 "the session's world seed (--embedded: default 1; --create: "
                 "the config's, else the server draws one)");
}

// The agent's settings, what it writes and how patient it is with the server.
void AddAgentFlags(CLI::App& app, CommonFlags& f) {
  app.add_option("--seed", f.seed, "the agent's seed")->capture_default_str();
  app.add_option("--alpha", f.alpha,
                 "probability of a random primitive experiment at a decision")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--metrics-out", f.metrics_out,
                 "write a CSV row per tick and a summary row to this file");
  app.add_option("--log-level", f.log_level, "diagnostics on stderr")
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--name", f.name,
                 "the agent's label in the session (default: its settings)");
  app.add_option("--window", f.window, "ticks per progress line")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--annotate", f.annotate,
               "attach to each experiment what the agent meant by it (its "
               "intention, or its value): watchers and recordings show it, "
               "and `umwelt trace` draws it");
  app.add_option("--rpc-timeout", f.rpc_timeout_s,
                 "deadline of each unary call, in seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-retries", f.max_retries,
                 "reconnections tried for one experiment after a broken "
                 "connection")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--resume-deadline", f.resume_deadline_s,
                 "give up resuming one experiment after this many seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

// Parses the command line into `app`'s flags; the exit code when the
// program ends here (--help, or a parse error: exit code 2), else nullopt.
std::optional<int> Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return client::kExitUsage;
  }
  return std::nullopt;
}

// What Run is to do, but for where the server is (see Connect): the
// link's patience, the play options, and the session to join or create.
// INVALID_ARGUMENT (exit code 2) for a session config that cannot be made.
absl::StatusOr<AgentRunOptions> RunOptionsFor(const CommonFlags& f) {
  AgentRunOptions options;
  options.link.connect.timeout = absl::Seconds(f.rpc_timeout_s);
  options.link.resume.max_attempts = f.max_retries;
  options.link.resume.give_up_after = absl::Seconds(f.resume_deadline_s);
  options.play.name = f.name;
  options.play.window = f.window;
  options.play.annotate = f.annotate;
  options.play.interrupted = &interrupted;
  options.link.interrupted = &interrupted;
  if (!f.session.empty()) {
    options.session_id = f.session;
  } else {
    auto config = SessionConfigFor(f);
    if (!config.ok()) return config.status();
    options.create = *std::move(config);
  }
  return options;
}

// Points `connect` at the server: for --embedded one started here (kept in
// `server`), else the one the connection flags name. The exit code when
// that fails (1: the embedded server did not start; 2: bad flags or
// files), else nullopt.
std::optional<int> Connect(const std::string& program, const CommonFlags& f,
                           const StartEmbeddedServer& embedded,
                           client::ConnectOptions* connect,
                           std::unique_ptr<EmbeddedServer>* server) {
  if (f.embedded) {
    auto started = embedded();
    if (!started.ok()) {
      return Fail(program, started.status(), client::kExitError);
    }
    *server = *std::move(started);
    connect->server = (*server)->address();
    std::cout << program << " --embedded: an in-process umwelt-server "
              << kVersion << " on " << (*server)->address() << "\n";
    return std::nullopt;
  }
  auto resolved =
      client::ResolveConnection(f.connection, absl::Seconds(f.rpc_timeout_s));
  if (!resolved.ok()) {
    return Fail(program, resolved.status(), client::kExitUsage);
  }
  *connect = *std::move(resolved);
  return std::nullopt;
}

// After a finished episode: prints the totals, writes the summary row of
// --metrics-out (`csv`, may be null) and, for --embedded, draws the final
// maze and stops the server. The exit code.
int Finish(const std::string& program, const CommonFlags& f,
           const Report& report, Console& console, MetricsCsv* csv,
           const client::ConnectOptions& connect, EmbeddedServer* server) {
  console.PrintSummary(report);
  int code = client::kExitOk;
  if (csv != nullptr) {
    if (absl::Status s = csv->WriteSummary(report); !s.ok()) {
      code = Fail(program, s, client::kExitError);
    } else {
      std::cout << "metrics written to " << f.metrics_out << "\n";
    }
  }
  if (server != nullptr) {
    auto keyframe = FetchKeyframe(connect, report.session_id);
    if (!keyframe.ok()) {
      code = Fail(program, keyframe.status(), client::kExitError);
    } else {
      std::cout << "\nthe maze after " << keyframe->tick() << " ticks:\n"
                << DrawMaze(*keyframe);
    }
    server->Shutdown();
  }
  std::cout << std::flush;
  return code;
}

}  // namespace

int Main(int argc, char** argv, AgentCommand& agent,
         const StartEmbeddedServer& embedded) {
  const std::string program = agent.program();
  CLI::App app(agent.description(), program);
  app.footer(kExitCodes);
  CommonFlags f;
  client::AddConnectionFlags(app, &f.connection);
  AddSessionFlags(app, f);
  AddAgentFlags(app, f);
  agent.AddFlags(app);
  if (std::optional<int> code = Parse(app, argc, argv)) return *code;
  f.world_seed_given = app.count("--world-seed") > 0;
  SetUpLogging(f.log_level);

  if (absl::Status s = CheckFlags(f, app); !s.ok()) {
    return Fail(program, s, client::kExitUsage);
  }
  auto policy = agent.MakePolicy(f);
  if (!policy.ok()) return Fail(program, policy.status(), client::kExitUsage);
  absl::StatusOr<AgentRunOptions> options = RunOptionsFor(f);
  if (!options.ok()) {
    return Fail(program, options.status(), client::kExitUsage);
  }

  std::unique_ptr<MetricsCsv> csv;
  if (!f.metrics_out.empty()) {
    auto opened = MetricsCsv::Open(f.metrics_out);
    if (!opened.ok()) return Fail(program, opened.status(), client::kExitUsage);
    csv = *std::move(opened);
  }

  std::unique_ptr<EmbeddedServer> server;
  if (std::optional<int> code =
          Connect(program, f, embedded, &options->link.connect, &server)) {
    return *code;
  }

  Console console(std::cout, (*policy)->value_kind(), (*policy)->memory_name(),
                  f.window);
  CsvRows rows(csv.get());
  Fanout observers;
  observers.Add(&console);
  if (csv != nullptr) observers.Add(&rows);

  wire::HandleStopSignals(OnSignal);
  absl::StatusOr<Report> report = Run(**policy, *options, &observers);
  if (!report.ok()) {
    return Fail(program, report.status(),
                IsUsageError(report.status()) ? client::kExitUsage
                                              : client::kExitError);
  }
  return Finish(program, f, *report, console, csv.get(), options->link.connect,
                server.get());
}

}  // namespace umwelt::harness
