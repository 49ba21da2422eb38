// `umwelt reproduce --sensitivity`'s table: the paper's experiments under
// every SensitivitySettings() entry (settings.h), each in
// DIR/sensitivity/NAME with its own report, and DIR/SENSITIVITY.md:
// settings × claims, and which choice decides each claim.
#ifndef UMWELT_EXPERIMENTS_SENSITIVITY_H_
#define UMWELT_EXPERIMENTS_SENSITIVITY_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "experiments/claims.h"
#include "experiments/settings.h"

namespace umwelt::experiments {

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

#endif  // UMWELT_EXPERIMENTS_SENSITIVITY_H_
