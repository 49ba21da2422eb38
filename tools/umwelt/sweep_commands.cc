#include "tools/umwelt/sweep_commands.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "client/exit_codes.h"
#include "experiments/factorial.h"
#include "experiments/report.h"
#include "experiments/runner.h"
#include "experiments/sensitivity.h"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "wire/signals.h"

namespace umwelt::experiments {
namespace {

using client::kExitError;
using client::kExitOk;
using client::kExitUsage;

std::atomic<bool> interrupted{false};

void OnSignal(int sig) {
  interrupted.store(true);
  // A second Ctrl-C ends the process at once.
  signal(sig, SIG_DFL);
}

// Runs the sweep and prints the outcome; the exit code.
int RunAndReport(const Sweep& sweep, SweepOptions options,
                 absl::Duration* wall) {
  options.interrupted = &interrupted;
  wire::HandleStopSignals(OnSignal);
  auto summary = RunSweep(sweep, options);
  if (!summary.ok()) {
    std::cerr << "umwelt sweep: " << summary.status().message() << "\n";
    return absl::IsFailedPrecondition(summary.status()) ||
                   absl::IsInvalidArgument(summary.status())
               ? kExitUsage
               : kExitError;
  }
  if (wall != nullptr) *wall = summary->wall;
  std::cerr << absl::StrFormat(
      "sweep: %d trials run in %.1f s on %s%s; %d of %d done in %s\n",
      summary->done, absl::ToDoubleSeconds(summary->wall),
      options.server.empty() ? "an embedded server at " : "", summary->server,
      summary->done + summary->done_before, summary->total, options.out_dir);
  for (const Failure& f : summary->failures) {
    std::cerr << "sweep: trial " << f.trial << " failed: " << f.why << "\n";
  }
  if (summary->interrupted) {
    std::cerr << "sweep: interrupted; run the same command with --resume to "
                 "finish\n";
    return kExitError;
  }
  if (!summary->failures.empty()) {
    std::cerr << "sweep: " << summary->failures.size()
              << " trials failed; run the same command with --resume to "
                 "retry them\n";
    return kExitError;
  }
  return kExitOk;
}

}  // namespace

ExperimentCommands::ExperimentCommands(CLI::App& app) {
  AddSweep(app);
  AddMerge(app);
  AddReproduce(app);
}

void ExperimentCommands::AddTransport(CLI::App& command) {
  command
      .add_option(
          "--transport", transport_,
          "how the built-in agents reach their trials: batched (a "
          "few batched streams, one request per round for every "
          "trial in flight), per-trial (a thread, a stream and a "
          "watcher per trial: slow, for comparison), in-process (no "
          "server at all: the world and the agents called directly; the "
          "default of reproduce --factorial)")
      ->capture_default_str()
      ->check(CLI::IsMember({"batched", "per-trial", "in-process"}));
  command
      .add_option("--streams", streams_,
                  "batched streams (or in-process threads); default: one "
                  "per core")
      ->check(CLI::Range(1u, 64u));
  command
      .add_option("--depth", depth_,
                  "requests in flight on each batched stream: with 2, the "
                  "agents of some trials decide while the server answers "
                  "others, which hides a network's round trip; default: 1 "
                  "on the embedded server, 2 on a given one")
      ->check(CLI::Range(1u, 64u));
  command.add_flag(
      "--over-tcp", over_tcp_,
      "batched streams reach the embedded server over TCP on 127.0.0.1 "
      "instead of gRPC's in-process channel (slower; the same rows)");
}

void ExperimentCommands::AddSweep(CLI::App& app) {
  sweep_ = app.add_subcommand(
      "sweep",
      "run a grid of agent settings x repetitions (a SweepSpec in text "
      "format or JSON, see proto/umwelt/sweep/v1/sweep.proto) and write "
      "trials.csv and windows.csv");
  sweep_->add_option("spec", spec_path_, "the sweep spec file")
      ->required()
      ->check(CLI::ExistingFile);
  sweep_->add_option("--out", out_, "the output directory (default sweep-out)")
      ->default_str("sweep-out");
  sweep_->add_flag("--resume", resume_,
                   "continue a sweep in --out: skip the trials already done");
  sweep_
      ->add_option("--shard", shard_,
                   "run shard I of N (trials whose number is I mod N), "
                   "e.g. $JOB_COMPLETION_INDEX/8")
      ->capture_default_str();
  sweep_->add_option(
      "--agent-cmd", agent_cmd_,
      "run every trial's agent with this program instead of the built-in "
      "agents, e.g. 'python3 agents/python/umwelt_agent.py --server {server} "
      "--session {session} --seed {agent_seed} --alpha {alpha}'");
  sweep_->add_flag("--record", record_,
                   "record every trial into OUT/recordings/trial-K.umwrec, "
                   "the built-in agents' experiments annotated (umwelt "
                   "replay, verify, fork and trace read them)");
  sweep_->add_flag("--quiet", quiet_, "no progress output");
  sweep_
      ->add_option("--log-level", log_level_, "the embedded server's log level")
      ->capture_default_str()
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}));
  sweep_->footer(
      "Trials run on an embedded server on 127.0.0.1 unless --server is "
      "given. Exit status: 0 every trial done, 1 trials failed or "
      "interrupted (resume with --resume), 2 a bad spec or directory.");
  AddTransport(*sweep_);
}

