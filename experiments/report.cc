#include "experiments/report.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "experiments/subprocess.h"
#include "wire/config.h"
#include "world/rng.h"

namespace umwelt::experiments {
namespace {

std::string MeanSd(const Stats& s) {
  return absl::StrFormat("%.1f ± %.1f", s.mean, s.sd);
}

// 2 standard errors of the difference of two means.
double TwoSe(const Stats& a, const Stats& b) {
  return 2 * std::sqrt(a.se() * a.se() + b.se() * b.se());
}

const std::vector<double>* Find(
    const std::map<std::pair<double, double>, std::vector<double>>& m,
    double alpha, double x) {
  auto it = m.find({alpha, x});
  return it == m.end() || it->second.empty() ? nullptr : &it->second;
}

// "a beats b": a's mean is above b's by more than 2 SE of the difference.
bool Beats(const Stats& a, const Stats& b) {
  return a.mean - b.mean > TwoSe(a, b);
}

std::vector<double> Pool(
    const std::map<std::pair<double, double>, std::vector<double>>& m,
    double alpha, double from_x) {
  std::vector<double> out;
  for (const auto& [key, values] : m) {
    if (key.first == alpha && key.second >= from_x) {
      out.insert(out.end(), values.begin(), values.end());
    }
  }
  return out;
}

absl::Status WriteText(const std::string& path, const std::string& text) {
  return WriteFileAtomically(path, text);
}

// Runs `gnuplot script` in `dir`; its messages go to dir/gnuplot.log.
absl::Status RunGnuplot(const std::string& gnuplot, const std::string& dir,
                        const std::string& script) {
  auto child = Subprocess::Start(
      {.argv = {gnuplot, script}, .dir = dir, .log = "gnuplot.log"});
  if (!child.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot run ", gnuplot, ": ", child.status().message(),
                     " (deploy/install-deps.sh installs gnuplot)"));
  }
  if (!DescribeExit(child->Wait()).empty()) {
    return absl::InternalError(absl::StrCat(gnuplot, " failed on ", dir, "/",
                                            script, "; see ", dir,
                                            "/gnuplot.log"));
  }
  return absl::OkStatus();
}

std::string Num(double v) { return FormatNumber(v); }

}  // namespace

double Stats::se() const {
  return n == 0 ? 0 : sd / std::sqrt(static_cast<double>(n));
}

Stats Summarize(const std::vector<double>& values) {
  Stats s;
  s.n = values.size();
  if (values.empty()) return s;
  s.min = s.max = values[0];
  double sum = 0;
  for (double v : values) {
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    double sq = 0;
    for (double v : values) sq += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(sq / static_cast<double>(s.n - 1));
  }
  return s;
}

Setting DefaultSetting() { return Setting{.name = "default"}; }

std::vector<Setting> SensitivitySettings() {
  std::vector<Setting> out = {DefaultSetting()};
  auto with = [&](const char* name, const char* change, auto set) {
    Setting s = DefaultSetting();
    s.name = name;
    s.change = change;
    set(s);
    out.push_back(s);
  };
  with("rl-turns-first", "RL ties: turns first",
       [](Setting& s) { s.ties = sweep::v1::RL_TIE_ORDER_TURNS_FIRST; });
  with("rl-random-ties", "RL ties: random",
       [](Setting& s) { s.ties = sweep::v1::RL_TIE_ORDER_RANDOM; });
  with("rl-fixed-disc", "RL scope: fixed disc around the start",
       [](Setting& s) { s.scope_mode = sweep::v1::RL_SCOPE_MODE_FIXED_DISC; });
  with("el-weighted", "EL proclivity: weight × valence", [](Setting& s) {
    s.proclivity = sweep::v1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE;
  });
  with("el-learned-depth", "EL d counts learned steps", [](Setting& s) {
    s.depth_counts = sweep::v1::EL_DEPTH_COUNTS_LEARNED_STEPS;
  });
  with("maze-8x20", "maze paper-8x20",
       [](Setting& s) { s.maze = "paper-8x20"; });
  with("el-georgeon",
       "EL as Georgeon's: weight × valence, d counts learned steps",
       [](Setting& s) {
         s.proclivity = sweep::v1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE;
         s.depth_counts = sweep::v1::EL_DEPTH_COUNTS_LEARNED_STEPS;
       });
  return out;
}

