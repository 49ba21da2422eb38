#include "experiments/factorial_report.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "experiments/figures.h"
#include "experiments/report.h"
#include "experiments/results.h"
#include "experiments/trap_stats.h"
#include "experiments/trap_traces.h"
#include "world/maze.h"

namespace umwelt::experiments {
namespace {

using Results = std::vector<ReadingResult>;

std::string Num(double v) { return FormatNumber(v); }

// "2/3", bold where the claim holds.
std::string Cell(const Verdict& v) {
  const std::string k = absl::StrFormat("%d/%d", v.held_in(), v.per_set.size());
  return v.held() ? absl::StrCat("**", k, "**") : k;
}

std::string Values(const ReadingResult& r) {
  return absl::StrCat("`", absl::StrJoin(r.reading->values, " · "), "`");
}

std::string Percent(double share) {
  return absl::StrFormat("%.0f %%", 100 * share);
}

std::vector<const ReadingResult*> Ranked(const Results& results) {
  std::vector<const ReadingResult*> out;
  for (const ReadingResult& r : results) out.push_back(&r);
  std::stable_sort(out.begin(), out.end(), [](const auto* a, const auto* b) {
    return RanksAbove(*a, *b);
  });
  return out;
}

size_t ClaimCount(const Results& results) {
  return results.empty() ? 0 : results.front().claims.size();
}

std::string Sets(int first, int last) {
  return first == last ? absl::StrCat("seed set ", first)
                       : absl::StrCat("seed sets ", first, "–", last);
}

// The first paragraph: the defaults' verdict and the best reading's, on
// the sets it was chosen on and on the fresh ones.
std::string Verdicts(const FactorialReportInput& in) {
  const int s = static_cast<int>(in.spec.seed_sets());
  const ReadingResult& defaults = in.chosen.front();
  const ReadingResult& best = *Ranked(in.chosen).front();
  const ReadingResult& best_fresh = in.confirmed.back();
  const size_t n = ClaimCount(in.chosen);
  std::string md = absl::StrFormat(
      "**The defaults** (the readings the paper's text supports best, "
      "`docs/paper.md`) hold %d of %d claims on %s, and %d of %d on the "
      "fresh %s. ",
      defaults.held, n, Sets(1, s), in.confirmed.front().held, n,
      Sets(s + 1, 2 * s));
  if (best.reading == defaults.reading) {
    absl::StrAppend(&md, "No other reading holds more on ", Sets(1, s),
                    ": the defaults are also the best-fitting reading.");
  } else {
    absl::StrAppend(
        &md,
        absl::StrFormat(
            "**The best-fitting reading**, chosen on %s as the one that "
            "holds the most claims (then in the most seed sets, then the "
            "nearest the paper's numbers), is %s: it holds %d of %d there "
            "and **%d of %d on the fresh %s**, its confirmed verdict. It was "
            "chosen for fitting; the defaults were chosen by the text.",
            Sets(1, s), Values(best), best.held, n, best_fresh.held, n,
            Sets(s + 1, 2 * s)));
  }
  return absl::StrCat(md, "\n\n");
}

// " A scope covers paper-8x10 from δ = 12.8 and …": claim 4's threshold.
std::string MazeDiagonals() {
  std::vector<std::string> parts;
  for (const char* name : {"paper-8x10", "paper-8x20"}) {
    auto maze = world::Maze::Builtin(name);
    if (!maze.ok()) continue;
    parts.push_back(
        absl::StrFormat("`%s` from δ = %.1f", name,
                        std::hypot((*maze)->width(), (*maze)->height())));
  }
  return absl::StrCat(" A scope covers ", absl::StrJoin(parts, " and "),
                      " (their diagonals; claim 4 is tested from there).");
}

std::string ChoicesSection(const Results& results) {
  std::string md =
      "## The choices\n\n| choice | values (default first) | changes the "
      "arms of |\n|---|---|---|\n";
  for (const Factor& f : Factors()) {
    absl::StrAppend(&md, "| ", f.name, " | ", absl::StrJoin(f.values, ", "),
                    " | ",
                    f.el && f.rl ? "both agents"
                    : f.el       ? "the EL agent"
                                 : "the RL agent",
                    " |\n");
  }
  absl::StrAppend(
      &md, "\n", results.size(),
      " readings. The EL probability estimate counts only with the "
      "expected-valence proclivity; with Georgeon's weighted sum it is moot "
      "(–) and those readings are one. `docs/paper.md` gives each choice's "
      "words in the paper and why its default is the default.",
      MazeDiagonals(), "\n\n");
  return md;
}

std::string ConfirmationSection(const FactorialReportInput& in) {
  const int s = static_cast<int>(in.spec.seed_sets());
  const ReadingResult& defaults = in.chosen.front();
  const ReadingResult& best = *Ranked(in.chosen).front();
  const ReadingResult& fresh_defaults = in.confirmed.front();
  const ReadingResult& fresh_best = in.confirmed.back();
  std::string md = absl::StrCat(
      "## Chosen on ", Sets(1, s), ", confirmed on ", Sets(s + 1, 2 * s),
      "\n\nThe best reading: ", Values(best), ".\n\n| # | claim | defaults, ",
      Sets(1, s), " | defaults, ", Sets(s + 1, 2 * s), " | best, ", Sets(1, s),
      " | best, ", Sets(s + 1, 2 * s), " |\n|---|---|---|---|---|---|\n");
  for (size_t i = 0; i < ClaimCount(in.chosen); ++i) {
    absl::StrAppend(&md, "| ", i + 1, " | ", defaults.claims[i].first().claim,
                    " | ", Cell(defaults.claims[i]), " | ",
                    Cell(fresh_defaults.claims[i]), " | ", Cell(best.claims[i]),
                    " | ", Cell(fresh_best.claims[i]), " |\n");
  }
  absl::StrAppend(
      &md,
      absl::StrFormat("| | claims held | %d | %d | %d | %d |\n", defaults.held,
                      fresh_defaults.held, best.held, fresh_best.held),
      absl::StrFormat("| | EL food at d = 2 (the paper: %s–%s) | %.1f | "
                      "%.1f | %.1f | %.1f |\n",
                      Num(kPaperElFoodLow), Num(kPaperElFoodHigh),
                      defaults.el_d2, fresh_defaults.el_d2, best.el_d2,
                      fresh_best.el_d2),
      absl::StrFormat("| | RL food at δ = 2 (the paper: %s) | %.1f | %.1f | "
                      "%.1f | %.1f |\n\n",
                      Num(kPaperRlFood), defaults.rl_d2, fresh_defaults.rl_d2,
                      best.rl_d2, fresh_best.rl_d2));
  return md;
}

std::string ReadingsSection(const Results& results) {
  std::string md = absl::StrCat(
      "## Every reading\n\nSorted by claims held, then by the seed sets "
      "they held in, then by how far the reading's figures are from the "
      "paper's (`off`: the food units the EL agent's mean at d = 2 lies "
      "outside [",
      Num(kPaperElFoodLow), ", ", Num(kPaperElFoodHigh),
      "], plus those the RL agent's at δ = 2 lies from ", Num(kPaperRlFood),
      "; α = 0, means over the seed sets). Each claim's cell: held in k of "
      "n seed sets, **bold** where it holds. `trapped`: the EL foraging runs "
      "at α = 0 trapped to their end (see Traps).\n\n| rank |");
  for (const Factor& f : Factors()) absl::StrAppend(&md, " ", f.name, " |");
  for (size_t i = 0; i < ClaimCount(results); ++i) {
    absl::StrAppend(&md, " ", i + 1, " |");
  }
  absl::StrAppend(&md, " held | EL d = 2 | RL δ = 2 | off | trapped |\n|");
  for (size_t i = 0; i < Factors().size() + ClaimCount(results) + 6; ++i) {
    absl::StrAppend(&md, "---|");
  }
  absl::StrAppend(&md, "\n");
  int rank = 0;
  for (const ReadingResult* r : Ranked(results)) {
    absl::StrAppend(&md, "| ", ++rank,
                    r->reading == results.front().reading ? " (defaults)" : "",
                    " | ", absl::StrJoin(r->reading->values, " | "), " |");
    for (const Verdict& v : r->claims) absl::StrAppend(&md, " ", Cell(v), " |");
    absl::StrAppend(&md, absl::StrFormat(" %d | %.1f | %.1f | %.1f | %s |\n",
                                         r->held, r->el_d2, r->rl_d2,
                                         r->distance, Percent(r->trapped)));
  }
  return absl::StrCat(md, "\n");
}

// The share of `results` whose reading has `value` for factor `f` (all,
// for f < 0) in which claim `c` holds; and how many there are.
std::pair<double, size_t> ShareHolding(const Results& results, int f,
                                       const std::string& value, size_t c) {
  size_t n = 0, held = 0;
  for (const ReadingResult& r : results) {
    if (f >= 0 && r.reading->values[static_cast<size_t>(f)] != value) continue;
    ++n;
    held += r.claims[c].held() ? 1 : 0;
  }
  return {n == 0 ? 0 : double(held) / n, n};
}

std::string EffectsSection(const Results& results) {
  const size_t claims = ClaimCount(results);
  std::string md =
      "## Which choice decides which claim\n\nEach cell: the share of the "
      "readings with that value of the choice in which the claim holds (the "
      "main effect of the choice is how the share moves down a choice's "
      "rows).\n\n| choice | value | readings |";
  for (size_t c = 0; c < claims; ++c) absl::StrAppend(&md, " ", c + 1, " |");
  absl::StrAppend(&md, "\n|---|---|---|");
  for (size_t c = 0; c < claims; ++c) absl::StrAppend(&md, "---|");
  absl::StrAppend(&md, "\n| every reading | | ", results.size(), " |");
  for (size_t c = 0; c < claims; ++c) {
    absl::StrAppend(&md, " ", Percent(ShareHolding(results, -1, "", c).first),
                    " |");
  }
  absl::StrAppend(&md, "\n");
  const std::vector<Factor>& factors = Factors();
  for (size_t f = 0; f < factors.size(); ++f) {
    std::vector<std::string> values = factors[f].values;
    values.push_back("–");  // moot, where a choice can be
    for (const std::string& v : values) {
      const size_t n = ShareHolding(results, static_cast<int>(f), v, 0).second;
      if (n == 0) continue;
      absl::StrAppend(&md, "| ", factors[f].name, " | ", v, " | ", n, " |");
      for (size_t c = 0; c < claims; ++c) {
        absl::StrAppend(
            &md, " ",
            Percent(ShareHolding(results, static_cast<int>(f), v, c).first),
            " |");
      }
      absl::StrAppend(&md, "\n");
    }
  }
  return absl::StrCat(md, "\n");
}

// The pairs of claims no reading holds together.
std::vector<std::pair<size_t, size_t>> NeverTogether(const Results& results) {
  std::vector<std::pair<size_t, size_t>> pairs;
  const size_t claims = ClaimCount(results);
  for (size_t i = 0; i < claims; ++i) {
    for (size_t j = i + 1; j < claims; ++j) {
      const bool together =
          std::any_of(results.begin(), results.end(), [&](const auto& r) {
            return r.claims[i].held() && r.claims[j].held();
          });
      if (!together) pairs.push_back({i, j});
    }
  }
  return pairs;
}

std::string TogetherSection(const Results& results) {
  const auto pairs = NeverTogether(results);
  std::string md = "## Claims that never hold together\n\n";
  if (pairs.empty()) {
    return absl::StrCat(md,
                        "Every pair of claims holds together in some "
                        "reading.\n\n");
  }
  for (const auto& [i, j] : pairs) {
    const auto [si, ni] = ShareHolding(results, -1, "", i);
    const auto [sj, nj] = ShareHolding(results, -1, "", j);
    absl::StrAppend(
        &md,
        absl::StrFormat("- Claims %d and %d: no reading holds both (claim %d "
                        "holds in %s of the readings, claim %d in %s).\n",
                        i + 1, j + 1, i + 1, Percent(si), j + 1, Percent(sj)));
  }
  return absl::StrCat(md, "\n");
}

std::string AllSevenSection(const Results& results) {
  const auto ranked = Ranked(results);
  const int most = ranked.front()->held;
  const size_t claims = ClaimCount(results);
  std::string md = absl::StrCat("## Can every claim hold?\n\n");
  std::vector<const ReadingResult*> top;
  for (const ReadingResult* r : ranked) {
    if (r->held == most) top.push_back(r);
  }
  if (static_cast<size_t>(most) == claims) {
    absl::StrAppend(&md, "Yes: ", top.size(), " reading(s) hold all ", claims,
                    ", the first ", Values(*top.front()), ".\n\n");
    return md;
  }
  absl::StrAppend(&md, "No. The most any reading holds is ", most, " of ",
                  claims, ", in ", top.size(),
                  " reading(s). What they miss:\n\n");
  for (size_t c = 0; c < claims; ++c) {
    size_t missed = 0;
    for (const ReadingResult* r : top) missed += r->claims[c].held() ? 0 : 1;
    if (missed == 0) continue;
    // Where the claim does hold, the most claims held with it.
    int with = 0;
    for (const ReadingResult& r : results) {
      if (r.claims[c].held()) with = std::max(with, r.held);
    }
    const double share = ShareHolding(results, -1, "", c).first;
    absl::StrAppend(
        &md,
        absl::StrFormat("- Claim %d (%s): missed by %d of them; it holds "
                        "in %s of all readings",
                        c + 1, results.front().claims[c].first().claim, missed,
                        Percent(share)),
        share > 0 ? absl::StrFormat(", which hold at most %d claims", with)
                  : std::string(", in none"),
        ".\n");
  }
  return absl::StrCat(md, "\n");
}

// The paper's numbers beside the defaults', the best reading's and those
// of the five readings nearest them.
std::string PaperNumbersSection(const Results& results) {
  std::vector<const ReadingResult*> rows = {&results.front(),
                                            Ranked(results).front()};
  std::vector<const ReadingResult*> nearest;
  for (const ReadingResult& r : results) nearest.push_back(&r);
  std::stable_sort(
      nearest.begin(), nearest.end(),
      [](const auto* a, const auto* b) { return a->distance < b->distance; });
  for (size_t i = 0; i < nearest.size() && rows.size() < 7; ++i) {
    if (std::find(rows.begin(), rows.end(), nearest[i]) == rows.end()) {
      rows.push_back(nearest[i]);
    }
  }
  std::string md = absl::StrFormat(
      "## The paper's numbers\n\nα = 0, means over the seed sets. The "
      "paper: the EL agent at d = 2 \"within [%s,%s] compared to that of "
      "the RL agent (%s)\"; δ = 10 \"covers most of the maze\" (the RL agent "
      "near its full-scope food by δ = 8 or 16); the trends are the claims "
      "(1, 3, 4, 6, 7).\n\n| reading | EL d = 2 | EL d = 20 | RL δ = 2 | RL "
      "δ = 8 | RL δ = 16 | RL δ = 2048 | claims held | off |\n|---|---|---|"
      "---|---|---|---|---|---|\n",
      Num(kPaperElFoodLow), Num(kPaperElFoodHigh), Num(kPaperRlFood));
  for (const ReadingResult* r : rows) {
    const auto at = [](const std::map<double, double>& m, double x) {
      auto it = m.find(x);
      return it == m.end() ? std::string("–")
                           : absl::StrFormat("%.1f", it->second);
    };
    const char* role = r == &results.front() ? " (defaults)"
                       : r == rows[1]        ? " (best)"
                                             : "";
    absl::StrAppend(&md, "| ", Values(*r), role, " | ", at(r->el_food, 2),
                    " | ", at(r->el_food, 20), " | ", at(r->rl_food, 2), " | ",
                    at(r->rl_food, 8), " | ", at(r->rl_food, 16), " | ",
                    at(r->rl_food, 2048), " | ", r->held, " | ",
                    absl::StrFormat("%.1f", r->distance), " |\n");
  }
  return absl::StrCat(md, "\n");
}

// The reading that differs from `base` only in the EL probability.
const ReadingResult* WithLaplace(const Results& results,
                                 const ReadingResult& base) {
  for (const ReadingResult& r : results) {
    std::vector<std::string> a = r.reading->values, b = base.reading->values;
    if (a[3] == "laplace" && b[3] == "share") {
      a[3] = b[3];
      if (a == b) return &r;
    }
  }
  return nullptr;
}

// A trapped and a free run of `reading` on seed set 1, as enaction traces
// in figures/`sub`.
std::string Traces(const FactorialReportInput& in, const Reading& reading,
                   const PaperData& data, const char* sub) {
  const std::string traces = TrapTracesSection(
      data.el_traps, absl::StrCat(ChooseDir(in.dir, 1), "/el/", reading.el_key),
      absl::StrCat(in.dir, "/figures/", sub),
      absl::StrCat("figures/", sub, "/"), el::Valences(), in.gnuplot);
  return traces.empty()
             ? ""
             : absl::StrCat("\nA trapped run and a free one: ", traces);
}

std::string TrapsSection(const FactorialReportInput& in,
                         const PaperData& defaults, const PaperData& best,
                         const absl::Status& plotted) {
  const ReadingResult& d = in.chosen.front();
  const ReadingResult& b = *Ranked(in.chosen).front();
  std::string md = absl::StrCat(
      "## Traps\n\n", TrapDefinition(),
      " The share of trapped EL foraging "
      "runs (α = 0, means over the seed sets) is the last column of the "
      "readings' table; under the defaults it is ",
      Percent(d.trapped), ", under the best reading ", Percent(b.trapped), ".");
  if (const ReadingResult* l = WithLaplace(in.chosen, d)) {
    absl::StrAppend(
        &md,
        " The defaults with Laplace's rule for P instead of the raw "
        "share: ",
        Percent(l->trapped),
        ": a step that failed a few times in a context is no longer worth a "
        "bump for good, so the agent tries it again.");
  }
  const auto figure = [&](const char* sub) {
    return plotted.ok()
               ? absl::StrCat("![", NameOf(FigureId::kElTraps).alt,
                              "](figures/", sub, "/",
                              NameOf(FigureId::kElTraps).png, ")\n\n")
               : absl::StrCat("*(figure not drawn: ", plotted.message(),
                              ")*\n\n");
  };
  absl::StrAppend(&md, "\n\n### The defaults, seed set 1\n\n",
                  figure("defaults"), TrapTables(defaults.el_traps),
                  Traces(in, *d.reading, defaults, "defaults"),
                  "\n### The best reading, seed set 1\n\n", figure("best"),
                  TrapTables(best.el_traps),
                  Traces(in, *b.reading, best, "best"), "\n");
  return md;
}

std::string Header(const FactorialReportInput& in) {
  const int s = static_cast<int>(in.spec.seed_sets());
  return absl::StrCat(
      "# Umwelt: every reading of the paper's open choices\n\n",
      "Hadfi, *Investigating Enactive Learning for Autonomous Intelligent "
      "Agents*, §5, under every combination of the modelling choices its "
      "text leaves open.\n\n",
      absl::StrFormat(
          "- Run: `%s`, finished %s UTC in %.1f s on a machine with %d "
          "cores; %d runs per setting; readings compared on %s (base seeds "
          "%d …), the defaults and the best confirmed on %s.\n",
          in.command_line,
          absl::FormatTime("%Y-%m-%d %H:%M", absl::Now(), absl::UTCTimeZone()),
          in.wall_s, std::thread::hardware_concurrency(), in.spec.repetitions(),
          Sets(1, s), in.spec.base_seed(), Sets(s + 1, 2 * s)),
      "- Data: `choose/seed-set-K/el/KEY/` and `rl/KEY/` hold each "
      "distinct arm's sweep (`trials.csv`, `windows.csv`, `enactions.csv`), "
      "run once per seed set; a reading is its EL arm and its RL arm read "
      "together. `confirm/` the same for the fresh seed sets. "
      "`tests/experiments/check_claims.py DIR` recomputes every cell of this "
      "page from them.\n\n");
}

// The defaults' and the best reading's figures, and their data on seed
// set 1.
absl::Status DrawReading(const FactorialReportInput& in, const Reading& r,
                         const char* sub, PaperData* data) {
  auto el = ArmSweep(in.spec, in.spec.base_seed(), r, true);
  if (!el.ok()) return el.status();
  auto read =
      ReadReading(in.spec, ChooseDir(in.dir, 1), in.spec.base_seed(), r);
  if (!read.ok()) return read.status();
  *data = *std::move(read);
  const std::string dir = absl::StrCat(in.dir, "/figures/", sub);
  mkdir(absl::StrCat(in.dir, "/figures").c_str(), 0755);
  mkdir(dir.c_str(), 0755);
  return WriteFigures(*el, *data, dir, in.gnuplot);
}

}  // namespace

absl::StatusOr<std::string> WriteFactorialReport(
    const FactorialReportInput& in) {
  if (in.chosen.empty() || in.confirmed.empty()) {
    return absl::InvalidArgumentError("a factorial report needs readings");
  }
  PaperData defaults, best;
  absl::Status plotted =
      DrawReading(in, *in.chosen.front().reading, "defaults", &defaults);
  const absl::Status best_plotted =
      DrawReading(in, *Ranked(in.chosen).front()->reading, "best", &best);
  if (plotted.ok()) plotted = best_plotted;
  if (absl::IsInvalidArgument(plotted) || absl::IsNotFound(plotted)) {
    return plotted;  // the data, not gnuplot
  }
  const std::string md =
      absl::StrCat(Header(in), Verdicts(in), ConfirmationSection(in),
                   ChoicesSection(in.chosen), ReadingsSection(in.chosen),
                   EffectsSection(in.chosen), TogetherSection(in.chosen),
                   AllSevenSection(in.chosen), PaperNumbersSection(in.chosen),
                   TrapsSection(in, defaults, best, plotted));
  const std::string path = in.dir + "/FACTORIAL.md";
  if (absl::Status s = WriteFileAtomically(path, md); !s.ok()) return s;
  if (!plotted.ok() && !in.gnuplot.empty()) return plotted;
  return path;
}

}  // namespace umwelt::experiments