void ExperimentCommands::AddMerge(CLI::App& app) {
  merge_ = app.add_subcommand(
      "merge",
      "join the output directories of a sharded sweep into one, as an "
      "unsharded run would have written it (rows sorted by trial)");
  merge_->add_option("dirs", merge_dirs_, "the shards' output directories")
      ->required()
      ->check(CLI::ExistingDirectory);
  merge_->add_option("--out", out_, "where to write the merged sweep")
      ->required();
}

void ExperimentCommands::AddReproduce(CLI::App& app) {
  reproduce_ = app.add_subcommand(
      "reproduce",
      "run the paper's experiments and write DIR/REPORT.md with figures and "
      "the table of the paper's claims");
  reproduce_
      ->add_option("--out", out_, "the output directory (default reproduce)")
      ->default_str("reproduce");
  reproduce_
      ->add_option("--reps", reps_,
                   "runs per setting (the paper's: 15); fewer make a quicker, "
                   "rougher run")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1000u));
  reproduce_
      ->add_option("--concurrency", concurrency_,
                   "trials at once (default: 512, sharing the batched "
                   "streams)")
      ->check(CLI::Range(1u, 4096u));
  reproduce_
      ->add_option("--base-seed", base_seed_,
                   "the first seed set's base seed (set K uses base seed + "
                   "K - 1)")
      ->capture_default_str();
  reproduce_
      ->add_option("--seed-sets", seed_sets_,
                   "independent seed sets each claim is tested on")
      ->capture_default_str()
      ->check(CLI::Range(1u, 20u));
  reproduce_->add_flag(
      "--sensitivity", sensitivity_,
      "run every setting of the modelling choices the paper leaves open "
      "(docs/paper.md) into DIR/sensitivity/ and write DIR/SENSITIVITY.md");
  reproduce_->add_flag(
      "--factorial", factorial_,
      "run the paper's experiments under every combination of the open "
      "choices, choose the best reading on the seed sets and confirm it on "
      "as many fresh ones; write DIR/FACTORIAL.md (docs/factorial.md)");
  reproduce_
      ->add_option("--shard", shard_,
                   "with --factorial: run shard I of N of its sweeps (trials "
                   "whose number is I mod N); umwelt merge of the shards "
                   "finishes the run")
      ->capture_default_str();
  reproduce_->add_flag("--resume", resume_,
                       "continue an interrupted reproduction in --out "
                       "(without it, what --out holds is replaced)");
  reproduce_->add_flag("--quiet", quiet_, "no progress output");
  AddTransport(*reproduce_);
}

std::optional<int> ExperimentCommands::Run(
    const client::ConnectOptions& connect, bool server_given) {
  if (sweep_->parsed()) return Sweep(connect, server_given);
  if (merge_->parsed()) {
    return !merge_dirs_.empty() && IsFactorialDir(merge_dirs_.front())
               ? MergeFactorial(connect, server_given)
               : Merge();
  }
  if (reproduce_->parsed()) {
    return factorial_ ? Factorial(connect, server_given)
                      : Reproduce(connect, server_given);
  }
  return std::nullopt;
}

