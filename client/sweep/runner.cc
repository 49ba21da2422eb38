#include "client/sweep/runner.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "agents/harness/policies.h"
#include "agents/harness/run.h"
#include "client/connection.h"
#include "server/service/server.h"
#include "server/wire/convert.h"

extern char** environ;

namespace umwelt::sweep {
namespace {

using v1::StreamEnd;

// The trials in flight, so that an interruption can close their sessions.
class InFlight {
 public:
  void Add(const std::string& session) {
    absl::MutexLock lock(&mu_);
    sessions_.insert(session);
  }
  void Remove(const std::string& session) {
    absl::MutexLock lock(&mu_);
    sessions_.erase(session);
  }
  std::vector<std::string> List() const {
    absl::MutexLock lock(&mu_);
    return {sessions_.begin(), sessions_.end()};
  }

 private:
  mutable absl::Mutex mu_;
  absl::flat_hash_set<std::string> sessions_ ABSL_GUARDED_BY(mu_);
};

// Progress on a terminal (a bar redrawn in place) or in a log (a line
// every 10 % or 10 seconds).
class Progress {
 public:
  Progress(const RunOptions& options, uint64_t total, uint64_t done_before)
      : out_(options.progress),
        terminal_(options.progress_is_terminal),
        total_(total),
        done_before_(done_before),
        start_(absl::Now()) {}

  void TrialEnded(bool ok) {
    absl::MutexLock lock(&mu_);
    ++(ok ? done_ : failed_);
    Print(/*final=*/false);
  }
  void Finish() {
    absl::MutexLock lock(&mu_);
    Print(/*final=*/true);
  }

 private:
  void Print(bool final) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (out_ == nullptr) return;
    const absl::Time now = absl::Now();
    const uint64_t finished = done_before_ + done_ + failed_;
    const uint64_t percent = total_ == 0 ? 100 : 100 * finished / total_;
    if (final && finished == last_finished_ && !terminal_) return;
    if (!final) {
      if (terminal_ && now - last_print_ < absl::Milliseconds(100)) return;
      if (!terminal_ && percent / 10 == last_decile_ &&
          now - last_print_ < absl::Seconds(10)) {
        return;
      }
    }
    last_print_ = now;
    last_decile_ = percent / 10;
    last_finished_ = finished;
    const double seconds = absl::ToDoubleSeconds(now - start_);
    const double rate = seconds > 0 ? (done_ + failed_) / seconds : 0;
    std::string eta = "?";
    if (rate > 0) {
      const auto left = static_cast<int64_t>(
          static_cast<double>(total_ - finished) / rate + 0.5);
      eta = absl::StrFormat("%d:%02d", left / 60, left % 60);
    }
    std::string line =
        absl::StrFormat("%d/%d trials (%d%%), %.1f trials/s, ETA %s", finished,
                        total_, percent, rate, eta);
    if (failed_ > 0) absl::StrAppend(&line, ", ", failed_, " failed");
    if (terminal_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * percent / 100);
      std::fprintf(out_, "\r[%s%s] %s\033[K%s",
                   std::string(filled, '#').c_str(),
                   std::string(kWidth - filled, '.').c_str(), line.c_str(),
                   final ? "\n" : "");
    } else {
      std::fprintf(out_, "sweep: %s\n", line.c_str());
    }
    std::fflush(out_);
  }

  FILE* const out_;
  const bool terminal_;
  const uint64_t total_;
  const uint64_t done_before_;
  const absl::Time start_;
  absl::Mutex mu_;
  uint64_t done_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t failed_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_print_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
  uint64_t last_decile_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t last_finished_ ABSL_GUARDED_BY(mu_) = UINT64_MAX;
};

// What the watcher saw.
struct Watched {
  absl::Status status;  // of the stream
  v1::EpisodeStatus episode = v1::EPISODE_STATUS_UNSPECIFIED;
  uint64_t next_tick = 0;  // ticks seen: 0 … next_tick - 1
};