sweep::v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed,
                               const Setting& setting) {
  sweep::v1::SweepSpec spec;
  spec.set_name(setting.change.empty()
                    ? "the paper's experiments (section 5)"
                    : absl::StrCat("the paper's experiments (section 5), ",
                                   setting.change));
  spec.set_repetitions(reps);
  spec.set_base_seed(base_seed);
  spec.set_ticks(1000);
  // Figure 1's windows are 100 ticks; 10-tick rows let claim 1 also look
  // inside the first window.
  spec.set_window(10);
  spec.mutable_maze()->set_builtin(setting.maze);

  auto el_choices = [&](sweep::v1::SweepArm* arm) {
    arm->set_proclivity(setting.proclivity);
    arm->set_depth_counts(setting.depth_counts);
  };
  auto* nv = spec.add_arms();
  nv->set_agent(sweep::v1::AGENT_KIND_EL);
  nv->set_label(kNegativeValenceArm);
  nv->mutable_alpha()->add_values(0);
  nv->mutable_depth()->add_values(10);
  el_choices(nv);

  auto* rl = spec.add_arms();
  rl->set_agent(sweep::v1::AGENT_KIND_RL);
  rl->set_label(kRlForagingArm);
  rl->mutable_alpha()->add_values(0);
  rl->mutable_alpha()->add_values(0.5);
  rl->mutable_scope()->mutable_powers_of_two()->set_from_exponent(1);
  rl->mutable_scope()->mutable_powers_of_two()->set_to_exponent(11);
  rl->set_ties(setting.ties);
  rl->set_scope_mode(setting.scope_mode);

  auto* el = spec.add_arms();
  el->set_agent(sweep::v1::AGENT_KIND_EL);
  el->set_label(kElForagingArm);
  el->mutable_alpha()->add_values(0);
  el->mutable_alpha()->add_values(0.5);
  auto* range = el->mutable_depth()->add_ranges();
  range->set_start(2);
  range->set_step(1);
  range->set_end(20);
  el_choices(el);
  return spec;
}

std::string SeedSetDir(const std::string& dir, int k) {
  return absl::StrCat(dir, "/seed-set-", k);
}

Ratio SdRatio(const std::vector<double>& first, const std::vector<double>& last,
              int resamples, uint64_t seed) {
  auto ratio = [](const std::vector<double>& a, const std::vector<double>& b) {
    const double sa = Summarize(a).sd;
    return sa > 0 ? Summarize(b).sd / sa : 0.0;
  };
  Ratio r;
  r.value = ratio(first, last);
  const size_t n = std::min(first.size(), last.size());
  if (n < 2 || resamples < 1) return r;
  world::Rng rng(seed);
  std::vector<double> ratios, a(n), b(n);
  ratios.reserve(static_cast<size_t>(resamples));
  for (int i = 0; i < resamples; ++i) {
    for (size_t j = 0; j < n; ++j) {
      const size_t k = static_cast<size_t>(rng.Uniform(n));
      a[j] = first[k];
      b[j] = last[k];
    }
    ratios.push_back(ratio(a, b));
  }
  std::sort(ratios.begin(), ratios.end());
  const auto at = [&](double q) {
    return ratios[static_cast<size_t>(q * static_cast<double>(resamples - 1))];
  };
  r.low = at(0.025);
  r.high = at(0.975);
  return r;
}

