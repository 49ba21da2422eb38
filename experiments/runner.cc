#include "experiments/runner.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "agents/harness/run.h"
#include "client/connection.h"
#include "experiments/agent_command.h"
#include "experiments/agent_kinds.h"
#include "experiments/batch_driver.h"
#include "experiments/in_process_trial.h"
#include "experiments/progress.h"
#include "experiments/tick_meter.h"
#include "server/service/server.h"
#include "spdlog/spdlog.h"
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

// Where every trial ends, whatever ran it: its rows, its recording, the
// progress and the summary. Thread-safe.
class TrialSink {
 public:
  TrialSink(const SweepOptions& options, ResultsDir* results,
            Progress* progress, RunSummary* summary)
      : options_(options),
        results_(results),
        progress_(progress),
        summary_(summary) {}

  bool Stopping() const {
    return options_.interrupted != nullptr && options_.interrupted->load();
  }

  // `session` is the trial's session (empty in process).
  void Done(const Trial& trial, const std::string& session,
            absl::StatusOr<TrialResult> result) {
    // An interrupted trial is neither done nor failed: resume runs it.
    if (!result.ok() && absl::IsCancelled(result.status()) && Stopping()) {
      return;
    }
    absl::Status status = result.status();
    if (result.ok()) status = results_->Append(trial, *result);
    if (status.ok() && options_.record && !session.empty()) {
      KeepRecording(session, trial);
    }
    absl::MutexLock lock(&mu_);
    if (status.ok()) {
      ++summary_->done;
    } else {
      summary_->failures.push_back(
          {trial.number, std::string(status.message())});
    }
    progress_->TrialEnded(status.ok());
  }

 private:
  // Names the recording by trial rather than by session. The recorder may
  // still be writing its last records (the open file is renamed, not
  // copied), or not have created the file yet (its writer thread does, and
  // a short trial can outrun it): a missing file is waited for, 10 s at
  // most. A recording that cannot be renamed is said, and keeps its name.
  void KeepRecording(const std::string& session, const Trial& trial) const {
    const std::string dir = absl::StrCat(results_->dir(), "/recordings/");
    const std::string from = absl::StrCat(dir, session, ".umwrec");
    const std::string to = absl::StrCat(dir, "trial-", trial.number, ".umwrec");
    const absl::Time give_up = absl::Now() + absl::Seconds(10);
    int failed = 0;
    while ((failed = std::rename(from.c_str(), to.c_str()) != 0 ? errno : 0) ==
               ENOENT &&
           absl::Now() < give_up) {
      absl::SleepFor(absl::Milliseconds(2));
    }
    if (failed != 0) {
      spdlog::warn("trial {}'s recording {} could not be renamed to {}: {}",
                   trial.number, from, to, std::strerror(failed));
    }
  }

  const SweepOptions& options_;
  ResultsDir* const results_;
  Progress* const progress_;
  absl::Mutex mu_;
  RunSummary* const summary_ ABSL_GUARDED_BY(mu_);
};

// The trials of a sweep, handed out once each to whichever thread asks.
class TrialQueue {
 public:
  explicit TrialQueue(std::vector<const Trial*> trials)
      : trials_(std::move(trials)) {}
  const Trial* Next() {
    const size_t i = next_.fetch_add(1);
    return i < trials_.size() ? trials_[i] : nullptr;
  }
  size_t size() const { return trials_.size(); }

 private:
  const std::vector<const Trial*> trials_;
  std::atomic<size_t> next_{0};
};

// A trial with a thread of its own: an agent command, or a built-in agent
// making one round trip per tick; measured by a watcher on its tick stream.
class PerTrialRunner {
 public:
  PerTrialRunner(const Sweep& sweep, const SweepOptions& options,
                 const client::Connection& conn, const std::string& logs)
      : sweep_(sweep), options_(options), conn_(conn), logs_(logs) {}

  InFlight& in_flight() { return in_flight_; }
  const client::Connection& conn() const { return conn_; }