// Reads the session's ticks from tick 0 until the session ends, feeding
// the agent's events to `meter`. A watcher dropped as too slow comes back
// from the tick it needs.
Watched WatchSession(const client::Connection& conn, const std::string& session,
                     absl::Time deadline, Meter* meter) {
  Watched w;
  std::string agent_id;
  for (int attempt = 0; attempt < 10; ++attempt) {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(deadline));
    v1::StreamTicksRequest request;
    request.set_session_id(session);
    request.set_from_tick(w.next_tick);
    client::AddWatchToken(&ctx, conn.options());
    auto reader = conn.sessions().StreamTicks(&ctx, request);
    v1::StreamTicksResponse response;
    bool too_slow = false;
    while (reader->Read(&response)) {
      if (response.has_keyframe()) {
        w.episode = response.keyframe().status();
      } else if (response.has_tick()) {
        const v1::Tick& tick = response.tick();
        w.episode = tick.status();
        if (tick.tick() < w.next_tick) continue;
        for (const auto& event : tick.events()) {
          if (agent_id.empty()) agent_id = event.agent_id();
          if (event.agent_id() == agent_id) meter->Add(tick.tick(), event);
        }
        w.next_tick = tick.tick() + 1;
      } else if (response.has_end()) {
        too_slow = response.end().reason() == StreamEnd::REASON_TOO_SLOW;
      }
    }
    const grpc::Status status = reader->Finish();
    if (!too_slow) {
      w.status = status.ok() ? absl::OkStatus() : conn.Error(status);
      return w;
    }
  }
  w.status = absl::UnavailableError(
      "the trial's watcher was dropped as too slow 10 times");
  return w;
}

absl::Status CloseSession(const client::Connection& conn,
                          const std::string& session) {
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, conn.options().timeout);
  client::AddAdminToken(&ctx, conn.options());
  v1::CloseSessionRequest request;
  request.set_session_id(session);
  v1::CloseSessionResponse response;
  const grpc::Status status =
      conn.sessions().CloseSession(&ctx, request, &response);
  return status.ok() ? absl::OkStatus() : conn.Error(status);
}

absl::StatusOr<std::unique_ptr<harness::Policy>> MakePolicy(
    const v1::SweepArm& arm, const Trial& trial) {
  const auto& v = arm.valences();
  if (arm.agent() == v1::AGENT_KIND_EL) {
    el::Options options;
    options.depth = trial.depth.value_or(4);
    options.alpha = trial.alpha;
    options.seed = trial.agent_seed;
    options.valences = {v.step_ok(), v.step_fail(), v.turn_left(),
                        v.turn_right()};
    auto policy = harness::ElPolicy::Create(options);
    if (!policy.ok()) return policy.status();
    return std::unique_ptr<harness::Policy>(std::move(*policy));
  }
  rl::Options options;
  options.scope = trial.scope.value_or(2);
  options.alpha = trial.alpha;
  options.seed = trial.agent_seed;
  options.gamma = arm.gamma();
  options.algo = arm.rl_algorithm() == v1::RL_ALGORITHM_Q ? rl::Algo::kQ
                                                          : rl::Algo::kPlanner;
  auto policy = harness::RlPolicy::Create(options);
  if (!policy.ok()) return policy.status();
  return std::unique_ptr<harness::Policy>(std::move(*policy));
}

// The last `max` bytes of a file, for an error message.
std::string Tail(const std::string& path, size_t max) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return "";
  std::fseek(f, 0, SEEK_END);
  const long size = std::ftell(f);
  const long from = std::max(0L, size - static_cast<long>(max));
  std::fseek(f, from, SEEK_SET);
  std::string text(static_cast<size_t>(size - from), '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) {
    text.pop_back();
  }
  return text;
}

class Runner {
 public:
  Runner(const Sweep& sweep, const RunOptions& options,
         std::unique_ptr<client::Connection> conn, ResultsDir* results)
      : sweep_(sweep),
        options_(options),
        conn_(std::move(conn)),
        results_(results) {}

