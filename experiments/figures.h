// The report's figures, each described once (kFigures in figures.cc): its
// PNG, the data file it plots and how that is written from the results,
// its words for the report, and its gnuplot commands. A new figure is one
// entry there and a FigureId here.
#ifndef UMWELT_EXPERIMENTS_FIGURES_H_
#define UMWELT_EXPERIMENTS_FIGURES_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "experiments/paper_data.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

enum class FigureId { kNegativeValence, kRlForaging, kElForaging, kElTraps };

// The PNG's file name (in DIR/figures) and its alt text.
struct FigureName {
  const char* png;
  const char* alt;
};
const FigureName& NameOf(FigureId id);
// Every figure's PNG under `figures_dir` that `data` gives (the traps' needs
// the runs' enactions), in the report's order.
std::vector<std::string> FigurePaths(const std::string& figures_dir,
                                     const PaperData& data);

// Writes each figure's data file and figures.gp, the script that draws
// them all, into `figures_dir` (from seed set 1's `sweep` and `data`);
// then runs `gnuplot` on it there (its messages in gnuplot.log).
// FAILED_PRECONDITION when no gnuplot is given or it cannot run; INTERNAL
// when it fails.
absl::Status WriteFigures(const Sweep& sweep, const PaperData& data,
                          const std::string& figures_dir,
                          const std::string& gnuplot);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_FIGURES_H_
