#include "experiments/trap_traces.h"

#include <algorithm>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "experiments/results.h"
#include "experiments/spec.h"

namespace umwelt::experiments {
namespace {

// The letters of `trials` in `set_dir`/enactions.csv, in that order.
absl::StatusOr<std::vector<std::string>> LettersOf(
    const std::string& set_dir, const std::vector<uint64_t>& trials) {
  const std::string path = set_dir + "/enactions.csv";
  auto table = ReadTable(path, kEnactionsHeader);
  if (!table.ok()) return table.status();
  std::vector<std::string> out;
  for (uint64_t trial : trials) {
    const std::string key = absl::StrCat(trial);
    const auto row = std::find_if(
        table->rows.begin(), table->rows.end(),
        [&](const std::vector<std::string>& r) { return r[0] == key; });
    if (row == table->rows.end()) {
      return absl::NotFoundError(
          absl::StrCat(path, " holds no enactions of trial ", trial));
    }
    out.push_back((*row)[1]);
  }
  return out;
}

absl::Status DrawRun(std::string_view letters, const std::string& title,
                     const std::string& png, const el::Valences& valences,
                     const std::string& gnuplot) {
  TraceOptions options;
  options.gnuplot = gnuplot;
  options.valences = valences;
  options.title = title;
  return WriteTrace(RowsOfEnactions(letters, valences), options, png);
}

std::string Describe(const RunTrap& run) {
  if (!run.trap.trapped()) {
    return absl::StrFormat("trial %d, not trapped, %s food", run.trial,
                           FormatNumber(run.food));
  }
  return absl::StrFormat("trial %d, %s from tick %d, %s food", run.trial,
                         TrapKindName(run.trap.kind), run.trap.from_tick,
                         FormatNumber(run.food));
}

}  // namespace

std::optional<TrapTracePair> PickTrapPair(const TrapsByPoint& traps) {
  for (const auto& [point, runs] : traps) {
    const RunTrap* trapped = nullptr;
    const RunTrap* free = nullptr;
    for (const RunTrap& run : runs) {
      const RunTrap*& slot = run.trap.trapped() ? trapped : free;
      if (slot == nullptr) slot = &run;
    }
    if (trapped != nullptr && free != nullptr) {
      return TrapTracePair{point.first, point.second, *trapped, *free};
    }
  }
  return std::nullopt;
}

std::vector<TraceRow> RowsOfEnactions(std::string_view letters,
                                      const el::Valences& valences) {
  std::vector<TraceRow> rows;
  rows.reserve(letters.size());
  for (size_t t = 0; t < letters.size(); ++t) {
    TraceRow row;
    row.tick = t;
    row.agent = "el";
    for (auto e : {world::Experiment::kStep, world::Experiment::kTurnLeft,
                   world::Experiment::kTurnRight}) {
      for (bool success : {true, false}) {
        if (EnactionLetter(e, success) != letters[t]) continue;
        row.experiment = e;
        row.success = success;
        row.valence = valences.Of(e, success);
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string TrapTracesSection(const TrapsByPoint& traps,
                              const std::string& set_dir,
                              const std::string& figures_dir,
                              const std::string& link,
                              const el::Valences& valences,
                              const std::string& gnuplot) {
  const std::optional<TrapTracePair> pair = PickTrapPair(traps);
  if (!pair) return "";
  std::string md = absl::StrFormat(
      "Two runs of α = %s, d = %s side by side as enaction traces (one "
      "column a tick, 100 ticks a band: a glyph per experiment, filled when "
      "it succeeded, and its valence as a bar; `umwelt trace` draws the "
      "same from a recording, with the agent's intentions when it "
      "annotated them).\n\n",
      FormatNumber(pair->alpha), FormatNumber(pair->depth));
  const std::pair<const RunTrap*, const char*> runs[] = {
      {&pair->trapped, kTrappedTracePng}, {&pair->free, kFreeTracePng}};
  const auto letters =
      LettersOf(set_dir, {pair->trapped.trial, pair->free.trial});
  for (size_t i = 0; i < 2; ++i) {
    const auto& [run, png] = runs[i];
    const std::string title = Describe(*run);
    const absl::Status drawn =
        letters.ok()
            ? DrawRun((*letters)[i], title, absl::StrCat(figures_dir, "/", png),
                      valences, gnuplot)
            : letters.status();
    absl::StrAppend(
        &md, "- ", title, ":\n\n",
        drawn.ok()
            ? absl::StrCat("  ![", title, "](", link, png, ")\n\n")
            : absl::StrCat("  *(trace not drawn: ", drawn.message(), ")*\n\n"));
  }
  return md;
}

}  // namespace umwelt::experiments
