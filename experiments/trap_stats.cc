#include "experiments/trap_stats.h"

#include <algorithm>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "experiments/spec.h"
#include "experiments/statistics.h"

namespace umwelt::experiments {
namespace {

TrapRow RowOf(double alpha, double depth, const std::vector<RunTrap>& runs) {
  TrapRow row{.alpha = alpha, .depth = depth, .runs = runs.size()};
  std::vector<double> from, trapped_food, free_food;
  for (const RunTrap& r : runs) {
    if (!r.trap.trapped()) {
      free_food.push_back(r.food);
      continue;
    }
    ++row.trapped;
    row.stuck += r.trap.kind == TrapKind::kStuck ? 1 : 0;
    row.confined += r.trap.kind == TrapKind::kConfined ? 1 : 0;
    row.cycling += r.trap.kind == TrapKind::kCycling ? 1 : 0;
    from.push_back(static_cast<double>(r.trap.from_tick));
    trapped_food.push_back(r.food);
  }
  row.median_from = Median(from);
  row.food_trapped = Summarize(trapped_food);
  row.food_free = Summarize(free_food);
  return row;
}

std::string Food(const SampleStats& s) {
  return s.n == 0 ? "–" : absl::StrFormat("%.1f", s.mean);
}

}  // namespace

std::vector<TrapRow> SummarizeTraps(const TrapsByPoint& traps) {
  std::vector<TrapRow> rows;
  for (const auto& [point, runs] : traps) {
    rows.push_back(RowOf(point.first, point.second, runs));
  }
  return rows;
}

double TrappedShare(const TrapsByPoint& traps, double alpha) {
  size_t runs = 0, trapped = 0;
  for (const auto& [point, list] : traps) {
    if (point.first != alpha) continue;
    for (const RunTrap& r : list) {
      ++runs;
      trapped += r.trap.trapped() ? 1 : 0;
    }
  }
  return runs == 0 ? 0 : double(trapped) / runs;
}

std::vector<std::pair<std::string, size_t>> CommonPatterns(
    const TrapsByPoint& traps, double alpha, size_t top) {
  std::map<std::string, size_t> counts;
  for (const auto& [point, list] : traps) {
    if (point.first != alpha) continue;
    for (const RunTrap& r : list) {
      if (r.trap.trapped()) ++counts[r.trap.pattern];
    }
  }
  std::vector<std::pair<std::string, size_t>> out(counts.begin(), counts.end());
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.second > b.second;
  });
  if (out.size() > top) out.resize(top);
  return out;
}

std::string TrapTables(const TrapsByPoint& traps) {
  std::string md =
      "| α | d | runs | trapped | stuck | confined | cycling | trapped "
      "from tick (median) | food, trapped | food, not trapped "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  std::set<double> alphas;
  for (const TrapRow& r : SummarizeTraps(traps)) {
    alphas.insert(r.alpha);
    absl::StrAppend(
        &md, absl::StrFormat(
                 "| %s | %s | %d | %d (%.0f %%) | %d | %d | %d | %s | "
                 "%s | %s |\n",
                 FormatNumber(r.alpha), FormatNumber(r.depth), r.runs,
                 r.trapped, 100 * r.share(), r.stuck, r.confined, r.cycling,
                 r.trapped == 0 ? "–" : FormatNumber(r.median_from),
                 Food(r.food_trapped), Food(r.food_free)));
  }
  for (double alpha : alphas) {
    absl::StrAppend(
        &md, "\nThe most common traps at α = ", FormatNumber(alpha), " (",
        absl::StrFormat("%.0f %%", 100 * TrappedShare(traps, alpha)),
        " of its runs trapped):\n\n");
    const auto patterns = CommonPatterns(traps, alpha, 5);
    if (patterns.empty()) absl::StrAppend(&md, "- none\n");
    for (const auto& [pattern, n] : patterns) {
      absl::StrAppend(&md, "- ", n,
                      n == 1 ? " run: " : " runs: ", PatternWords(pattern),
                      " (`", pattern, "`)\n");
    }
  }
  return md;
}

}  // namespace umwelt::experiments