  // Runs one trial; its result, or why it failed. `session` is set once
  // the trial has one.
  absl::StatusOr<TrialResult> RunTrial(const Trial& trial,
                                       std::string* session) {
    const absl::Time start = absl::Now();
    const absl::Time deadline =
        start + absl::Seconds(sweep_.spec.trial_timeout_s());
    auto created = conn_.CreateSession(TrialSession(sweep_.spec, trial));
    if (!created.ok()) return created.status();
    *session = created->session().session_id();
    in_flight_.Add(*session);
    // Interrupted between the check in the worker and the Add: close now.
    if (Stopping()) (void)conn_.CloseSession(*session);

    const auto& arm = sweep_.spec.arms(trial.arm);
    Meter meter(arm.valences(), sweep_.spec.window(), arm.record_enactions());
    Watched watched;
    std::atomic<bool> session_over{false};
    std::thread watcher([&] {
      watched = WatchSession(conn_, *session, deadline, &meter);
      // The agent must not outlive a watcher that gave up (time out).
      if (!watched.status.ok()) (void)conn_.CloseSession(*session);
      session_over = true;
    });
    std::optional<uint64_t> memory;
    absl::Status agent_status =
        RunAgent(arm, trial, *session, deadline, session_over, &memory);
    if (!agent_status.ok()) (void)conn_.CloseSession(*session);
    watcher.join();
    in_flight_.Remove(*session);

    if (Stopping()) return absl::CancelledError("interrupted");
    if (!agent_status.ok()) return agent_status;
    if (absl::Status s = CheckWatched(watched); !s.ok()) return s;
    auto info = conn_.GetSession(*session);
    if (!info.ok()) return info.status();
    TrialResult result = std::move(meter.result());
    result.memory = memory;
    result.food_placed = info->food_placed();
    result.wall_s = absl::ToDoubleSeconds(absl::Now() - start);
    return result;
  }

  bool Stopping() const {
    return options_.interrupted != nullptr && options_.interrupted->load();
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
                                  conn_.options().server, session);
    if (!expanded.ok()) return expanded.status();
    mkdir(logs_.c_str(), 0755);
    return RunAgentCommand(
        {.command = *expanded,
         .log = absl::StrCat(logs_, "/trial-", trial.number, ".log"),
         .deadline = deadline,
         .stopping = [this] { return Stopping(); },
         .session_over = &session_over});
  }

  absl::StatusOr<harness::Report> RunBuiltIn(const sweep::v1::SweepArm& arm,
                                             const Trial& trial,
                                             const std::string& session) {
    auto policy = MakeTrialPolicy(arm, trial);
    if (!policy.ok()) return policy.status();
    harness::AgentRunOptions run;
    run.link.connect = conn_.options();
    run.link.interrupted = options_.interrupted;
    run.session_id = session;
    run.play.window = sweep_.spec.window();
    run.play.interrupted = options_.interrupted;
    run.play.name = absl::StrCat(arm.label(), " trial ", trial.number);
    // Recorded trials say what their agents meant (umwelt trace).
    run.play.annotate = options_.record;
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

  const Sweep& sweep_;
  const SweepOptions& options_;
  const client::Connection& conn_;
  const std::string logs_;
  InFlight in_flight_;
};

// Runs the queue's trials on `concurrency` threads, each with a thread of
// its own, closing the sessions in flight once the sweep is interrupted.
void RunPerTrial(PerTrialRunner& runner, TrialQueue& queue, size_t concurrency,
                 TrialSink& sink) {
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
  std::vector<std::thread> threads;
  for (size_t w = 0; w < std::min(concurrency, queue.size()); ++w) {
    threads.emplace_back([&] {
      while (!runner.Stopping()) {
        const Trial* trial = queue.Next();
        if (trial == nullptr) return;
        std::string session;
        auto result = runner.RunTrial(*trial, &session);
        sink.Done(*trial, session, std::move(result));
      }
    });
  }
  for (auto& t : threads) t.join();
  workers_done = true;
  stopper.join();
}

// Runs the queue's trials on `streams` batched streams sharing
// `concurrency` lanes.
void RunBatched(const Sweep& sweep, const client::ConnectOptions& connect,
                const SweepOptions& options, TrialQueue& queue,
                size_t concurrency, size_t streams, TrialSink& sink) {
  streams = std::max<size_t>(1, std::min({streams, queue.size(), concurrency}));
  size_t depth = options.depth;
  if (depth == 0) depth = options.server.empty() ? 1 : 2;
  std::vector<std::thread> threads;
  for (size_t s = 0; s < streams; ++s) {
    // The lanes shared out: `concurrency` in flight in all.
    const size_t lanes = concurrency / streams + (s < concurrency % streams);
    threads.emplace_back([&, lanes] {
      BatchDriver driver(sweep, connect,
                         {.lanes = lanes,
                          .depth = depth,
                          .annotate = options.record,
                          .interrupted = options.interrupted},
                         [&](const Trial& trial, const std::string& session,
                             absl::StatusOr<TrialResult> result) {
                           sink.Done(trial, session, std::move(result));
                         });
      driver.Run([&] { return queue.Next(); });
    });
  }
  for (auto& t : threads) t.join();
}

