// `umwelt reproduce`: the paper's experiments (§5) as sweeps, and the
// report made from their results: DIR/REPORT.md with figures (PNG, drawn by
// gnuplot from data files it writes beside them) and a table of the
// paper's claims, each held or not held by a criterion fixed here in
// advance and stated in the report.
//
// The three experiments, one arm each (labels as in trials.csv):
//   el-negative-valence  EL, α = 0, d = 10: negative-valence counts per
//                        window (Figure "negValRed"), kept per 10 ticks
//   rl-foraging          RL, α ∈ {0, 0.5} × δ ∈ {2^1 … 2^11}: food
//   el-foraging          EL, α ∈ {0, 0.5} × d ∈ {2 … 20}: food
// each with `reps` repetitions (the paper: 15) of 1000 ticks.
//
// Seed sets: the experiments run on n independent seed sets (base seeds
// b, b + 1, …), each a sweep of its own in DIR/seed-set-K (K = 1 … n).
// Every claim is evaluated on each set and reported "held in k of n"; it
// holds when it holds in more than half of them. Figures and tables show
// seed set 1.
//
// Settings: the modelling choices the paper leaves open (docs/paper.md), as
// the sweep spec names them. `umwelt reproduce` runs DefaultSetting();
// `--sensitivity` runs every SensitivitySettings() entry into
// DIR/sensitivity/NAME and writes DIR/SENSITIVITY.md: settings × claims,
// and which choice decides each claim.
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

// The modelling choices one reproduction runs with.
struct Setting {
  std::string name;    // a directory name: "default", "rl-turns-first", …
  std::string change;  // what differs from the default, for people
  std::string maze = "paper-8x10";
  sweep::v1::ElProclivity proclivity =
      sweep::v1::EL_PROCLIVITY_EXPECTED_VALENCE;
  sweep::v1::ElDepthCounts depth_counts =
      sweep::v1::EL_DEPTH_COUNTS_INTENDED_STEPS;
  sweep::v1::RlTieOrder ties = sweep::v1::RL_TIE_ORDER_STEP_FIRST;
  sweep::v1::RlScopeMode scope_mode = sweep::v1::RL_SCOPE_MODE_MOVING;
};
// The defaults, chosen by the paper's text (docs/paper.md).
Setting DefaultSetting();
// The default first, then the default with one choice changed, for each
// choice and value; last, Georgeon's EL (both EL choices changed).
std::vector<Setting> SensitivitySettings();

// The spec of the paper's experiments under `setting`
// (deploy/sweeps/paper.txtpb is the default with reps = 15, base_seed = 1).
sweep::v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed,
                               const Setting& setting = DefaultSetting());
// DIR/seed-set-K, K from 1.
std::string SeedSetDir(const std::string& dir, int k);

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

// The ratio sd(last) / sd(first) of paired samples (run i gave first[i]
// and last[i]) and its 95 % percentile bootstrap interval: `resamples`
// resamplings of the runs, drawn from a world::Rng seeded with `seed`.
struct Ratio {
  double value = 0;
  double low = 0;
  double high = 0;
};
Ratio SdRatio(const std::vector<double>& first, const std::vector<double>& last,
              int resamples = 2000, uint64_t seed = 1);

// The results a report is made from, read from trials.csv and windows.csv.
struct PaperData {
  // Per window of 100 ticks k (0-based), every run's count of the
  // negative-valence enactions of the el-negative-valence arm, and of its
  // bumps and its turns apart.
  std::vector<std::vector<double>> negative_valence;
  std::vector<std::vector<double>> bumps;
  std::vector<std::vector<double>> turns;
  // The same count per 10-tick bin of the first 100 ticks; empty when the
  // sweep's windows are longer than 10 ticks.
  std::vector<std::vector<double>> negative_valence_bins;
  // (alpha, scope) -> the food of every run; (alpha, depth) likewise.
  std::map<std::pair<double, double>, std::vector<double>> rl_food;
  std::map<std::pair<double, double>, std::vector<double>> el_food;
  // Every run's food_placed (runs that report it).
  std::vector<double> food_placed;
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

// One claim over the seed sets.
struct Verdict {
  std::vector<Claim> per_set;  // seed set 1 first
  int held_in() const;
  // Held in more than half of the seed sets.
  bool held() const { return 2 * held_in() > static_cast<int>(per_set.size()); }
  const Claim& first() const { return per_set.front(); }
};
// EvaluateClaims on each seed set, gathered claim by claim. `sets` must
// not be empty.
std::vector<Verdict> EvaluateSeedSets(const std::vector<PaperData>& sets);

struct ReportOptions {
  std::string dir;
  std::string command_line;  // how the run was started, for the report
  double wall_s = 0;         // the sweeps' run time
  // The gnuplot program; empty: figures are not drawn (said in the report).
  std::string gnuplot = "gnuplot";
  Setting setting = DefaultSetting();
  // Where the sensitivity table is, relative to DIR; empty: none was made.
  std::string sensitivity_link;
};
struct ReportOutcome {
  std::vector<Verdict> claims;
  std::vector<std::string> figures;  // PNG paths written
  std::string report_path;
};
// Writes DIR/REPORT.md, DIR/figures/*.dat|*.gp|*.png from the sweeps of
// `seed_sets`, sweep k's results in SeedSetDir(DIR, k + 1). INTERNAL when
// gnuplot fails (its message quoted); the report is written anyway.
absl::StatusOr<ReportOutcome> WriteReport(const std::vector<Sweep>& seed_sets,
                                          const ReportOptions& options);

// One setting of a sensitivity run: its verdicts, and its report's
// directory relative to the sensitivity run's.
struct SettingResult {
  Setting setting;
  std::string dir;
  std::vector<Verdict> claims;
};
// The paragraph that names, from the data, which choice decides each
// claim: the settings whose majority verdict differs from the default's
// (results[0]).
std::string DecidingChoices(const std::vector<SettingResult>& results);
// Writes DIR/SENSITIVITY.md: settings × claims ("held in k of n"), the
// deciding choices, and links to each setting's report; returns its path.
absl::StatusOr<std::string> WriteSensitivity(
    const std::string& dir, const std::vector<SettingResult>& results,
    const std::string& command_line, double wall_s);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_REPORT_H_
