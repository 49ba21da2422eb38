// `umwelt reproduce --factorial`: the paper's experiments under every
// combination of the choices its text leaves open (a *reading*), the best
// reading chosen on some seed sets and confirmed on fresh ones.
//
// An EL arm depends only on the EL choices, the maze and the food; an RL
// arm only on the RL choices, the maze and the food. So each distinct arm
// is run once per seed set, as the paper's spec with the other agent's
// arms skipped (their trials keep their numbers, so every trial has the
// seed it has in `umwelt reproduce`), and each reading is read from its
// EL arm's and its RL arm's results together:
//
//   DIR/factorial.txtpb                the run's FactorialSpec
//   DIR/choose/seed-set-K/el/KEY/      K = 1 … S, the sets readings are
//   DIR/choose/seed-set-K/rl/KEY/      compared on
//   DIR/confirm/seed-set-K/…           K = S + 1 … 2S: the defaults and the
//                                      best reading, on fresh seed sets
//   DIR/FACTORIAL.md, DIR/figures/     (factorial_report.h)
//
// Sharded (`--shard I/N`), a run does its share of the choose sweeps and
// stops; `umwelt merge` of the shards merges each sweep and then finishes
// the run (the confirmation and the report), giving what one unsharded run
// writes.
#ifndef UMWELT_EXPERIMENTS_FACTORIAL_H_
#define UMWELT_EXPERIMENTS_FACTORIAL_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/claims.h"
#include "experiments/paper_data.h"
#include "experiments/runner.h"
#include "experiments/settings.h"

namespace umwelt::experiments {

// One of the choices, with its values (the default first).
struct Factor {
  const char* name;  // "RL ties", …
  std::vector<std::string> values;
  bool el, rl;  // the arms it changes
};
// The open choices of docs/paper.md, in the order of the readings' names.
const std::vector<Factor>& Factors();

// A combination of the choices and the two arms it reads its results from.
struct Reading {
  Setting setting;
  std::vector<std::string> values;  // one per Factor; "–" where moot
  std::string el_key, rl_key;       // the arms' directory names
};
// Every distinct reading, the defaults first. The EL probability estimate
// counts only with the expected-valence proclivity: with Georgeon's
// weighted sum it is moot, and those readings are one.
std::vector<Reading> Readings();

// The FactorialSpec with its defaults filled in; INVALID_ARGUMENT naming
// the field otherwise.
absl::StatusOr<sweep::v1::FactorialSpec> ResolveFactorial(
    sweep::v1::FactorialSpec spec);

// Where a phase's seed set keeps its arms: DIR/choose/seed-set-K.
std::string ChooseDir(const std::string& dir, int k);
std::string ConfirmDir(const std::string& dir, int k);

// The sweep of one arm of `reading` on the seed set of `base_seed`: the
// paper's spec with the other agent's arms skipped.
absl::StatusOr<Sweep> ArmSweep(const sweep::v1::FactorialSpec& spec,
                               uint64_t base_seed, const Reading& reading,
                               bool el);

// The results of `reading` on the seed set in `set_dir` (ChooseDir or
// ConfirmDir): its EL arm's and its RL arm's, as one PaperData.
absl::StatusOr<PaperData> ReadReading(const sweep::v1::FactorialSpec& spec,
                                      const std::string& set_dir,
                                      uint64_t base_seed,
                                      const Reading& reading);

// A reading's verdicts over seed sets, and its figures next to the paper's.
struct ReadingResult {
  const Reading* reading = nullptr;
  std::vector<Verdict> claims;
  int held = 0;     // claims held (in more than half of the sets)
  int support = 0;  // Σ over the claims of the sets they held in
  // The mean over the sets of the EL agent's food at d = 2 and the RL
  // agent's at δ = 2 (α = 0), and how far they are from the paper's
  // [50, 60] and 20 (food units, summed).
  double el_d2 = 0, rl_d2 = 0, distance = 0;
  // The share of trapped EL foraging runs at α = 0, over the sets.
  double trapped = 0;
  // At α = 0, the mean over the sets of the RL agent's food by δ and the
  // EL agent's by d.
  std::map<double, double> rl_food, el_food;
};
// Evaluates `reading` on the seed sets `data` (one PaperData each).
ReadingResult Evaluate(const Reading& reading,
                       const std::vector<PaperData>& data);
// The order the report ranks readings in: more claims held, then more
// support, then nearer the paper's numbers, then the readings' order.
bool RanksAbove(const ReadingResult& a, const ReadingResult& b);

struct FactorialOptions {
  std::string dir;
  sweep::v1::FactorialSpec spec;
  // How the arms' sweeps run (server, transport, shard, resume, progress);
  // its out_dir and mode are set per sweep.
  SweepOptions sweep;
  // Continue the factorial in `dir`; without it, a `dir` that holds one is
  // refused (FAILED_PRECONDITION), as a sweep's is.
  bool resume = false;
  std::string command_line;
  std::string gnuplot = "gnuplot";
};
struct FactorialOutcome {
  bool sharded = false;  // a shard: the report is left to the merge
  std::string report_path;
  int default_held = 0, best_held = 0, best_confirmed = 0;
  std::string best;  // the best reading's values, joined
  double wall_s = 0;
};
// Runs (or resumes) the factorial in options.dir and writes its report.
// The first error of a sweep, or INTERNAL when gnuplot fails.
absl::StatusOr<FactorialOutcome> RunFactorial(const FactorialOptions& options);

// `umwelt merge` of a factorial's shards: the same factorial.txtpb in each
// (FAILED_PRECONDITION otherwise), each choose sweep merged into `out`.
// `missing` gets the count of trials no shard holds.
absl::Status MergeFactorial(const std::vector<std::string>& shards,
                            const std::string& out, uint64_t* missing);
// Whether `dir` holds a factorial (its factorial.txtpb).
bool IsFactorialDir(const std::string& dir);
// The FactorialSpec of `dir`.
absl::StatusOr<sweep::v1::FactorialSpec> LoadFactorial(const std::string& dir);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_FACTORIAL_H_