// Runs the queue's trials in this process on `workers` threads.
void RunInProcess(const Sweep& sweep, TrialQueue& queue, size_t workers,
                  TrialSink& sink) {
  std::vector<std::thread> threads;
  for (size_t w = 0; w < std::max<size_t>(1, std::min(workers, queue.size()));
       ++w) {
    threads.emplace_back([&] {
      while (!sink.Stopping()) {
        const Trial* trial = queue.Next();
        if (trial == nullptr) return;
        const absl::Time start = absl::Now();
        auto result = RunTrialInProcess(sweep, *trial);
        if (result.ok()) {
          result->wall_s = absl::ToDoubleSeconds(absl::Now() - start);
        }
        sink.Done(*trial, "", std::move(result));
      }
    });
  }
  for (auto& t : threads) t.join();
}

// The server the trials run on: an embedded one on 127.0.0.1 (returned in
// `embedded`), or the one options.server names.
absl::StatusOr<client::ConnectOptions> TrialServer(
    const SweepOptions& options, size_t in_flight, bool watched,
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
  // A trial's watcher may start well after its agent (a busy machine), and
  // then needs the ticks from 0; batched trials have no watcher, and with
  // no history their many sessions keep and hash nothing for one.
  if (!watched) config.registry.session.tick_history = 0;
  config.registry.limits.max_sessions = std::max<uint32_t>(
      config.registry.limits.max_sessions, 2 * in_flight + 8);
  auto server = service::Server::Start(config);
  if (!server.ok()) return server.status();
  *embedded = *std::move(server);
  client::ConnectOptions connect;
  connect.server = (*embedded)->address();
  return connect;
}

absl::Status CheckOptions(const SweepOptions& options) {
  if (options.over_tcp && !options.server.empty()) {
    return absl::InvalidArgumentError(
        "--over-tcp chooses how the batched streams reach the embedded "
        "server; a server given with --server is always reached over the "
        "network");
  }
  if (options.record && !options.server.empty()) {
    return absl::InvalidArgumentError(
        "--record records the trials of the embedded server; a server given "
        "with --server records them as its own --record-dir says");
  }
  if (options.transport == TrialTransport::kInProcess &&
      (options.record || !options.server.empty())) {
    return absl::InvalidArgumentError(
        "--transport in-process runs the built-in agents without a server: "
        "it cannot record them or run them on --server");
  }
  return absl::OkStatus();
}

// The trials of the shard not done yet, by who plays them.
struct PendingTrials {
  std::vector<const Trial*> built_in;  // the built-in agents
  std::vector<const Trial*> commands;  // agent commands
};

// The trials to run now: those of the shard that `results` does not hold
// yet. Counts the shard's trials, and those done before, in `summary`.
PendingTrials FindPending(const Sweep& sweep, const SweepOptions& options,
                          const ResultsDir& results, RunSummary* summary) {
  PendingTrials pending;
  for (const Trial& trial : sweep.trials) {
    if (!options.shard.Has(trial.number)) continue;
    ++summary->total;
    if (results.Done(trial.number)) {
      ++summary->done_before;
    } else if (options.agent_cmd.empty() &&
               BuiltIn(sweep.spec.arms(trial.arm))) {
      pending.built_in.push_back(&trial);
    } else {
      pending.commands.push_back(&trial);
    }
  }
  return pending;
}

// How many trials run at once, and on how many streams.
struct Parallelism {
  size_t built_in = 0;  // built-in agents' trials in flight
  size_t commands = 0;  // commands' trials in flight
  size_t streams = 0;   // batched streams, or in-process threads
};

Parallelism PlanParallelism(const Sweep& sweep, const SweepOptions& options,
                            const PendingTrials& pending) {
  Parallelism p;
  // The per-trial transport spends a thread per trial, as commands do.
  p.built_in = std::min<size_t>(
      pending.built_in.size(),
      TrialsInFlight(sweep.spec,
                     options.transport != TrialTransport::kPerTrial));
  p.commands = std::min<size_t>(pending.commands.size(),
                                TrialsInFlight(sweep.spec, /*built_in=*/false));
  const size_t cores = std::max(1u, std::thread::hardware_concurrency());
  p.streams = options.streams > 0 ? options.streams : cores;
  return p;
}

// ThreadSanitizer cannot see how gRPC's in-process transport (Debian's
// gRPC is not built with it) hands a message's bytes from the client's
// thread to the server's, and reports the hand-off as a race; a TSan build
// keeps the batched streams on the port.
#if defined(__SANITIZE_THREAD__)
constexpr bool kThreadSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr bool kThreadSanitizer = true;
#else
constexpr bool kThreadSanitizer = false;
#endif
#else
constexpr bool kThreadSanitizer = false;
#endif

// The server the trials run on and a connection to it; none when every
// trial runs in process.
struct TrialConnection {
  std::unique_ptr<service::Server> embedded;  // or null: options.server
  std::unique_ptr<client::Connection> conn;
  client::ConnectOptions connect;
  // The batched streams': `connect`, or on the embedded server (unless
  // options.over_tcp) its in-process channel, which skips the sockets.
  client::ConnectOptions batched;
};

