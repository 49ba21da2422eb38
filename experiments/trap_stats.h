// The EL runs' traps (traps.h) summed up for the reports: per depth d and
// α, how many runs were trapped, of which kind, from when, and what they
// ate; the most common patterns; and the Markdown of both.
#ifndef UMWELT_EXPERIMENTS_TRAP_STATS_H_
#define UMWELT_EXPERIMENTS_TRAP_STATS_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "experiments/paper_data.h"
#include "experiments/statistics.h"

namespace umwelt::experiments {

// The runs at one (α, d).
struct TrapRow {
  double alpha = 0;
  double depth = 0;
  size_t runs = 0;
  size_t trapped = 0;
  size_t stuck = 0, confined = 0, cycling = 0;
  double median_from = 0;    // the trapped runs' first trapped tick
  SampleStats food_trapped;  // what the trapped runs ate
  SampleStats food_free;     // and the others
  double share() const { return runs == 0 ? 0 : double(trapped) / runs; }
};
// One row per (α, d) of `traps`, in that order.
std::vector<TrapRow> SummarizeTraps(const TrapsByPoint& traps);
// The share of trapped runs at `alpha` over every d; 0 without runs.
double TrappedShare(const TrapsByPoint& traps, double alpha);

// The `top` most common patterns of the trapped runs at `alpha` (every d),
// with their counts, most common first (ties in the patterns' order).
std::vector<std::pair<std::string, size_t>> CommonPatterns(
    const TrapsByPoint& traps, double alpha, size_t top);

// The Markdown of the traps: a table of the rows at each α, then the most
// common patterns in words.
std::string TrapTables(const TrapsByPoint& traps);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRAP_STATS_H_
