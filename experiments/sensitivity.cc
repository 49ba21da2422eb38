#include "experiments/sensitivity.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "experiments/results.h"

namespace umwelt::experiments {

std::string DecidingChoices(const std::vector<SettingResult>& results) {
  if (results.empty()) return "";
  const SettingResult& base = results.front();
  std::string md;
  for (size_t i = 0; i < base.claims.size(); ++i) {
    const Verdict& v = base.claims[i];
    std::vector<std::string> flips;
    for (size_t k = 1; k < results.size(); ++k) {
      const Verdict& w = results[k].claims[i];
      if (w.held() != v.held()) {
        flips.push_back(absl::StrFormat("%s (%d of %d)",
                                        results[k].setting.change, w.held_in(),
                                        w.per_set.size()));
      }
    }
    absl::StrAppend(&md,
                    absl::StrFormat("- Claim %d %s by default (%d of %d). ",
                                    i + 1, v.held() ? "holds" : "does not hold",
                                    v.held_in(), v.per_set.size()),
                    flips.empty()
                        ? "No single change of choice reverses it."
                        : absl::StrCat(v.held() ? "It no longer holds with: "
                                                : "It holds with: ",
                                       absl::StrJoin(flips, "; "), "."),
                    "\n");
  }
  return md;
}

absl::StatusOr<std::string> WriteSensitivity(
    const std::string& dir, const std::vector<SettingResult>& results,
    const std::string& command_line, double wall_s) {
  if (results.empty()) {
    return absl::InvalidArgumentError("no settings were run");
  }
  const size_t claims = results.front().claims.size();
  std::string md = absl::StrCat(
      "# Umwelt: which modelling choice decides each of the paper's claims\n\n",
      absl::StrFormat(
          "`%s`, finished %s UTC in %.1f s. The paper's experiments under "
          "each setting: the defaults (chosen by the paper's text, "
          "docs/paper.md), then the defaults with one choice changed. Each "
          "cell: the claim held in k of n independent seed sets; **bold** "
          "where it holds (more than half).\n\n",
          command_line,
          absl::FormatTime("%Y-%m-%d %H:%M", absl::Now(), absl::UTCTimeZone()),
          wall_s),
      "| setting | change |");
  for (size_t i = 0; i < claims; ++i) absl::StrAppend(&md, " ", i + 1, " |");
  absl::StrAppend(&md, " held |\n|---|---|");
  for (size_t i = 0; i <= claims; ++i) absl::StrAppend(&md, "---|");
  absl::StrAppend(&md, "\n");
  size_t best = 0;
  for (size_t k = 0; k < results.size(); ++k) {
    const SettingResult& r = results[k];
    absl::StrAppend(&md, "| [", r.setting.name, "](", r.dir, "/REPORT.md) | ",
                    r.setting.change.empty() ? "(defaults)" : r.setting.change,
                    " |");
    for (const Verdict& v : r.claims) {
      const std::string cell =
          absl::StrFormat("%d/%d", v.held_in(), v.per_set.size());
      absl::StrAppend(&md, " ",
                      v.held() ? absl::StrCat("**", cell, "**") : cell, " |");
    }
    absl::StrAppend(&md, " ", HeldCount(r.claims), " |\n");
    if (HeldCount(r.claims) > HeldCount(results[best].claims)) best = k;
  }
  absl::StrAppend(&md, "\nClaims: ");
  for (size_t i = 0; i < claims; ++i) {
    absl::StrAppend(&md, i + 1, ". ", results.front().claims[i].first().claim,
                    i + 1 < claims ? "; " : ".\n\n");
  }
  absl::StrAppend(
      &md, "## What decides each claim\n\n", DecidingChoices(results),
      absl::StrFormat("\nThe most paper-like setting (the most claims held, "
                      "the first of equals): [%s](%s/REPORT.md), with its "
                      "figures.\n",
                      results[best].setting.name, results[best].dir));
  const std::string path = dir + "/SENSITIVITY.md";
  if (absl::Status s = WriteFileAtomically(path, md); !s.ok()) return s;
  return path;
}

}  // namespace umwelt::experiments