void ExperimentCommands::SetLogLevel(const std::string& level) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("umwelt"));
  spdlog::set_level(spdlog::level::from_str(level));
}

void ExperimentCommands::CatchStopSignals() {
  wire::HandleStopSignals(OnSignal);
}

SweepOptions ExperimentCommands::FlagsSweepOptions(
    const client::ConnectOptions& connect, bool server_given) const {
  SweepOptions options;
  options.server = server_given ? connect.server : "";
  options.remote = connect;
  options.progress = quiet_ ? nullptr : stderr;
  options.progress_is_terminal = isatty(STDERR_FILENO) == 1;
  options.transport = *ParseTransport(transport_);
  options.streams = streams_;
  options.depth = depth_;
  options.over_tcp = over_tcp_;
  options.interrupted = &interrupted;
  return options;
}

int ExperimentCommands::Sweep(const client::ConnectOptions& connect,
                              bool server_given) {
  SetLogLevel(log_level_);
  auto spec = LoadSweepSpec(spec_path_);
  if (!spec.ok()) {
    std::cerr << "umwelt sweep: " << spec.status().message() << "\n";
    return kExitUsage;
  }
  auto sweep = ResolveSweep(*spec, agent_cmd_);
  if (!sweep.ok()) {
    std::cerr << "umwelt sweep: " << spec_path_ << ": "
              << sweep.status().message() << "\n";
    return kExitUsage;
  }
  auto shard = ParseShard(shard_);
  if (!shard.ok()) {
    std::cerr << "umwelt sweep: " << shard.status().message() << "\n";
    return kExitUsage;
  }
  SweepOptions options = FlagsSweepOptions(connect, server_given);
  options.out_dir = out_.empty() ? "sweep-out" : out_;
  options.agent_cmd = agent_cmd_;
  options.shard = *shard;
  options.mode = resume_ ? ResultsDir::Mode::kResume : ResultsDir::Mode::kNew;
  options.record = record_;
  return RunAndReport(*sweep, options, nullptr);
}

int ExperimentCommands::Merge() {
  std::vector<uint64_t> missing;
  absl::Status status = experiments::Merge(merge_dirs_, out_, &missing);
  if (!status.ok()) {
    std::cerr << "umwelt merge: " << status.message() << "\n";
    return absl::IsInternal(status) ? kExitError : kExitUsage;
  }
  if (!missing.empty()) {
    std::vector<uint64_t> some(
        missing.begin(),
        missing.begin() + std::min<size_t>(10, missing.size()));
    std::cerr << "umwelt merge: wrote " << out_ << ", but " << missing.size()
              << " trials are in none of the directories (trials "
              << absl::StrJoin(some, ", ")
              << (missing.size() > some.size() ? ", …" : "")
              << "); run the missing shards, or resume them, and merge "
                 "again\n";
    return kExitError;
  }
  std::cerr << "umwelt merge: wrote " << out_ << " from " << merge_dirs_.size()
            << " directories\n";
  return kExitOk;
}

std::string ExperimentCommands::ReproduceCommandLine() const {
  return absl::StrCat("umwelt reproduce --reps ", reps_, " --base-seed ",
                      base_seed_, " --seed-sets ", seed_sets_,
                      sensitivity_ ? " --sensitivity" : "");
}

