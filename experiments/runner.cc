#include "experiments/runner.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "agents/harness/run.h"
#include "client/connection.h"
#include "experiments/agent_command.h"
#include "experiments/progress.h"
#include "experiments/tick_meter.h"
#include "experiments/trial_policy.h"
#include "server/service/server.h"
#include "wire/convert.h"

namespace umwelt::experiments {
namespace {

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
    auto created = conn_->CreateSession(TrialSession(sweep_.spec, trial));
    if (!created.ok()) return created.status();
    const std::string session = created->session().session_id();
    in_flight_.Add(session);
    // Interrupted between the check in the worker and the Add: close now.
    if (Stopping()) (void)conn_->CloseSession(session);

    const auto& arm = sweep_.spec.arms(trial.arm);
    Meter meter(arm.valences(), sweep_.spec.window());
    Watched watched;
    std::atomic<bool> session_over{false};
    std::thread watcher([&] {
      watched = WatchSession(*conn_, session, deadline, &meter);
      // The agent must not outlive a watcher that gave up (time out).
      if (!watched.status.ok()) (void)conn_->CloseSession(session);
      session_over = true;
    });
    std::optional<uint64_t> memory;
    absl::Status agent_status =
        RunAgent(arm, trial, session, deadline, session_over, &memory);
    if (!agent_status.ok()) (void)conn_->CloseSession(session);
    watcher.join();
    in_flight_.Remove(session);

    if (Stopping()) return absl::CancelledError("interrupted");
    if (!agent_status.ok()) return agent_status;
    if (absl::Status s = CheckWatched(watched); !s.ok()) return s;
    TrialResult result = std::move(meter.result());
    result.memory = memory;
    result.wall_s = absl::ToDoubleSeconds(absl::Now() - start);
    if (absl::Status s = results_->Append(trial, result); !s.ok()) return s;
    if (options_.record) KeepRecording(session, trial);
    return absl::OkStatus();
  }

 private:
  // The trial's agent, built in or a command, played to the end of its
  // session; `memory` is what a built-in agent learned.
  absl::Status RunAgent(const sweep::v1::SweepArm& arm, const Trial& trial,
                        const std::string& session, absl::Time deadline,
                        const std::atomic<bool>& session_over,
                        std::optional<uint64_t>* memory) {
    const std::string& command =
        options_.agent_cmd.empty() ? arm.command() : options_.agent_cmd;
    if (command.empty()) {
      auto report = RunBuiltIn(arm, trial, session);
      if (!report.ok()) return report.status();
      *memory = report->policy.memory;
      return absl::OkStatus();
    }
    auto expanded = ExpandCommand(command, trial, sweep_.spec,
                                  conn_->options().server, session);
    if (!expanded.ok()) return expanded.status();
    const std::string logs = absl::StrCat(results_->dir(), "/logs");
    mkdir(logs.c_str(), 0755);
    return RunAgentCommand(
        {.command = *expanded,
         .log = absl::StrCat(logs, "/trial-", trial.number, ".log"),
         .deadline = deadline,
         .stopping = [this] { return Stopping(); },
         .session_over = &session_over});
  }

  absl::StatusOr<harness::Report> RunBuiltIn(const sweep::v1::SweepArm& arm,
                                             const Trial& trial,
                                             const std::string& session) {
    auto policy = MakeTrialPolicy(arm, trial);
    if (!policy.ok()) return policy.status();
    harness::RunOptions run;
    run.link.connect = conn_->options();
    run.link.interrupted = options_.interrupted;
    run.session_id = session;
    run.play.window = sweep_.spec.window();
    run.play.interrupted = options_.interrupted;
    run.play.name = absl::StrCat(arm.label(), " trial ", trial.number);
    return harness::Run(**policy, run);
  }

  // Whether the watcher saw the whole trial.
  absl::Status CheckWatched(const Watched& watched) const {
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
    return absl::OkStatus();
  }

  // Names the recording by trial rather than by session (the recorder may
  // still be writing its last records: the open file is renamed, not
  // copied).
  void KeepRecording(const std::string& session, const Trial& trial) const {
    const std::string dir = absl::StrCat(results_->dir(), "/recordings/");
    std::rename(absl::StrCat(dir, session, ".umwrec").c_str(),
                absl::StrCat(dir, "trial-", trial.number, ".umwrec").c_str());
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

namespace {

// The server the trials run on: an embedded one on 127.0.0.1 (returned in
// `embedded`), or the one options.server names.
absl::StatusOr<client::ConnectOptions> TrialServer(
    const Sweep& sweep, const RunOptions& options,
    std::unique_ptr<service::Server>* embedded) {
  if (!options.server.empty()) {
    client::ConnectOptions connect = options.remote;
    connect.server = options.server;
    return connect;
  }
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
  *embedded = *std::move(server);
  client::ConnectOptions connect;
  connect.server = (*embedded)->address();
  return connect;
}

// Runs `pending` on `concurrency` worker threads, closing the sessions in
// flight once the sweep is interrupted.
void RunTrials(Runner& runner, const std::vector<const Trial*>& pending,
               size_t concurrency, Progress& progress, RunSummary& summary) {
  std::atomic<size_t> next{0};
  absl::Mutex mu;
  std::atomic<bool> workers_done{false};
  std::thread stopper([&] {
    while (!workers_done.load()) {
      if (runner.Stopping()) {
        for (const auto& session : runner.in_flight().List()) {
          (void)runner.conn().CloseSession(session);
        }
      }
      absl::SleepFor(absl::Milliseconds(50));
    }
  });
  const size_t workers =
      std::min<size_t>(concurrency, std::max<size_t>(1, pending.size()));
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
}

}  // namespace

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
  auto connect = TrialServer(sweep, options, &embedded);
  if (!connect.ok()) return connect.status();
  summary.server = connect->server;
  auto conn = client::Connection::Open(*connect);
  if (!conn.ok()) return conn.status();

  const absl::Time start = absl::Now();
  Progress progress(options.progress, options.progress_is_terminal,
                    summary.total, summary.done_before);
  Runner runner(sweep, options, *std::move(conn), results->get());
  RunTrials(runner, pending, sweep.spec.concurrency(), progress, summary);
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

}  // namespace umwelt::experiments
