// DIR/FACTORIAL.md, written from a factorial's data (factorial.h): every
// reading with its claims held, the choices' main effects, the claims that
// never hold together, whether any reading holds all seven, the readings'
// figures beside the paper's numbers, the traps, and the best reading
// chosen on the first seed sets next to its verdict on fresh ones. The
// defaults' and the best reading's figures (figures.h) go into
// DIR/figures/defaults/ and DIR/figures/best/.
#ifndef UMWELT_EXPERIMENTS_FACTORIAL_REPORT_H_
#define UMWELT_EXPERIMENTS_FACTORIAL_REPORT_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/factorial.h"

namespace umwelt::experiments {

struct FactorialReportInput {
  std::string dir;
  sweep::v1::FactorialSpec spec;
  std::string command_line;
  std::string gnuplot;
  // Every reading on seed sets 1 … S, the defaults first.
  std::vector<ReadingResult> chosen;
  // On seed sets S + 1 … 2S: the defaults, then the best reading (unless
  // the defaults are the best).
  std::vector<ReadingResult> confirmed;
  double wall_s = 0;
};
// Writes the report; its path. INTERNAL when gnuplot fails (the report is
// written anyway).
absl::StatusOr<std::string> WriteFactorialReport(
    const FactorialReportInput& input);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_FACTORIAL_REPORT_H_