  const client::Connection& conn() const { return *conn_; }
  InFlight& in_flight() { return in_flight_; }

  bool Stopping() const {
    return options_.interrupted != nullptr && options_.interrupted->load();
  }

  // Runs one trial and writes its rows; the reason when it failed.
  absl::Status RunTrial(const Trial& trial) {
    const absl::Time start = absl::Now();
    const absl::Time deadline =
        start + absl::Seconds(sweep_.spec.trial_timeout_s());
    v1::CreateSessionRequest create;
    *create.mutable_config() = TrialSession(sweep_.spec, trial);
    v1::CreateSessionResponse created;
    {
      grpc::ClientContext ctx;
      client::SetDeadline(&ctx, conn_->options().timeout);
      client::AddAdminToken(&ctx, conn_->options());
      const grpc::Status status =
          conn_->sessions().CreateSession(&ctx, create, &created);
      if (!status.ok()) return conn_->Error(status);
    }
    const std::string session = created.session().session_id();
    in_flight_.Add(session);
    // Interrupted between the check in the worker and the Add: close now.
    if (Stopping()) (void)CloseSession(*conn_, session);

    const auto& arm = sweep_.spec.arms(trial.arm);
    Meter meter(arm.valences(), sweep_.spec.window());
    Watched watched;
    std::atomic<bool> session_over{false};
    std::thread watcher([&] {
      watched = WatchSession(*conn_, session, deadline, &meter);
      // The agent must not outlive a watcher that gave up (time out).
      if (!watched.status.ok()) (void)CloseSession(*conn_, session);
      session_over = true;
    });

    std::optional<uint64_t> memory;
    absl::Status agent_status;
    const std::string& command =
        options_.agent_cmd.empty() ? arm.command() : options_.agent_cmd;
    if (command.empty()) {
      auto report = RunBuiltIn(arm, trial, session);
      if (report.ok()) {
        memory = report->policy.memory;
      } else {
        agent_status = report.status();
      }
    } else {
      agent_status =
          RunCommand(command, trial, session, deadline, session_over);
    }
    if (!agent_status.ok()) (void)CloseSession(*conn_, session);
    watcher.join();
    in_flight_.Remove(session);

    if (Stopping()) return absl::CancelledError("interrupted");
    if (!agent_status.ok()) return agent_status;
    if (absl::IsDeadlineExceeded(watched.status)) {
      return absl::DeadlineExceededError(
          absl::StrCat("the trial took longer than trial_timeout_s = ",
                       FormatNumber(sweep_.spec.trial_timeout_s()),
                       " s (at tick ", watched.next_tick, ")"));
    }
    if (!watched.status.ok()) return watched.status;
    if (watched.episode != v1::EPISODE_STATUS_TRUNCATED ||
        watched.next_tick != sweep_.spec.ticks()) {
      return absl::AbortedError(absl::StrCat(
          "the session ended ", wire::EpisodeStatusName(watched.episode),
          " after ", watched.next_tick, " of ", sweep_.spec.ticks(), " ticks"));
    }
    TrialResult result = std::move(meter.result());
    result.memory = memory;
    result.wall_s = absl::ToDoubleSeconds(absl::Now() - start);
    if (absl::Status s = results_->Append(trial, result); !s.ok()) return s;
    if (options_.record) {
      // Named by trial rather than by session (the recorder may still be
      // writing its last records: the open file is renamed, not copied).
      const std::string dir = absl::StrCat(results_->dir(), "/recordings/");
      std::rename(absl::StrCat(dir, session, ".umwrec").c_str(),
                  absl::StrCat(dir, "trial-", trial.number, ".umwrec").c_str());
    }
    return absl::OkStatus();
  }

 private:
  absl::StatusOr<harness::Report> RunBuiltIn(const v1::SweepArm& arm,
                                             const Trial& trial,
                                             const std::string& session) {
    auto policy = MakePolicy(arm, trial);
    if (!policy.ok()) return policy.status();
    harness::RunOptions run;
    run.link.connect = harness::FromClientOptions(conn_->options());
    run.link.interrupted = options_.interrupted;
    run.session_id = session;
    run.play.window = sweep_.spec.window();
    run.play.interrupted = options_.interrupted;
    run.play.name = absl::StrCat(arm.label(), " trial ", trial.number);
    return harness::Run(**policy, run);
  }

