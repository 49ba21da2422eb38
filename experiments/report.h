// `umwelt reproduce`'s report: DIR/REPORT.md, made from the seed sets'
// results (paper_data.h) with the figures (figures.h) and the table of
// the paper's claims (claims.h), each held or not held by a criterion
// fixed in advance. The experiments and their settings are in settings.h;
// `--sensitivity`'s table of settings × claims in sensitivity.h.
//
// Every claim is evaluated on each seed set and reported "held in k of n";
// it holds when it holds in more than half of them. Figures and tables
// show seed set 1. The prose says what the spec it ran says (its numbers
// are read from the resolved spec and session config, not restated).
#ifndef UMWELT_EXPERIMENTS_REPORT_H_
#define UMWELT_EXPERIMENTS_REPORT_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/claims.h"
#include "experiments/settings.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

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

// What a trapped run is (traps.h), in the reports' words.
std::string TrapDefinition();

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_REPORT_H_