absl::StatusOr<TrialConnection> ConnectTrialServer(
    const SweepOptions& options, const PendingTrials& pending,
    const Parallelism& parallelism) {
  TrialConnection c;
  if (pending.commands.empty() &&
      options.transport == TrialTransport::kInProcess) {
    return c;
  }
  const bool watched = !pending.commands.empty() ||
                       options.transport == TrialTransport::kPerTrial;
  auto server =
      TrialServer(options, parallelism.built_in + parallelism.commands, watched,
                  &c.embedded);
  if (!server.ok()) return server.status();
  c.connect = *server;
  c.batched = c.connect;
  if (c.embedded && !options.over_tcp && !kThreadSanitizer) {
    c.batched.channel = [s = c.embedded.get()] {
      return s->InProcessChannel();
    };
  }
  auto opened = client::Connection::Open(c.connect);
  if (!opened.ok()) return opened.status();
  c.conn = *std::move(opened);
  return c;
}

// Runs the pending trials until all have ended or the sweep is
// interrupted: the commands' on a thread of their own, the built-in
// agents' on options.transport. `per_trial` is null without a server.
void RunPending(const Sweep& sweep, const SweepOptions& options,
                const client::ConnectOptions& batched,
                PerTrialRunner* per_trial, PendingTrials pending,
                const Parallelism& parallelism, TrialSink& sink) {
  TrialQueue built_in_queue(std::move(pending.built_in)),
      command_queue(std::move(pending.commands));
  std::thread command_thread([&] {
    if (command_queue.size() > 0) {
      RunPerTrial(*per_trial, command_queue, parallelism.commands, sink);
    }
  });
  switch (options.transport) {
    case TrialTransport::kBatched:
      RunBatched(sweep, batched, options, built_in_queue, parallelism.built_in,
                 parallelism.streams, sink);
      break;
    case TrialTransport::kPerTrial:
      RunPerTrial(*per_trial, built_in_queue, parallelism.built_in, sink);
      break;
    case TrialTransport::kInProcess:
      RunInProcess(sweep, built_in_queue, parallelism.streams, sink);
      break;
  }
  command_thread.join();
}

}  // namespace

absl::StatusOr<TrialTransport> ParseTransport(absl::string_view name) {
  if (name == "batched") return TrialTransport::kBatched;
  if (name == "per-trial") return TrialTransport::kPerTrial;
  if (name == "in-process") return TrialTransport::kInProcess;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown transport '", name,
                   "' (expected batched, per-trial or in-process)"));
}

std::string SpecFileText(const Sweep& sweep, const std::string& agent_cmd) {
  std::string text = SpecText(sweep.spec);
  if (!agent_cmd.empty()) {
    absl::StrAppend(&text, "# --agent-cmd ", agent_cmd, "\n");
  }
  return text;
}

absl::StatusOr<RunSummary> RunSweep(const Sweep& sweep,
                                    const SweepOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  auto results =
      ResultsDir::Open(options.out_dir, sweep,
                       SpecFileText(sweep, options.agent_cmd), options.mode);
  if (!results.ok()) return results.status();

  RunSummary summary;
  PendingTrials pending = FindPending(sweep, options, **results, &summary);
  const Parallelism parallelism = PlanParallelism(sweep, options, pending);
  auto server = ConnectTrialServer(options, pending, parallelism);
  if (!server.ok()) return server.status();
  summary.server =
      options.transport == TrialTransport::kInProcess && !server->conn
          ? "in process"
          : server->connect.server;

  const absl::Time start = absl::Now();
  Progress own_progress(
      options.shared_progress != nullptr ? nullptr : options.progress,
      options.progress_is_terminal, summary.total, summary.done_before);
  Progress& progress = options.shared_progress != nullptr
                           ? *options.shared_progress
                           : own_progress;
  TrialSink sink(options, results->get(), &progress, &summary);
  const std::string logs = absl::StrCat(options.out_dir, "/logs");
  std::optional<PerTrialRunner> per_trial;
  if (server->conn) per_trial.emplace(sweep, options, *server->conn, logs);
  RunPending(sweep, options, server->batched,
             per_trial.has_value() ? &*per_trial : nullptr, std::move(pending),
             parallelism, sink);

  if (options.shared_progress == nullptr) progress.Finish();
  summary.interrupted = sink.Stopping();
  summary.wall = absl::Now() - start;
  std::sort(
      summary.failures.begin(), summary.failures.end(),
      [](const Failure& a, const Failure& b) { return a.trial < b.trial; });
  if (server->embedded) server->embedded->Shutdown(absl::Seconds(1));
  // The external agents' logs of failed trials stay; an empty folder goes.
  rmdir(logs.c_str());
  return summary;
}

}  // namespace umwelt::experiments