  // Starts `command` for the trial in a process group of its own, its
  // output in OUT/logs/trial-K.log, and waits for it. The log is removed
  // when the trial succeeds. A program still running 10 s after its
  // session ended, or past the deadline, is stopped.
  absl::Status RunCommand(const std::string& command_template,
                          const Trial& trial, const std::string& session,
                          absl::Time deadline,
                          const std::atomic<bool>& session_over) {
    auto command = ExpandCommand(command_template, trial, sweep_.spec,
                                 conn_->options().server, session);
    if (!command.ok()) return command.status();
    const std::string logs = absl::StrCat(results_->dir(), "/logs");
    mkdir(logs.c_str(), 0755);
    const std::string log = absl::StrCat(logs, "/trial-", trial.number, ".log");

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    posix_spawnattr_setpgroup(&attr, 0);
    sigset_t none, defaults;
    sigemptyset(&none);
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    sigaddset(&defaults, SIGPIPE);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP |
                                        POSIX_SPAWN_SETSIGMASK |
                                        POSIX_SPAWN_SETSIGDEF);
    pid_t pid = 0;
    std::string shell_command = *command;
    char sh[] = "/bin/sh", dash_c[] = "-c";
    char* argv[] = {sh, dash_c, shell_command.data(), nullptr};
    const int err =
        posix_spawn(&pid, "/bin/sh", &actions, &attr, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    if (err != 0) {
      return absl::InternalError(absl::StrCat(
          "cannot start /bin/sh for '", *command, "': ", std::strerror(err)));
    }

    // Waits for the program; it is stopped (SIGTERM, then SIGKILL) when the
    // trial runs out of time, when the sweep is interrupted, or when it
    // lingers 10 s after its session ended.
    int wstatus = 0;
    std::optional<absl::Time> term_sent;
    std::optional<absl::Time> over_since;
    const char* why = "";
    bool killed = false;
    for (;;) {
      const pid_t r = waitpid(pid, &wstatus, WNOHANG);
      if (r == pid) break;
      if (r < 0 && errno != EINTR) {
        return absl::InternalError(
            absl::StrCat("waitpid: ", std::strerror(errno)));
      }
      const absl::Time now = absl::Now();
      if (!over_since && session_over.load()) over_since = now;
      const bool lingering =
          over_since && now > *over_since + absl::Seconds(10);
      if (!term_sent && (now > deadline || Stopping() || lingering)) {
        why = Stopping()       ? "the sweep was interrupted"
              : now > deadline ? "it took longer than trial_timeout_s"
                               : "it was still running 10 s after its "
                                 "session ended";
        kill(-pid, SIGTERM);
        term_sent = now;
      } else if (term_sent && !killed && now > *term_sent + absl::Seconds(5)) {
        kill(-pid, SIGKILL);
        killed = true;
      }
      absl::SleepFor(absl::Milliseconds(20));
    }
    if (term_sent) {
      return absl::DeadlineExceededError(absl::StrCat(
          "the agent command was stopped: ", why, "; its output is in ", log));
    }
    if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0) {
      const std::string how =
          WIFEXITED(wstatus)
              ? absl::StrCat("exited with ", WEXITSTATUS(wstatus))
              : absl::StrCat("was killed by signal ", WTERMSIG(wstatus));
      return absl::AbortedError(absl::StrCat("the agent command '", *command,
                                             "' ", how, ": ", Tail(log, 300),
                                             " (all of it in ", log, ")"));
    }
    unlink(log.c_str());
    return absl::OkStatus();
  }

  const Sweep& sweep_;
  const RunOptions& options_;
  std::unique_ptr<client::Connection> conn_;
  ResultsDir* results_;
  InFlight in_flight_;
};

}  // namespace

