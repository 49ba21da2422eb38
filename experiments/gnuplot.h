// Running gnuplot on a script: for the report's figures (figures.h) and
// enaction traces (trace.h).
#ifndef UMWELT_EXPERIMENTS_GNUPLOT_H_
#define UMWELT_EXPERIMENTS_GNUPLOT_H_

#include <string>

#include "absl/status/status.h"

namespace umwelt::experiments {

// Runs `gnuplot script` in `dir`, its messages into `log` (relative to
// `dir`). FAILED_PRECONDITION when the program cannot run (saying how to
// install it); INTERNAL when it fails, naming the script and the log.
absl::Status RunGnuplot(const std::string& gnuplot, const std::string& dir,
                        const std::string& script,
                        const std::string& log = "gnuplot.log");

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_GNUPLOT_H_
