// `umwelt reproduce`: the paper's experiments (§5) as one sweep, and the
// report made from its results: DIR/REPORT.md with figures (PNG, drawn by
// gnuplot from data files it writes beside them) and a table of the
// paper's claims, each held or not held by a criterion fixed here in
// advance and stated in the report.
//
// The three experiments, one arm each (labels as in trials.csv):
//   el-negative-valence  EL, α = 0, d = 10: negative-valence counts per
//                        window of 100 ticks (Figure "negValRed")
//   rl-foraging          RL, α ∈ {0, 0.5} × δ ∈ {2^1 … 2^11}: food
//   el-foraging          EL, α ∈ {0, 0.5} × d ∈ {2 … 20}: food
// each with `reps` repetitions (the paper: 15) of 1000 ticks in
// paper-8x10.
#ifndef UMWELT_EXPERIMENTS_REPORT_H_
#define UMWELT_EXPERIMENTS_REPORT_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/results.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

inline constexpr char kNegativeValenceArm[] = "el-negative-valence";
inline constexpr char kRlForagingArm[] = "rl-foraging";
inline constexpr char kElForagingArm[] = "el-foraging";

// The spec of the paper's experiments (deploy/sweeps/paper.txtpb is this
// with reps = 15, base_seed = 1).
sweep::v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed);

// Mean and spread of a sample.
struct Stats {
  uint64_t n = 0;
  double mean = 0;
  double sd = 0;  // sample standard deviation (n − 1); 0 when n < 2
  double min = 0;
  double max = 0;
  double se() const;  // sd / √n
};
Stats Summarize(const std::vector<double>& values);

// The results a report is made from, read from trials.csv and windows.csv.
struct PaperData {
  // Per window k (0-based): the negative-valence counts of every run.
  std::vector<std::vector<double>> negative_valence;
  // (alpha, scope) -> the food of every run; (alpha, depth) likewise.
  std::map<std::pair<double, double>, std::vector<double>> rl_food;
  std::map<std::pair<double, double>, std::vector<double>> el_food;
  // The maze's diagonal, in cells: a scope at least this covers it all.
  double maze_diagonal = 0;
};
absl::StatusOr<PaperData> ReadPaperData(const std::string& dir,
                                        const Sweep& sweep);

struct Claim {
  std::string claim;      // the paper's words, shortened
  std::string criterion;  // what was tested
  std::string measured;   // the figures
  bool held = false;
};
// The claims, in the order of the list. A claim whose data is
// missing (a run with other arms) is reported not held, saying so.
std::vector<Claim> EvaluateClaims(const PaperData& data);

struct ReportOptions {
  std::string dir;
  std::string command_line;  // how the run was started, for the report
  double wall_s = 0;         // the sweep's run time
  // The gnuplot program; empty: figures are not drawn (said in the report).
  std::string gnuplot = "gnuplot";
};
struct ReportOutcome {
  std::vector<Claim> claims;
  std::vector<std::string> figures;  // PNG paths written
  std::string report_path;
};
// Writes DIR/REPORT.md, DIR/figures/*.dat|*.gp|*.png. INTERNAL when
// gnuplot fails (its message quoted); the report is written anyway.
absl::StatusOr<ReportOutcome> WriteReport(const Sweep& sweep,
                                          const ReportOptions& options);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_REPORT_H_