std::string SpecFileText(const Sweep& sweep, const std::string& agent_cmd) {
  std::string text = SpecText(sweep.spec);
  if (!agent_cmd.empty()) {
    absl::StrAppend(&text, "# --agent-cmd ", agent_cmd, "\n");
  }
  return text;
}

absl::StatusOr<RunSummary> RunSweep(const Sweep& sweep,
                                    const RunOptions& options) {
  if (options.record && !options.server.empty()) {
    return absl::InvalidArgumentError(
        "--record records the trials of the embedded server; a server given "
        "with --server records them as its own --record-dir says");
  }
  auto results =
      ResultsDir::Open(options.out_dir, sweep,
                       SpecFileText(sweep, options.agent_cmd), options.mode);
  if (!results.ok()) return results.status();

  std::vector<const Trial*> pending;
  RunSummary summary;
  for (const Trial& trial : sweep.trials) {
    if (!options.shard.Has(trial.number)) continue;
    ++summary.total;
    if ((*results)->Done(trial.number)) {
      ++summary.done_before;
    } else {
      pending.push_back(&trial);
    }
  }

  std::unique_ptr<service::Server> embedded;
  client::ConnectOptions connect;
  if (options.server.empty()) {
    service::ServerConfig config;
    config.listen = "127.0.0.1:0";
    if (options.record) {
      config.record.dir = absl::StrCat(options.out_dir, "/recordings");
    }
    config.registry.session_ttl = absl::Seconds(5);
    config.registry.limits.max_sessions = std::max<uint32_t>(
        config.registry.limits.max_sessions, 2 * sweep.spec.concurrency() + 8);
    auto server = service::Server::Start(config);
    if (!server.ok()) return server.status();
    embedded = std::move(*server);
    connect.server = embedded->address();
  } else {
    connect = options.remote;
    connect.server = options.server;
  }
  summary.server = connect.server;
  auto conn = client::Connection::Open(connect);
  if (!conn.ok()) return conn.status();

  const absl::Time start = absl::Now();
  Progress progress(options, summary.total, summary.done_before);
  Runner runner(sweep, options, std::move(*conn), results->get());
  std::atomic<size_t> next{0};
  absl::Mutex mu;
  std::atomic<bool> workers_done{false};

  // Closes the sessions in flight once an interruption is asked for.
  std::thread stopper([&] {
    while (!workers_done.load()) {
      if (runner.Stopping()) {
        for (const auto& session : runner.in_flight().List()) {
          (void)CloseSession(runner.conn(), session);
        }
      }
      absl::SleepFor(absl::Milliseconds(50));
    }
  });

  const size_t workers = std::min<size_t>(sweep.spec.concurrency(),
                                          std::max<size_t>(1, pending.size()));
  std::vector<std::thread> threads;
  for (size_t w = 0; w < workers; ++w) {
    threads.emplace_back([&] {
      for (;;) {
        if (runner.Stopping()) return;
        const size_t i = next.fetch_add(1);
        if (i >= pending.size()) return;
        absl::Status status = runner.RunTrial(*pending[i]);
        if (absl::IsCancelled(status) && runner.Stopping()) return;
        absl::MutexLock lock(&mu);
        if (status.ok()) {
          ++summary.done;
        } else {
          summary.failures.push_back(
              {pending[i]->number, std::string(status.message())});
        }
        progress.TrialEnded(status.ok());
      }
    });
  }
  for (auto& t : threads) t.join();
  workers_done = true;
  stopper.join();
  progress.Finish();
  summary.interrupted = runner.Stopping();
  summary.wall = absl::Now() - start;
  std::sort(
      summary.failures.begin(), summary.failures.end(),
      [](const Failure& a, const Failure& b) { return a.trial < b.trial; });
  if (embedded) embedded->Shutdown(absl::Seconds(1));
  // The external agents' logs of failed trials stay; an empty folder goes.
  rmdir(absl::StrCat(options.out_dir, "/logs").c_str());
  return summary;
}

}  // namespace umwelt::sweep
