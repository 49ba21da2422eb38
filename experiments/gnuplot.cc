#include "experiments/gnuplot.h"

#include "absl/strings/str_cat.h"
#include "experiments/subprocess.h"

namespace umwelt::experiments {

absl::Status RunGnuplot(const std::string& gnuplot, const std::string& dir,
                        const std::string& script, const std::string& log) {
  auto child =
      Subprocess::Start({.argv = {gnuplot, script}, .dir = dir, .log = log});
  if (!child.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot run ", gnuplot, ": ", child.status().message(),
                     " (deploy/install-deps.sh installs gnuplot)"));
  }
  if (const std::string how = DescribeExit(child->Wait()); !how.empty()) {
    return absl::InternalError(absl::StrCat(gnuplot, " ", how, " on ", dir, "/",
                                            script, "; see ", dir, "/", log));
  }
  return absl::OkStatus();
}

}  // namespace umwelt::experiments
