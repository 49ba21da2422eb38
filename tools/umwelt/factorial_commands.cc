// `umwelt reproduce --factorial` and `umwelt merge` of its shards
// (experiments/factorial.h), members of ExperimentCommands.
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/exit_codes.h"
#include "experiments/factorial.h"
#include "tools/umwelt/sweep_commands.h"

namespace umwelt::experiments {
namespace {

using client::kExitError;
using client::kExitOk;
using client::kExitUsage;

// The exit code of a failed factorial: 2 for what the user gave, 1 else.
int Fail(const char* command, const absl::Status& status) {
  std::cerr << "umwelt " << command << ": " << status.message() << "\n";
  return absl::IsInvalidArgument(status) || absl::IsFailedPrecondition(status)
             ? kExitUsage
             : kExitError;
}

int Report(const FactorialOutcome& outcome) {
  if (outcome.sharded) {
    std::cerr << absl::StrFormat(
        "reproduce: this shard's trials done in %.1f s; merge the shards "
        "with umwelt merge --out DIR SHARD_DIR…, which finishes the run\n",
        outcome.wall_s);
    return kExitOk;
  }
  std::cout << absl::StrFormat(
      "The factorial, in %.1f s: the defaults hold %d of 7 claims; the best "
      "reading (%s) holds %d of 7 on the seed sets it was chosen on and %d "
      "on fresh ones.\nReport: %s\n",
      outcome.wall_s, outcome.default_held, outcome.best, outcome.best_held,
      outcome.best_confirmed, outcome.report_path);
  return kExitOk;
}

}  // namespace

int ExperimentCommands::Factorial(const client::ConnectOptions& connect,
                                  bool server_given) {
  SetLogLevel(log_level_);
  if (sensitivity_) {
    std::cerr << "umwelt reproduce: give --factorial or --sensitivity, not "
                 "both (the factorial holds every one-choice change too)\n";
    return kExitUsage;
  }
  auto shard = ParseShard(shard_);
  if (!shard.ok()) return Fail("reproduce", shard.status());
  sweep::v1::FactorialSpec wanted;
  wanted.set_repetitions(reps_);
  wanted.set_base_seed(base_seed_);
  wanted.set_seed_sets(seed_sets_);
  auto spec = ResolveFactorial(wanted);
  if (!spec.ok()) return Fail("reproduce", spec.status());
  FactorialOptions options;
  options.dir = out_.empty() ? "reproduce" : out_;
  options.spec = *spec;
  options.sweep = FlagsSweepOptions(connect, server_given);
  options.sweep.shard = *shard;
  // Thousands of short trials whose rows do not depend on the transport:
  // in process unless --transport says otherwise (gRPC adds about a third).
  if (!server_given && reproduce_->get_option("--transport")->count() == 0) {
    options.sweep.transport = TrialTransport::kInProcess;
  }
  options.resume = resume_;
  options.command_line =
      absl::StrCat("umwelt reproduce --factorial --reps ", reps_,
                   " --base-seed ", base_seed_, " --seed-sets ", seed_sets_);
  CatchStopSignals();
  auto outcome = RunFactorial(options);
  if (!outcome.ok()) return Fail("reproduce", outcome.status());
  return Report(*outcome);
}

int ExperimentCommands::MergeFactorial(const client::ConnectOptions& connect,
                                       bool server_given) {
  SetLogLevel(log_level_);
  uint64_t missing = 0;
  if (absl::Status s = experiments::MergeFactorial(merge_dirs_, out_, &missing);
      !s.ok()) {
    return Fail("merge", s);
  }
  if (missing > 0) {
    std::cerr << "umwelt merge: wrote " << out_ << ", but " << missing
              << " trials are in none of the shards; run the missing shards, "
                 "or resume them, and merge again\n";
    return kExitError;
  }
  std::cerr << "umwelt merge: merged " << merge_dirs_.size()
            << " shards of a factorial into " << out_
            << "; confirming the best reading and writing the report\n";
  auto spec = LoadFactorial(out_);
  if (!spec.ok()) return Fail("merge", spec.status());
  FactorialOptions options;
  options.dir = out_;
  options.spec = *spec;
  options.sweep = FlagsSweepOptions(connect, server_given);
  options.resume = true;
  options.command_line =
      absl::StrCat("umwelt reproduce --factorial --reps ", spec->repetitions(),
                   " --base-seed ", spec->base_seed(), " --seed-sets ",
                   spec->seed_sets(), " (sharded, merged)");
  CatchStopSignals();
  auto outcome = RunFactorial(options);
  if (!outcome.ok()) return Fail("merge", outcome.status());
  return Report(*outcome);
}

}  // namespace umwelt::experiments
