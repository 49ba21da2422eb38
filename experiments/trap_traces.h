// The traps of a report made visible: the enaction traces (trace.h) of one
// trapped and one free EL foraging run of the same setting, side by side.
// The setting is the first (α, d), α = 0 first and then by d, whose runs
// include both; the runs are the first of each kind in trial order. The
// traces are drawn from the runs' enaction letters (enactions.csv), so
// they show what the server knows (the glyphs and the valences), not the
// agent's intentions (a recording with annotations has those: umwelt
// trace).
//
//   std::string md = TrapTracesSection(data.el_traps, set_dir, figures,
//                                      "figures/", valences, "gnuplot");
#ifndef UMWELT_EXPERIMENTS_TRAP_TRACES_H_
#define UMWELT_EXPERIMENTS_TRAP_TRACES_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "agents/el/valences.h"
#include "experiments/paper_data.h"
#include "experiments/trace.h"

namespace umwelt::experiments {

struct TrapTracePair {
  double alpha = 0, depth = 0;
  RunTrap trapped, free;
};
// The pair to draw, or nothing when no setting has both kinds of run.
std::optional<TrapTracePair> PickTrapPair(const TrapsByPoint& traps);

// The trace rows of a run's enaction letters (EnactionLetter): one row a
// tick, agent "el", valences under `valences`. Letters outside the
// alphabet are idle ticks.
std::vector<TraceRow> RowsOfEnactions(std::string_view letters,
                                      const el::Valences& valences);

// The file names of the two pictures in the figures directory.
inline constexpr char kTrappedTracePng[] = "trace-trapped.png";
inline constexpr char kFreeTracePng[] = "trace-free.png";

// Draws the pair's traces into `figures_dir` from `set_dir`/enactions.csv
// and returns the report's subsection, linking the pictures as `link` +
// file name; "" when no setting has both kinds; the section says why when
// the pictures cannot be drawn (no gnuplot, a file).
std::string TrapTracesSection(const TrapsByPoint& traps,
                              const std::string& set_dir,
                              const std::string& figures_dir,
                              const std::string& link,
                              const el::Valences& valences,
                              const std::string& gnuplot);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRAP_TRACES_H_
