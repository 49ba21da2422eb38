// The results a report of the paper's experiments is made from, read back
// from a seed set's trials.csv and windows.csv (results.h).
#ifndef UMWELT_EXPERIMENTS_PAPER_DATA_H_
#define UMWELT_EXPERIMENTS_PAPER_DATA_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/spec.h"
#include "experiments/traps.h"

namespace umwelt::experiments {

// (alpha, x) -> the food of every run, x the scope δ or the depth d.
using FoodByPoint = std::map<std::pair<double, double>, std::vector<double>>;

// An EL foraging run's trap (traps.h), with what it ate.
struct RunTrap {
  uint64_t trial = 0;
  double food = 0;
  Trap trap;
};
// (alpha, depth) -> every el-foraging run's trap, in trial order.
using TrapsByPoint = std::map<std::pair<double, double>, std::vector<RunTrap>>;

struct PaperData {
  // Per window of kReportWindow ticks k (0-based), every run's count of
  // the negative-valence enactions of the el-negative-valence arm, and of
  // its bumps and its turns apart.
  std::vector<std::vector<double>> negative_valence;
  std::vector<std::vector<double>> bumps;
  std::vector<std::vector<double>> turns;
  // The same count per kReportBin-tick bin of the first window; empty when
  // the sweep's windows are longer than a bin.
  std::vector<std::vector<double>> negative_valence_bins;
  // The foraging arms: rl-foraging by (alpha, scope), el-foraging by
  // (alpha, depth).
  FoodByPoint rl_food;
  FoodByPoint el_food;
  // Every run's food_placed (runs that report it).
  std::vector<double> food_placed;
  // The el-foraging runs' traps, read from enactions.csv; empty when the
  // sweep did not record enactions.
  TrapsByPoint el_traps;
  // The maze's diagonal, in cells: a scope at least this covers it all.
  double maze_diagonal = 0;
};

// The data in `dir` (trials.csv, windows.csv) of `sweep`. INVALID_ARGUMENT
// naming the file and the trial for a row that does not parse; the files'
// own errors as ReadTable gives them.
absl::StatusOr<PaperData> ReadPaperData(const std::string& dir,
                                        const Sweep& sweep);

// The runs of `food` at (alpha, x); null when there are none.
const std::vector<double>* FoodAt(const FoodByPoint& food, double alpha,
                                  double x);
// The runs of `food` at `alpha` and every x ≥ `from_x`, pooled.
std::vector<double> PoolFrom(const FoodByPoint& food, double alpha,
                             double from_x);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_PAPER_DATA_H_