absl::StatusOr<PaperData> ReadPaperData(const std::string& dir,
                                        const Sweep& sweep) {
  auto trials = ReadTable(dir + "/trials.csv", kTrialsHeader);
  if (!trials.ok()) return trials.status();
  auto windows = ReadTable(dir + "/windows.csv", kWindowsHeader);
  if (!windows.ok()) return windows.status();
  PaperData data;
  const int c_trial = trials->Column("trial"),
            c_agent = trials->Column("agent"),
            c_alpha = trials->Column("alpha"),
            c_depth = trials->Column("depth"),
            c_scope = trials->Column("scope"), c_food = trials->Column("food"),
            c_placed = trials->Column("food_placed");
  std::map<uint64_t, std::string> arm_of;
  for (const auto& row : trials->rows) {
    uint64_t trial = 0;
    double alpha = 0, x = 0, food = 0;
    const std::string& agent = row[c_agent];
    const bool el = agent == kElForagingArm;
    const bool rl = agent == kRlForagingArm;
    if (!absl::SimpleAtoi(row[c_trial], &trial) ||
        !absl::SimpleAtod(row[c_alpha], &alpha) ||
        !absl::SimpleAtod(row[c_food], &food)) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir, "/trials.csv: a row of trial ", row[c_trial],
                       " has a field that is not a number"));
    }
    arm_of[trial] = agent;
    if (double placed = 0; absl::SimpleAtod(row[c_placed], &placed)) {
      data.food_placed.push_back(placed);
    }
    if (!el && !rl) continue;
    if (!absl::SimpleAtod(row[el ? c_depth : c_scope], &x)) {
      return absl::InvalidArgumentError(absl::StrCat(dir, "/trials.csv: trial ",
                                                     trial, " has no ",
                                                     el ? "depth" : "scope"));
    }
    (el ? data.el_food : data.rl_food)[{alpha, x}].push_back(food);
  }
  const int w_trial = windows->Column("trial"),
            w_begin = windows->Column("tick_begin"),
            w_end = windows->Column("tick_end"),
            w_nv = windows->Column("negative_valence"),
            w_bumps = windows->Column("bumps"),
            w_turns = windows->Column("turns");
  // Rows of one trial come together; a trial's 100-tick windows are summed
  // from its rows, and its 10-tick bins kept when the rows are that fine.
  constexpr uint64_t kWindow = 100, kBin = 10;
  const bool binned =
      sweep.spec.window() <= kBin && kBin % sweep.spec.window() == 0;
  struct Sums {
    std::vector<double> nv, bumps, turns, bins;
  };
  std::map<uint64_t, Sums> runs;
  for (const auto& row : windows->rows) {
    uint64_t trial = 0, begin = 0, end = 0;
    double nv = 0, bumps = 0, turns = 0;
    if (!absl::SimpleAtoi(row[w_trial], &trial) ||
        !absl::SimpleAtoi(row[w_begin], &begin) ||
        !absl::SimpleAtoi(row[w_end], &end) ||
        !absl::SimpleAtod(row[w_nv], &nv) ||
        !absl::SimpleAtod(row[w_bumps], &bumps) ||
        !absl::SimpleAtod(row[w_turns], &turns) || end > 100'000'000 ||
        begin >= end) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir, "/windows.csv: a row of trial ", row[w_trial],
                       " has a field that is not a number"));
    }
    auto it = arm_of.find(trial);
    if (it == arm_of.end() || it->second != kNegativeValenceArm) continue;
    Sums& sums = runs[trial];
    const size_t w = static_cast<size_t>(begin / kWindow);
    for (auto* v : {&sums.nv, &sums.bumps, &sums.turns}) {
      if (v->size() <= w) v->resize(w + 1);
    }
    sums.nv[w] += nv;
    sums.bumps[w] += bumps;
    sums.turns[w] += turns;
    if (binned && begin < kWindow) {
      const size_t b = static_cast<size_t>(begin / kBin);
      if (sums.bins.size() <= b) sums.bins.resize(b + 1);
      sums.bins[b] += nv;
    }
  }
  auto gather = [](std::vector<std::vector<double>>& out,
                   const std::vector<double>& run) {
    if (out.size() < run.size()) out.resize(run.size());
    for (size_t k = 0; k < run.size(); ++k) out[k].push_back(run[k]);
  };
  for (const auto& [trial, sums] : runs) {
    gather(data.negative_valence, sums.nv);
    gather(data.bumps, sums.bumps);
    gather(data.turns, sums.turns);
    gather(data.negative_valence_bins, sums.bins);
  }
  auto resolved = wire::Resolve(TrialSession(sweep.spec, sweep.trials.front()),
                                wire::Limits(), 1);
  if (!resolved.ok()) return resolved.status();
  const auto& maze = *resolved->world.maze;
  data.maze_diagonal = std::hypot(maze.width(), maze.height());
  return data;
}