int ExperimentCommands::ReproduceSetting(const Setting& setting,
                                         const std::string& dir,
                                         const std::string& sensitivity_link,
                                         const client::ConnectOptions& connect,
                                         bool server_given,
                                         ReportOutcome* outcome) {
  std::vector<experiments::Sweep> sweeps;
  absl::Duration total;
  for (uint32_t k = 1; k <= seed_sets_; ++k) {
    sweep::v1::SweepSpec spec = PaperSpec(reps_, base_seed_ + k - 1, setting);
    if (concurrency_ > 0) spec.set_concurrency(concurrency_);
    auto sweep = ResolveSweep(spec);
    if (!sweep.ok()) {
      std::cerr << "umwelt reproduce: " << sweep.status().message() << "\n";
      return kExitUsage;
    }
    SweepOptions options = FlagsSweepOptions(connect, server_given);
    options.out_dir = SeedSetDir(dir, static_cast<int>(k));
    std::cerr << "reproduce: " << setting.name << ", seed set " << k << " of "
              << seed_sets_ << ": " << sweep->trials.size() << " trials of "
              << sweep->spec.ticks() << " ticks (" << reps_
              << " runs per setting) into " << options.out_dir << "\n";
    mkdir(dir.c_str(), 0755);
    // A reproduction replaces an earlier one in the same place, unless told
    // to finish it.
    options.mode =
        resume_ ? ResultsDir::Mode::kResume : ResultsDir::Mode::kOverwrite;
    absl::Duration wall;
    if (const int code = RunAndReport(*sweep, options, &wall);
        code != kExitOk) {
      return code;
    }
    total += wall;
    sweeps.push_back(*std::move(sweep));
  }
  ReportOptions report;
  report.dir = dir;
  report.wall_s = absl::ToDoubleSeconds(total);
  report.command_line = ReproduceCommandLine();
  report.setting = setting;
  report.sensitivity_link = sensitivity_link;
  auto written = WriteReport(sweeps, report);
  if (!written.ok()) {
    std::cerr << "umwelt reproduce: " << written.status().message() << "\n";
    return kExitError;
  }
  *outcome = *std::move(written);
  return kExitOk;
}

int ExperimentCommands::Reproduce(const client::ConnectOptions& connect,
                                  bool server_given) {
  SetLogLevel(log_level_);
  if (shard_ != "0/1") {
    std::cerr << "umwelt reproduce: --shard goes with --factorial (a plain "
                 "reproduction is small enough to run whole)\n";
    return kExitUsage;
  }
  const std::string dir = out_.empty() ? "reproduce" : out_;
  const absl::Time start = absl::Now();
  if (sensitivity_) {
    mkdir(dir.c_str(), 0755);
    mkdir((dir + "/sensitivity").c_str(), 0755);
    std::vector<SettingResult> results;
    for (const Setting& setting : SensitivitySettings()) {
      const std::string sub = absl::StrCat("sensitivity/", setting.name);
      ReportOutcome outcome;
      if (const int code = ReproduceSetting(
              setting, absl::StrCat(dir, "/", sub), "../../SENSITIVITY.md",
              connect, server_given, &outcome);
          code != kExitOk) {
        return code;
      }
      results.push_back({setting, sub, std::move(outcome.claims)});
    }
    auto path = WriteSensitivity(dir, results, ReproduceCommandLine(),
                                 absl::ToDoubleSeconds(absl::Now() - start));
    if (!path.ok()) {
      std::cerr << "umwelt reproduce: " << path.status().message() << "\n";
      return kExitError;
    }
    std::cout << "Which choice decides each claim:\n"
              << DecidingChoices(results) << "Table: " << *path << "\n";
    return kExitOk;
  }
  ReportOutcome outcome;
  if (const int code = ReproduceSetting(DefaultSetting(), dir, "", connect,
                                        server_given, &outcome);
      code != kExitOk) {
    return code;
  }
  int held = 0;
  for (const Verdict& v : outcome.claims) held += v.held() ? 1 : 0;
  std::cout << "The paper's claims (" << held << " of " << outcome.claims.size()
            << " held, each tested on " << seed_sets_ << " seed sets):\n";
  for (size_t i = 0; i < outcome.claims.size(); ++i) {
    const Verdict& v = outcome.claims[i];
    std::cout << absl::StrFormat("  %d. %-8s %s (in %d of %d)\n     %s\n",
                                 i + 1, v.held() ? "held" : "NOT HELD",
                                 v.first().claim, v.held_in(), v.per_set.size(),
                                 v.first().measured);
  }
  std::cout << "Report: " << outcome.report_path << "\n";
  return kExitOk;
}

}  // namespace umwelt::experiments
