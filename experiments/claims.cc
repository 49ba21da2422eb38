#include "experiments/claims.h"

#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "experiments/results.h"
#include "experiments/settings.h"
#include "experiments/statistics.h"

namespace umwelt::experiments {
namespace {

std::string Num(double v) { return FormatNumber(v); }

// What one claim's test found: the figures, and whether it held; nullopt
// when the results lack the runs it needs.
struct Finding {
  std::string measured;
  bool held = false;
};
using Evaluation = std::optional<Finding>;

// A claim of the paper: its words, the criterion fixed in advance (text,
// or made from the data where it names a figure of the maze), and the
// test.
struct ClaimTest {
  const char* claim;
  const char* criterion;
  Evaluation (*evaluate)(const PaperData& data);
  std::string (*criterion_of)(const PaperData& data) = nullptr;
};

// Claim 1: the count falls between the first and the last window, or,
// since learning may be over within the first window, between the first
// and the last bin of it.
constexpr size_t kBinsPerWindow = kReportWindow / kReportBin;

std::string FallsCriterion(const PaperData&) {
  return absl::StrFormat(
      "mean of the last %d-tick window below the first's, or of ticks "
      "%d–%d below ticks 0–%d, by more than 2 standard errors of the "
      "difference (bumps and turns shown apart)",
      kReportWindow, kReportWindow - kReportBin, kReportWindow - 1,
      kReportBin - 1);
}

Evaluation NegativeValenceFalls(const PaperData& data) {
  const auto& nv = data.negative_valence;
  if (nv.size() < 2 || nv.front().empty() || nv.back().empty()) {
    return std::nullopt;
  }
  const SampleStats first = Summarize(nv.front()), last = Summarize(nv.back());
  bool held = Beats(first, last);
  std::string measured = absl::StrFormat(
      "window 1: %s, window %d: %s (difference %.1f, 2 SE %.1f; %d runs)",
      MeanSd(first), nv.size(), MeanSd(last), first.mean - last.mean,
      TwoSe(first, last), first.n);
  const auto& bins = data.negative_valence_bins;
  constexpr size_t kLast = kBinsPerWindow - 1;
  if (bins.size() >= kBinsPerWindow && !bins[0].empty() &&
      !bins[kLast].empty()) {
    const SampleStats b1 = Summarize(bins[0]), b10 = Summarize(bins[kLast]);
    held = held || Beats(b1, b10);
    absl::StrAppend(
        &measured,
        absl::StrFormat("; ticks 0–%d: %s, ticks %d–%d: %s (2 SE %.1f)",
                        kReportBin - 1, MeanSd(b1), kReportWindow - kReportBin,
                        kReportWindow - 1, MeanSd(b10), TwoSe(b1, b10)));
  }
  if (data.bumps.size() == nv.size() && data.turns.size() == nv.size()) {
    absl::StrAppend(&measured,
                    absl::StrFormat("; bumps %s → %s, turns %s → %s",
                                    MeanSd(Summarize(data.bumps.front())),
                                    MeanSd(Summarize(data.bumps.back())),
                                    MeanSd(Summarize(data.turns.front())),
                                    MeanSd(Summarize(data.turns.back()))));
  }
  return Finding{measured, held};
}

// Claim 2: the spread across runs shrinks, by more than chance: the
// bootstrap interval of sd(last window) / sd(first) lies below 1.
Evaluation NegativeValenceStabilises(const PaperData& data) {
  const auto& nv = data.negative_valence;
  if (nv.size() < 2 || nv.front().size() < 2 || nv.back().size() < 2) {
    return std::nullopt;
  }
  const SampleStats first = Summarize(nv.front()), last = Summarize(nv.back());
  const Ratio r = SdRatio(nv.front(), nv.back());
  return Finding{
      absl::StrFormat("sd %.1f in window 1, %.1f in window %d: ratio %.2f "
                      "(95 %% CI %.2f–%.2f)",
                      first.sd, last.sd, nv.size(), r.value, r.low, r.high),
      r.high < 1};
}

// Claim 3: at δ = 2 and 4; δ = 8 is reported beside them but not tested
// (the text's "scope [2-10]" ends where the scope covers most of the maze).
Evaluation RlExplorationHelpsAtSmallScope(const PaperData& data) {
  std::vector<std::string> parts;
  bool held = true;
  for (double scope : {2.0, 4.0, 8.0}) {
    const auto* a0 = FoodAt(data.rl_food, 0, scope);
    const auto* a5 = FoodAt(data.rl_food, 0.5, scope);
    const bool tested = scope < 8;
    if (a0 == nullptr || a5 == nullptr) {
      if (tested) return std::nullopt;
      continue;
    }
    const SampleStats s0 = Summarize(*a0), s5 = Summarize(*a5);
    if (tested) held = held && Beats(s5, s0);
    parts.push_back(absl::StrFormat("δ = %s%s: %s vs %s", Num(scope),
                                    tested ? "" : " (not tested)", MeanSd(s5),
                                    MeanSd(s0)));
  }
  return Finding{
      absl::StrCat(absl::StrJoin(parts, "; "), " (α = 0.5 vs α = 0)"), held};
}

std::string FullScopeCriterion(const PaperData& data) {
  return absl::StrFormat(
      "at every δ ≥ the maze's diagonal (%.1f cells): mean food with α = 0 "
      "above α = 0.5 by more than 2 SE",
      data.maze_diagonal);
}

Evaluation RlExploitsAtFullScope(const PaperData& data) {
  std::vector<std::string> parts;
  bool held = true;
  for (const auto& [key, values] : data.rl_food) {
    if (key.first != 0 || key.second < data.maze_diagonal) continue;
    const auto* a5 = FoodAt(data.rl_food, 0.5, key.second);
    if (a5 == nullptr) continue;
    const SampleStats s0 = Summarize(values), s5 = Summarize(*a5);
    held = held && Beats(s0, s5);
    parts.push_back(absl::StrFormat("δ = %s: %s vs %s", Num(key.second),
                                    MeanSd(s0), MeanSd(s5)));
  }
  if (parts.empty()) return std::nullopt;
  return Finding{
      absl::StrCat(absl::StrJoin(parts, "; "), " (α = 0 vs α = 0.5)"), held};
}

Evaluation ElBeatsRlAtTwo(const PaperData& data) {
  const auto* el = FoodAt(data.el_food, 0, 2);
  const auto* rl = FoodAt(data.rl_food, 0, 2);
  if (el == nullptr || rl == nullptr) return std::nullopt;
  const SampleStats se = Summarize(*el), sr = Summarize(*rl);
  std::string measured =
      absl::StrFormat("EL d = 2: %s; RL δ = 2: %s", MeanSd(se), MeanSd(sr));
  const auto* el5 = FoodAt(data.el_food, 0.5, 2);
  const auto* rl5 = FoodAt(data.rl_food, 0.5, 2);
  if (el5 != nullptr && rl5 != nullptr) {
    absl::StrAppend(&measured, absl::StrFormat(" (with α = 0.5: EL %s, RL %s)",
                                               MeanSd(Summarize(*el5)),
                                               MeanSd(Summarize(*rl5))));
  }
  return Finding{measured, Beats(se, sr)};
}

Evaluation ElGainFallsWithDepth(const PaperData& data) {
  std::vector<std::pair<double, double>> points;
  for (const auto& [key, values] : data.el_food) {
    if (key.first != 0) continue;
    for (double v : values) points.push_back({key.second, v});
  }
  const auto* d2 = FoodAt(data.el_food, 0, 2);
  const auto* d20 = FoodAt(data.el_food, 0, 20);
  if (points.size() < 3 || d2 == nullptr || d20 == nullptr) {
    return std::nullopt;
  }
  const auto [slope, se] = Slope(points);
  return Finding{absl::StrFormat("slope %.2f food per unit of d (SE %.2f); "
                                 "d = 2: %s, d = 20: %s",
                                 slope, se, MeanSd(Summarize(*d2)),
                                 MeanSd(Summarize(*d20))),
                 slope < 0 && -slope > 2 * se};
}

Evaluation ElExplorationHelpsAtHighDepth(const PaperData& data) {
  const auto a0 = PoolFrom(data.el_food, 0, 10),
             a5 = PoolFrom(data.el_food, 0.5, 10);
  if (a0.empty() || a5.empty()) return std::nullopt;
  const SampleStats s0 = Summarize(a0), s5 = Summarize(a5);
  return Finding{absl::StrFormat("α = 0.5: %s; α = 0: %s (%d runs each)",
                                 MeanSd(s5), MeanSd(s0), s0.n),
                 Beats(s5, s0)};
}

const ClaimTest kClaims[] = {
    {"The EL agent's negative-valence count falls over time (§5.A)", "",
     NegativeValenceFalls, FallsCriterion},
    {"…and stabilises: its spread across runs shrinks (§5.A, \"the "
     "reduction of variance reflects a stabilisation\")",
     "sd across runs of the last window over the first's: the 95 % "
     "bootstrap interval of the ratio (2000 resamplings of the runs) "
     "below 1",
     NegativeValenceStabilises},
    {"Exploration (α = 0.5) improves the RL agent's gain when its scope is "
     "small (§5.B: \"scope [2-10]\")",
     "at δ = 2 and δ = 4: mean food with α = 0.5 above α = 0 by more "
     "than 2 SE (δ = 8 shown, not tested)",
     RlExplorationHelpsAtSmallScope},
    {"When the scope covers the whole maze, the RL agent's gain is driven "
     "by exploitation (§5.B)",
     "", RlExploitsAtFullScope, FullScopeCriterion},
    {"The EL agent at d = 2 gathers more food than the RL agent at δ = 2 "
     "(§5.B: \"[50,60] compared to … 20\")",
     "α = 0: mean food of EL d = 2 above RL δ = 2 by more than 2 SE",
     ElBeatsRlAtTwo},
    {"The EL agent's gain falls as d grows, at α = 0 (§5.B)",
     "least-squares slope of food against d over every α = 0 run "
     "below 0 by more than 2 standard errors of the slope",
     ElGainFallsWithDepth},
    {"Exploration (α = 0.5) yields more gain for the EL agent at high d "
     "(§5.B)",
     "runs with d ≥ 10 pooled: mean food with α = 0.5 above α = 0 by "
     "more than 2 SE",
     ElExplorationHelpsAtHighDepth},
};

}  // namespace

std::vector<Claim> EvaluateClaims(const PaperData& data) {
  std::vector<Claim> claims;
  for (const ClaimTest& test : kClaims) {
    Claim c{test.claim,
            test.criterion_of ? test.criterion_of(data) : test.criterion,
            "not measured: the results lack the runs it needs", false};
    if (Evaluation v = test.evaluate(data)) {
      c.measured = std::move(v->measured);
      c.held = v->held;
    }
    claims.push_back(std::move(c));
  }
  return claims;
}

int Verdict::held_in() const {
  int k = 0;
  for (const Claim& c : per_set) k += c.held ? 1 : 0;
  return k;
}

std::vector<Verdict> EvaluateSeedSets(const std::vector<PaperData>& sets) {
  std::vector<Verdict> verdicts;
  for (const PaperData& data : sets) {
    std::vector<Claim> claims = EvaluateClaims(data);
    verdicts.resize(claims.size());
    for (size_t i = 0; i < claims.size(); ++i) {
      verdicts[i].per_set.push_back(std::move(claims[i]));
    }
  }
  return verdicts;
}

std::string HeldIn(const Verdict& v) {
  const int n = static_cast<int>(v.per_set.size());
  if (n == 1) return v.held() ? "held" : "not held";
  return absl::StrFormat("%s: held in %d of %d", v.held() ? "held" : "not held",
                         v.held_in(), n);
}

int HeldCount(const std::vector<Verdict>& claims) {
  int held = 0;
  for (const Verdict& v : claims) held += v.held() ? 1 : 0;
  return held;
}

}  // namespace umwelt::experiments