namespace {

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

// Claim 1: the count falls between the first and the last 100-tick
// window, or, since learning may be over within the first window, between
// the first and the tenth 10-tick bin of it.
Evaluation NegativeValenceFalls(const PaperData& data) {
  const auto& nv = data.negative_valence;
  if (nv.size() < 2 || nv.front().empty() || nv.back().empty()) {
    return std::nullopt;
  }
  const Stats first = Summarize(nv.front()), last = Summarize(nv.back());
  bool held = Beats(first, last);
  std::string measured = absl::StrFormat(
      "window 1: %s, window %d: %s (difference %.1f, 2 SE %.1f; %d runs)",
      MeanSd(first), nv.size(), MeanSd(last), first.mean - last.mean,
      TwoSe(first, last), first.n);
  const auto& bins = data.negative_valence_bins;
  if (bins.size() >= 10 && !bins[0].empty() && !bins[9].empty()) {
    const Stats b1 = Summarize(bins[0]), b10 = Summarize(bins[9]);
    held = held || Beats(b1, b10);
    absl::StrAppend(&measured,
                    absl::StrFormat("; ticks 0–9: %s, ticks 90–99: %s "
                                    "(2 SE %.1f)",
                                    MeanSd(b1), MeanSd(b10), TwoSe(b1, b10)));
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
  const Stats first = Summarize(nv.front()), last = Summarize(nv.back());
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
    const auto* a0 = Find(data.rl_food, 0, scope);
    const auto* a5 = Find(data.rl_food, 0.5, scope);
    const bool tested = scope < 8;
    if (a0 == nullptr || a5 == nullptr) {
      if (tested) return std::nullopt;
      continue;
    }
    const Stats s0 = Summarize(*a0), s5 = Summarize(*a5);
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
    const auto* a5 = Find(data.rl_food, 0.5, key.second);
    if (a5 == nullptr) continue;
    const Stats s0 = Summarize(values), s5 = Summarize(*a5);
    held = held && Beats(s0, s5);
    parts.push_back(absl::StrFormat("δ = %s: %s vs %s", Num(key.second),
                                    MeanSd(s0), MeanSd(s5)));
  }
  if (parts.empty()) return std::nullopt;
  return Finding{
      absl::StrCat(absl::StrJoin(parts, "; "), " (α = 0 vs α = 0.5)"), held};
}

Evaluation ElBeatsRlAtTwo(const PaperData& data) {
  const auto* el = Find(data.el_food, 0, 2);
  const auto* rl = Find(data.rl_food, 0, 2);
  if (el == nullptr || rl == nullptr) return std::nullopt;
  const Stats se = Summarize(*el), sr = Summarize(*rl);
  std::string measured =
      absl::StrFormat("EL d = 2: %s; RL δ = 2: %s", MeanSd(se), MeanSd(sr));
  const auto* el5 = Find(data.el_food, 0.5, 2);
  const auto* rl5 = Find(data.rl_food, 0.5, 2);
  if (el5 != nullptr && rl5 != nullptr) {
    absl::StrAppend(&measured, absl::StrFormat(" (with α = 0.5: EL %s, RL %s)",
                                               MeanSd(Summarize(*el5)),
                                               MeanSd(Summarize(*rl5))));
  }
  return Finding{measured, Beats(se, sr)};
}

// The least-squares slope of y against x and its standard error.
std::pair<double, double> Slope(
    const std::vector<std::pair<double, double>>& points) {
  double mx = 0, my = 0;
  for (auto [x, y] : points) {
    mx += x;
    my += y;
  }
  const double n = static_cast<double>(points.size());
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0;
  for (auto [x, y] : points) {
    sxx += (x - mx) * (x - mx);
    sxy += (x - mx) * (y - my);
  }
  const double slope = sxx > 0 ? sxy / sxx : 0;
  double sse = 0;
  for (auto [x, y] : points) {
    const double r = y - (my + slope * (x - mx));
    sse += r * r;
  }
  const double se = sxx > 0 && n > 2 ? std::sqrt(sse / (n - 2) / sxx) : 0;
  return {slope, se};
}

Evaluation ElGainFallsWithDepth(const PaperData& data) {
  std::vector<std::pair<double, double>> points;
  for (const auto& [key, values] : data.el_food) {
    if (key.first != 0) continue;
    for (double v : values) points.push_back({key.second, v});
  }
  const auto* d2 = Find(data.el_food, 0, 2);
  const auto* d20 = Find(data.el_food, 0, 20);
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
  const auto a0 = Pool(data.el_food, 0, 10), a5 = Pool(data.el_food, 0.5, 10);
  if (a0.empty() || a5.empty()) return std::nullopt;
  const Stats s0 = Summarize(a0), s5 = Summarize(a5);
  return Finding{absl::StrFormat("α = 0.5: %s; α = 0: %s (%d runs each)",
                                 MeanSd(s5), MeanSd(s0), s0.n),
                 Beats(s5, s0)};
}

const ClaimTest kClaims[] = {
    {"The EL agent's negative-valence count falls over time (§5.A)",
     "mean of the last 100-tick window below the first's, or of ticks "
     "90–99 below ticks 0–9, by more than 2 standard errors of the "
     "difference (bumps and turns shown apart)",
     NegativeValenceFalls},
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

namespace {

// "held in k of n" (and, for n = 1, "held" or "not held").
std::string HeldIn(const Verdict& v) {
  const int n = static_cast<int>(v.per_set.size());
  if (n == 1) return v.held() ? "held" : "not held";
  return absl::StrFormat("%s: held in %d of %d", v.held() ? "held" : "not held",
                         v.held_in(), n);
}

// The data files of the three figures and the gnuplot script that draws
// them, in `figures`; then gnuplot, when one is given.
absl::Status WriteFigures(const Sweep& sweep, const PaperData& data,
                          const std::string& figures,
                          const std::string& gnuplot) {
  std::string nv_dat = "# window tick_begin mean sd n\n";
  for (size_t k = 0; k < data.negative_valence.size(); ++k) {
    const Stats s = Summarize(data.negative_valence[k]);
    absl::StrAppend(&nv_dat, k + 1, " ", k * 100, " ", Num(s.mean), " ",
                    Num(s.sd), " ", s.n, "\n");
  }
  auto food_dat = [](const auto& food) {
    std::string out = "# x mean sd n; one block per alpha (0, then 0.5)\n";
    for (double alpha : {0.0, 0.5}) {
      absl::StrAppend(&out, "# alpha ", Num(alpha), "\n");
      for (const auto& [key, values] : food) {
        if (key.first != alpha) continue;
        const Stats s = Summarize(values);
        absl::StrAppend(&out, Num(key.second), " ", Num(s.mean), " ", Num(s.sd),
                        " ", s.n, "\n");
      }
      absl::StrAppend(&out, "\n\n");
    }
    return out;
  };
  const uint32_t reps = sweep.spec.repetitions();
  const std::string script = absl::StrCat(
      "set terminal pngcairo size 800,500 font ',11'\n"
      "set grid\nset key below\n"
      "set output 'fig1-negative-valence.png'\n"
      "set title 'EL agent, α = 0, d = 10: negative-valence enactions per "
      "window (mean ± sd of ",
      reps,
      " runs)'\n"
      "set xlabel 'window of 100 ticks'\nset ylabel 'negative-valence "
      "count'\nset xrange [0.5:",
      data.negative_valence.size() + 0.5,
      "]\nset yrange [0:*]\n"
      "plot 'negative-valence.dat' using 1:3:4 with yerrorlines lw 2 pt 7 "
      "title 'EL, d = 10'\n"
      "set output 'fig2-rl-foraging.png'\n"
      "set title 'RL agent: food eaten in 1000 ticks against the scope δ "
      "(mean ± sd of ",
      reps,
      " runs)'\n"
      "set xlabel 'scope δ (cells)'\nset ylabel 'food'\nset logscale x 2\n"
      "set yrange [0:100]\n"
      "set xrange [1.6:2600]\nset key below\n"
      "plot 'rl-foraging.dat' index 0 using 1:2:3 with yerrorlines lw 2 pt 7 "
      "title 'α = 0', '' index 1 using 1:2:3 with yerrorlines lw 2 pt 5 "
      "title 'α = 0.5'\n"
      "unset logscale x\n"
      "set output 'fig3-el-foraging.png'\n"
      "set title 'EL agent: food eaten in 1000 ticks against the depth d "
      "(mean ± sd of ",
      reps,
      " runs)'\n"
      "set xlabel 'depth d'\nset key below\nset xrange [1.5:20.5]\n"
      "plot 'el-foraging.dat' index 0 using 1:2:3 with yerrorlines lw 2 pt 7 "
      "title 'α = 0', '' index 1 using 1:2:3 with yerrorlines lw 2 pt 5 "
      "title 'α = 0.5'\n");
  for (auto [name, text] :
       {std::pair{"negative-valence.dat", nv_dat},
        std::pair{"rl-foraging.dat", food_dat(data.rl_food)},
        std::pair{"el-foraging.dat", food_dat(data.el_food)},
        std::pair{"figures.gp", script}}) {
    if (absl::Status s = WriteText(absl::StrCat(figures, "/", name), text);
        !s.ok()) {
      return s;
    }
  }
  if (gnuplot.empty()) return absl::FailedPreconditionError("no gnuplot given");
  return RunGnuplot(gnuplot, figures, "figures.gp");
}

// What the report's sections share.
struct ReportContext {
  const std::vector<Sweep>& seed_sets;
  const ReportOptions& options;
  const PaperData& data;            // seed set 1's
  const v1::SessionConfig& config;  // a trial's, resolved
  const world::Maze& maze;
  const absl::Status& plotted;  // why the figures are missing, if they are

  const Sweep& sweep() const { return seed_sets.front(); }
  // The figure's image, or why it was not drawn.
  std::string Figure(const char* png, const char* alt) const {
    return plotted.ok()
               ? absl::StrCat("![", alt, "](figures/", png, ")\n\n")
               : absl::StrCat("*(figure not drawn: ", plotted.message(),
                              ")*\n\n");
  }
};

std::string ChoicesLine(const Setting& s) {
  return absl::StrFormat(
      "- Modelling choices (docs/paper.md): maze `%s`; EL proclivity `%s`, "
      "EL depth counts `%s`; RL ties `%s`, RL scope `%s`%s.\n",
      s.maze, sweep::v1::ElProclivity_Name(s.proclivity),
      sweep::v1::ElDepthCounts_Name(s.depth_counts),
      sweep::v1::RlTieOrder_Name(s.ties),
      sweep::v1::RlScopeMode_Name(s.scope_mode),
      s.change.empty() ? " (the defaults)"
                       : absl::StrCat(" (the defaults but ", s.change, ")"));
}

std::string HeaderSection(const ReportContext& r) {
  const auto& spec = r.sweep().spec;
  std::vector<std::string> seeds;
  for (const Sweep& s : r.seed_sets) {
    seeds.push_back(absl::StrCat(s.spec.base_seed()));
  }
  std::string md = absl::StrCat(
      "# Umwelt: the paper's experiments, reproduced\n\n",
      "Hadfi, *Investigating Enactive Learning for Autonomous Intelligent "
      "Agents*, §4–5, rerun with Umwelt's EL and RL agents as gRPC clients "
      "of an Umwelt server.\n\n",
      absl::StrFormat(
          "- Run: `%s`, finished %s UTC, %d trials in %.1f s on a machine "
          "with %d cores.\n",
          r.options.command_line,
          absl::FormatTime("%Y-%m-%d %H:%M", absl::Now(), absl::UTCTimeZone()),
          r.sweep().trials.size() * r.seed_sets.size(), r.options.wall_s,
          std::thread::hardware_concurrency()),
      ChoicesLine(r.options.setting),
      absl::StrFormat(
          "- %d seed sets (base seeds %s), each %d runs per setting (the "
          "paper: 15) of %d ticks; rows per window of %d ticks; every "
          "trial's seed is in its `trials.csv`. Figures and tables show seed "
          "set 1; each claim is tested on every set.\n",
          r.seed_sets.size(), absl::StrJoin(seeds, ", "), spec.repetitions(),
          spec.ticks(), spec.window()),
      "- Data: `seed-set-K/` holds each set's `spec.txtpb` (the sweep, every "
      "default filled in), `trials.csv` (one row per run) and `windows.csv` "
      "(one row per window); `figures/` the plotted data, the gnuplot script "
      "and the PNGs.\n");
  if (!r.options.sensitivity_link.empty()) {
    absl::StrAppend(&md, "- How each modelling choice moves each claim: [",
                    r.options.sensitivity_link, "](",
                    r.options.sensitivity_link, ").\n");
  }
  absl::StrAppend(&md, "\n");
  return md;
}

std::string MazeSection(const ReportContext& r) {
  const auto& c = r.config;
  return absl::StrCat(
      "## The maze\n\n",
      absl::StrFormat(
          "`%s`, %d columns × %d rows (drawn once from the paper's "
          "description and never tuned). `#` wall, `.` free, `S` the "
          "start, facing east; both agents start there. Food: %d units at "
          "tick 0 on random free cells, %d more every %d ticks; rewards of "
          "the RL agent: food %s, free %s, obstacle %s, turn %s.\n\n",
          c.maze().builtin(), r.maze.width(), r.maze.height(),
          c.food().initial(), c.food().batch(), c.food().period(),
          Num(c.rewards().food()), Num(c.rewards().free()),
          Num(c.rewards().obstacle()), Num(c.rewards().turn())),
      "```text\n", r.maze.ToText(), "```\n\n");
}

std::string NegativeValenceSection(const ReportContext& r) {
  std::string md = absl::StrCat(
      "## 1. Reduction in negative valence\n\n",
      "The EL agent with α = 0 and d = 10 (the paper writes δ = 10 here; "
      "for the EL agent that is its depth d): the number of enacted "
      "primitive interactions with a negative valence (bumps, turns) in each "
      "window of 100 ticks, mean and standard deviation across runs.\n\n",
      r.Figure("fig1-negative-valence.png", "negative valence per window"),
      "| window | ticks | mean | sd | min | max | bumps | turns "
      "|\n|---|---|---|---|---|---|---|---|\n");
  const auto& d = r.data;
  for (size_t k = 0; k < d.negative_valence.size(); ++k) {
    const Stats s = Summarize(d.negative_valence[k]);
    absl::StrAppend(
        &md,
        absl::StrFormat("| %d | %d–%d | %.1f | %.1f | %s | %s | %.1f | "
                        "%.1f |\n",
                        k + 1, k * 100, (k + 1) * 100 - 1, s.mean, s.sd,
                        Num(s.min), Num(s.max),
                        k < d.bumps.size() ? Summarize(d.bumps[k]).mean : 0,
                        k < d.turns.size() ? Summarize(d.turns[k]).mean : 0));
  }
  if (!d.negative_valence_bins.empty()) {
    absl::StrAppend(&md,
                    "\nThe first window in 10-tick bins (mean ± sd):\n\n| "
                    "ticks | negative valence |\n|---|---|\n");
    for (size_t b = 0; b < d.negative_valence_bins.size(); ++b) {
      absl::StrAppend(
          &md, absl::StrFormat("| %d–%d | %s |\n", b * 10, b * 10 + 9,
                               MeanSd(Summarize(d.negative_valence_bins[b]))));
    }
  }
  return md;
}

// A table of food by x (δ or d), α = 0 and α = 0.5 side by side.
std::string FoodTable(
    const std::map<std::pair<double, double>, std::vector<double>>& food,
    const char* x_name) {
  std::string out =
      absl::StrCat("| ", x_name,
                   " | α = 0: mean ± sd | min–max | α = 0.5: "
                   "mean ± sd | min–max |\n|---|---|---|---|---|\n");
  std::map<double, std::pair<Stats, Stats>> rows;
  for (const auto& [key, values] : food) {
    auto& row = rows[key.second];
    (key.first == 0 ? row.first : row.second) = Summarize(values);
  }
  for (const auto& [x, row] : rows) {
    auto cell = [](const Stats& s) {
      return s.n == 0 ? std::string(" | ")
                      : absl::StrFormat("%s | %s–%s", MeanSd(s), Num(s.min),
                                        Num(s.max));
    };
    absl::StrAppend(&out, "| ", Num(x), " | ", cell(row.first), " | ",
                    cell(row.second), " |\n");
  }
  return out;
}

std::string ForagingSections(const ReportContext& r) {
  // Batches come at the end of ticks t < ticks - 1 with (t + 1) % period
  // == 0 (session.proto): what the schedule asks for.
  const auto& food = r.config.food();
  const uint64_t scheduled =
      food.initial() +
      uint64_t{food.batch()} * ((r.sweep().spec.ticks() - 1) / food.period());
  std::string placed = absl::StrFormat(
      "The schedule asks for %d units of food in a run (%d at tick 0, %d "
      "every %d ticks); a batch places fewer when fewer cells are free of "
      "food and bodies.",
      scheduled, food.initial(), food.batch(), food.period());
  if (!r.data.food_placed.empty()) {
    const Stats p = Summarize(r.data.food_placed);
    absl::StrAppend(&placed,
                    absl::StrFormat(" Placed, as the server counted "
                                    "(`food_placed`): %s per run (%s–%s): "
                                    "the most an agent could eat.",
                                    MeanSd(p), Num(p.min), Num(p.max)));
  }
  return absl::StrCat(
      "\n## 2. Foraging of the RL agent\n\n",
      "Food eaten in 1000 ticks by the RL agent (value iteration over what it "
      "sees within its scope δ, γ = 0.9) for α ∈ {0, 0.5} and δ ∈ {2^1 … "
      "2^11}. ",
      placed, "\n\n",
      r.Figure("fig2-rl-foraging.png", "RL foraging against scope"),
      FoodTable(r.data.rl_food, "δ"), "\n## 3. Foraging of the EL agent\n\n",
      "Food eaten in 1000 ticks by the EL agent for α ∈ {0, 0.5} and d ∈ "
      "{2 … 20}. The enactive body is not told when it eats: the server "
      "counts it.\n\n",
      r.Figure("fig3-el-foraging.png", "EL foraging against depth"),
      FoodTable(r.data.el_food, "d"));
}

int HeldCount(const std::vector<Verdict>& claims) {
  int held = 0;
  for (const Verdict& v : claims) held += v.held() ? 1 : 0;
  return held;
}

std::string ClaimsSection(const std::vector<Verdict>& claims) {
  const size_t sets = claims.empty() ? 0 : claims.front().per_set.size();
  std::string md = absl::StrCat(
      "\n## 4. The paper's claims\n\n",
      absl::StrFormat(
          "%d of %d held. Each criterion was fixed before the runs and is the "
          "same for every run of `umwelt reproduce`; it is tested on each of "
          "the %d seed sets, and a claim holds when it holds in more than "
          "half. SE is the standard error of a mean (sd / √n), figures are "
          "mean ± sd of seed set 1.\n\n",
          HeldCount(claims), claims.size(), sets),
      "| # | claim | criterion | measured (seed set 1) | verdict "
      "|\n|---|---|---|---|---|\n");
  for (size_t i = 0; i < claims.size(); ++i) {
    const Claim& c = claims[i].first();
    absl::StrAppend(&md, "| ", i + 1, " | ", c.claim, " | ", c.criterion, " | ",
                    c.measured, " | **", HeldIn(claims[i]), "** |\n");
  }
  return md;
}

std::string NotesSection(const ReportContext& r) {
  return absl::StrCat(
      "\n## Notes\n\n",
      "- Nothing was tuned to make a claim hold: the maze, the valences "
      "(+10, −1, −0.3, −0.3), the rewards (+5, +0.04, −9) and the agents are "
      "the paper's settings as `docs/paper.md` reads them, its defaults for "
      "what the paper leaves open are chosen by the paper's words there, and "
      "the criteria above are fixed in `experiments/report.cc`.\n",
      "- The paper's set-up says 8 × 10 and its results speak of an "
      "8 × 20 maze that δ ≃ 20 covers; `paper-8x20` is the second drawing "
      "(`umwelt reproduce --sensitivity` runs both). A scope covers this "
      "maze from δ = ",
      absl::StrFormat("%.1f", r.data.maze_diagonal), " (its diagonal).\n",
      "- `negative_valence` counts the enacted primitive interactions with a "
      "negative valence under the EL valences, for both agents alike; the "
      "RL agent's figures use the same table.\n",
      "- The RL agent's Q-learning variant (`rl_algorithm: "
      "RL_ALGORITHM_Q`, learning within its scope) is not part of this "
      "report; sweep it with `umwelt sweep`.\n");
}

}  // namespace

absl::StatusOr<ReportOutcome> WriteReport(const std::vector<Sweep>& seed_sets,
                                          const ReportOptions& options) {
  if (seed_sets.empty()) {
    return absl::InvalidArgumentError("a report needs at least one seed set");
  }
  std::vector<PaperData> data;
  for (size_t k = 0; k < seed_sets.size(); ++k) {
    auto d = ReadPaperData(SeedSetDir(options.dir, static_cast<int>(k) + 1),
                           seed_sets[k]);
    if (!d.ok()) return d.status();
    data.push_back(*std::move(d));
  }
  ReportOutcome outcome;
  outcome.claims = EvaluateSeedSets(data);
  const Sweep& sweep = seed_sets.front();
  const std::string figures = options.dir + "/figures";
  mkdir(figures.c_str(), 0755);
  const absl::Status plotted =
      WriteFigures(sweep, data.front(), figures, options.gnuplot);
  if (plotted.ok()) {
    for (const char* png : {"fig1-negative-valence.png", "fig2-rl-foraging.png",
                            "fig3-el-foraging.png"}) {
      outcome.figures.push_back(absl::StrCat(figures, "/", png));
    }
  }

  auto resolved = wire::Resolve(TrialSession(sweep.spec, sweep.trials.front()),
                                wire::Limits(), 1);
  if (!resolved.ok()) return resolved.status();
  const ReportContext r{
      seed_sets, options, data.front(), resolved->config, *resolved->world.maze,
      plotted};
  const std::string md = absl::StrCat(
      HeaderSection(r), MazeSection(r), NegativeValenceSection(r),
      ForagingSections(r), ClaimsSection(outcome.claims), NotesSection(r));
  outcome.report_path = options.dir + "/REPORT.md";
  if (absl::Status s = WriteText(outcome.report_path, md); !s.ok()) return s;
  if (!plotted.ok() && !options.gnuplot.empty()) return plotted;
  return outcome;
}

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
  if (absl::Status s = WriteText(path, md); !s.ok()) return s;
  return path;
}

}  // namespace umwelt::experiments
