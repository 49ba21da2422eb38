// The experiment commands of the `umwelt` tool:
//
//   umwelt sweep SPEC [--out DIR] [--resume] [--shard I/N] [--server ADDR]
//                     [--agent-cmd 'prog --server {server} …'] [--record]
//                     [--quiet]
//   umwelt merge --out DIR SHARD_DIR…
//   umwelt reproduce [--out DIR] [--reps N] [--concurrency N] [--server ADDR]
//
// Exit codes: 0 every trial done; 1 trials failed, or the run was
// interrupted (SIGINT/SIGTERM; the directory can be resumed), or `merge`
// found trials missing; 2 a usage error (command line, spec, directory).
#ifndef UMWELT_TOOLS_UMWELT_SWEEP_COMMANDS_H_
#define UMWELT_TOOLS_UMWELT_SWEEP_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "client/connection.h"
#include "experiments/report.h"
#include "experiments/runner.h"

namespace umwelt::experiments {

class ExperimentCommands {
 public:
  // Adds the subcommands to `app`.
  explicit ExperimentCommands(CLI::App& app);

  // After app.parse(): runs the subcommand that was chosen, if it is one of
  // these, and returns its exit code. `connect.server` counts only when
  // `server_given` (without it the trials run on an embedded server).
  std::optional<int> Run(const client::ConnectOptions& connect,
                         bool server_given);

  // SIGINT and SIGTERM stop the sweeps (FlagsSweepOptions' interrupted);
  // a second one ends the process.
  static void CatchStopSignals();
  // The embedded server logs to stderr at `level`, away from the results.
  static void SetLogLevel(const std::string& level);

 private:
  void AddSweep(CLI::App& app);
  void AddMerge(CLI::App& app);
  void AddReproduce(CLI::App& app);
  // --transport and --streams.
  void AddTransport(CLI::App& command);
  int Sweep(const client::ConnectOptions& connect, bool server_given);
  int Merge();
  int Reproduce(const client::ConnectOptions& connect, bool server_given);
  // `reproduce --factorial` (factorial_commands.cc).
  int Factorial(const client::ConnectOptions& connect, bool server_given);
  // `merge` of a factorial's shards, then its report.
  int MergeFactorial(const client::ConnectOptions& connect, bool server_given);
  // The sweep options the flags give, for `out_dir`.
  SweepOptions FlagsSweepOptions(const client::ConnectOptions& connect,
                                 bool server_given) const;
  // The paper's experiments under `setting` on every seed set, in
  // DIR/seed-set-K, and DIR/REPORT.md; an exit code, and the report's
  // outcome when it is kExitOk.
  int ReproduceSetting(const Setting& setting, const std::string& dir,
                       const std::string& sensitivity_link,
                       const client::ConnectOptions& connect, bool server_given,
                       ReportOutcome* outcome);
  std::string ReproduceCommandLine() const;

  CLI::App* sweep_ = nullptr;
  CLI::App* merge_ = nullptr;
  CLI::App* reproduce_ = nullptr;

  std::string spec_path_;
  std::string out_;
  bool resume_ = false;
  std::string shard_ = "0/1";
  std::string agent_cmd_;
  bool quiet_ = false;
  bool record_ = false;
  std::string log_level_ = "warn";
  std::vector<std::string> merge_dirs_;
  uint32_t reps_ = experiments::kPaperRepetitions;
  uint32_t concurrency_ = 0;
  uint64_t base_seed_ = 1;
  uint32_t seed_sets_ = 3;
  bool sensitivity_ = false;
  bool factorial_ = false;
  std::string transport_ = "batched";
  uint32_t streams_ = 0;
  uint32_t depth_ = 0;
  bool over_tcp_ = false;
};

}  // namespace umwelt::experiments

#endif  // UMWELT_TOOLS_UMWELT_SWEEP_COMMANDS_H_
