#include "experiments/report.h"

#include <sys/stat.h>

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

sweep::v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed) {
  sweep::v1::SweepSpec spec;
  spec.set_name("the paper's experiments (section 5)");
  spec.set_repetitions(reps);
  spec.set_base_seed(base_seed);
  spec.set_ticks(1000);
  spec.set_window(100);
  spec.mutable_maze()->set_builtin("paper-8x10");

  auto* nv = spec.add_arms();
  nv->set_agent(sweep::v1::AGENT_KIND_EL);
  nv->set_label(kNegativeValenceArm);
  nv->mutable_alpha()->add_values(0);
  nv->mutable_depth()->add_values(10);

  auto* rl = spec.add_arms();
  rl->set_agent(sweep::v1::AGENT_KIND_RL);
  rl->set_label(kRlForagingArm);
  rl->mutable_alpha()->add_values(0);
  rl->mutable_alpha()->add_values(0.5);
  rl->mutable_scope()->mutable_powers_of_two()->set_from_exponent(1);
  rl->mutable_scope()->mutable_powers_of_two()->set_to_exponent(11);

  auto* el = spec.add_arms();
  el->set_agent(sweep::v1::AGENT_KIND_EL);
  el->set_label(kElForagingArm);
  el->mutable_alpha()->add_values(0);
  el->mutable_alpha()->add_values(0.5);
  auto* range = el->mutable_depth()->add_ranges();
  range->set_start(2);
  range->set_step(1);
  range->set_end(20);
  return spec;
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
            c_scope = trials->Column("scope"), c_food = trials->Column("food");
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
    if (!el && !rl) continue;
    if (!absl::SimpleAtod(row[el ? c_depth : c_scope], &x)) {
      return absl::InvalidArgumentError(absl::StrCat(dir, "/trials.csv: trial ",
                                                     trial, " has no ",
                                                     el ? "depth" : "scope"));
    }
    (el ? data.el_food : data.rl_food)[{alpha, x}].push_back(food);
  }
  const int w_trial = windows->Column("trial"),
            w_window = windows->Column("window"),
            w_nv = windows->Column("negative_valence");
  for (const auto& row : windows->rows) {
    uint64_t trial = 0, window = 0;
    double nv = 0;
    if (!absl::SimpleAtoi(row[w_trial], &trial) ||
        !absl::SimpleAtoi(row[w_window], &window) ||
        !absl::SimpleAtod(row[w_nv], &nv) || window > 1'000'000) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir, "/windows.csv: a row of trial ", row[w_trial],
                       " has a field that is not a number"));
    }
    auto it = arm_of.find(trial);
    if (it == arm_of.end() || it->second != kNegativeValenceArm) continue;
    if (data.negative_valence.size() <= window) {
      data.negative_valence.resize(window + 1);
    }
    data.negative_valence[window].push_back(nv);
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
struct Verdict {
  std::string measured;
  bool held = false;
};
using Evaluation = std::optional<Verdict>;

// A claim of the paper: its words, the criterion fixed in advance (text,
// or made from the data where it names a figure of the maze), and the
// test.
struct ClaimTest {
  const char* claim;
  const char* criterion;
  Evaluation (*evaluate)(const PaperData& data);
  std::string (*criterion_of)(const PaperData& data) = nullptr;
};

Evaluation NegativeValenceFalls(const PaperData& data) {
  const auto& nv = data.negative_valence;
  if (nv.size() < 2 || nv.front().empty() || nv.back().empty()) {
    return std::nullopt;
  }
  const Stats first = Summarize(nv.front()), last = Summarize(nv.back());
  return Verdict{
      absl::StrFormat(
          "window 1: %s, window %d: %s (difference %.1f, 2 SE %.1f; %d runs)",
          MeanSd(first), nv.size(), MeanSd(last), first.mean - last.mean,
          TwoSe(first, last), first.n),
      Beats(first, last)};
}

Evaluation NegativeValenceStabilises(const PaperData& data) {
  const auto& nv = data.negative_valence;
  if (nv.size() < 2 || nv.front().empty() || nv.back().empty()) {
    return std::nullopt;
  }
  const Stats first = Summarize(nv.front()), last = Summarize(nv.back());
  return Verdict{absl::StrFormat("sd %.1f in window 1, %.1f in window %d",
                                 first.sd, last.sd, nv.size()),
                 last.sd < first.sd};
}

Evaluation RlExplorationHelpsAtSmallScope(const PaperData& data) {
  std::vector<std::string> parts;
  bool held = true;
  for (double scope : {2.0, 4.0, 8.0}) {
    const auto* a0 = Find(data.rl_food, 0, scope);
    const auto* a5 = Find(data.rl_food, 0.5, scope);
    if (a0 == nullptr || a5 == nullptr) return std::nullopt;
    const Stats s0 = Summarize(*a0), s5 = Summarize(*a5);
    held = held && Beats(s5, s0);
    parts.push_back(absl::StrFormat("δ = %s: %s vs %s", Num(scope), MeanSd(s5),
                                    MeanSd(s0)));
  }
  return Verdict{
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
  return Verdict{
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
  return Verdict{measured, Beats(se, sr)};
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
  return Verdict{absl::StrFormat("slope %.2f food per unit of d (SE %.2f); "
                                 "d = 2: %s, d = 20: %s",
                                 slope, se, MeanSd(Summarize(*d2)),
                                 MeanSd(Summarize(*d20))),
                 slope < 0 && -slope > 2 * se};
}

Evaluation ElExplorationHelpsAtHighDepth(const PaperData& data) {
  const auto a0 = Pool(data.el_food, 0, 10), a5 = Pool(data.el_food, 0.5, 10);
  if (a0.empty() || a5.empty()) return std::nullopt;
  const Stats s0 = Summarize(a0), s5 = Summarize(a5);
  return Verdict{absl::StrFormat("α = 0.5: %s; α = 0: %s (%d runs each)",
                                 MeanSd(s5), MeanSd(s0), s0.n),
                 Beats(s5, s0)};
}

const ClaimTest kClaims[] = {
    {"The EL agent's negative-valence count falls over time (§5.A)",
     "mean of the last window below the first's by more than 2 "
     "standard errors of the difference",
     NegativeValenceFalls},
    {"…and stabilises: its spread across runs shrinks (§5.A, \"the "
     "reduction of variance reflects a stabilisation\")",
     "standard deviation across runs lower in the last window than in "
     "the first",
     NegativeValenceStabilises},
    {"Exploration (α = 0.5) improves the RL agent's gain when its scope is "
     "small (§5.B: \"scope [2-10]\")",
     "at each δ ∈ {2, 4, 8}: mean food with α = 0.5 above α = 0 by "
     "more than 2 SE",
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

namespace {

// The data files of the three figures and the gnuplot script that draws
// them, in `figures`; then gnuplot, when one is given.
absl::Status WriteFigures(const Sweep& sweep, const PaperData& data,
                          const std::string& figures,
                          const std::string& gnuplot) {
  std::string nv_dat = "# window tick_begin mean sd n\n";
  for (size_t k = 0; k < data.negative_valence.size(); ++k) {
    const Stats s = Summarize(data.negative_valence[k]);
    absl::StrAppend(&nv_dat, k + 1, " ", k * sweep.spec.window(), " ",
                    Num(s.mean), " ", Num(s.sd), " ", s.n, "\n");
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
  const Sweep& sweep;
  const ReportOptions& options;
  const PaperData& data;
  const v1::SessionConfig& config;  // a trial's, resolved
  const world::Maze& maze;
  const absl::Status& plotted;  // why the figures are missing, if they are

  // The figure's image, or why it was not drawn.
  std::string Figure(const char* png, const char* alt) const {
    return plotted.ok()
               ? absl::StrCat("![", alt, "](figures/", png, ")\n\n")
               : absl::StrCat("*(figure not drawn: ", plotted.message(),
                              ")*\n\n");
  }
};

std::string HeaderSection(const ReportContext& r) {
  const auto& spec = r.sweep.spec;
  return absl::StrCat(
      "# Umwelt: the paper's experiments, reproduced\n\n",
      "Hadfi, *Investigating Enactive Learning for Autonomous Intelligent "
      "Agents*, §4–5, rerun with Umwelt's EL and RL agents as gRPC clients "
      "of an Umwelt server.\n\n",
      absl::StrFormat(
          "- Run: `%s`, finished %s UTC, %d trials in %.1f s on a machine "
          "with %d cores.\n",
          r.options.command_line,
          absl::FormatTime("%Y-%m-%d %H:%M", absl::Now(), absl::UTCTimeZone()),
          r.sweep.trials.size(), r.options.wall_s,
          std::thread::hardware_concurrency()),
      absl::StrFormat(
          "- %d runs per setting (the paper: 15), %d ticks each, windows of "
          "%d ticks, base seed %d; every trial's seed is in `trials.csv`.\n",
          spec.repetitions(), spec.ticks(), spec.window(), spec.base_seed()),
      "- Data: `spec.txtpb` (the sweep, every default filled in), "
      "`trials.csv` (one row per run), `windows.csv` (one row per window), "
      "`figures/` (the plotted data, the gnuplot script, the PNGs).\n\n");
}

std::string MazeSection(const ReportContext& r) {
  const auto& c = r.config;
  return absl::StrCat(
      "## The maze\n\n",
      absl::StrFormat(
          "`%s`, %d columns × %d rows (the paper's 8 × 10, drawn once from "
          "its description and never tuned). `#` wall, `.` free, `S` the "
          "start, facing east; both agents start there. Food: %d units at "
          "tick 0 on random free cells, %d more every %d ticks; rewards of "
          "the RL agent: food %s, free %s, obstacle %s.\n\n",
          c.maze().builtin(), r.maze.width(), r.maze.height(),
          c.food().initial(), c.food().batch(), c.food().period(),
          Num(c.rewards().food()), Num(c.rewards().free()),
          Num(c.rewards().obstacle())),
      "```text\n", r.maze.ToText(), "```\n\n");
}

std::string NegativeValenceSection(const ReportContext& r) {
  const uint32_t window = r.sweep.spec.window();
  std::string md = absl::StrCat(
      "## 1. Reduction in negative valence\n\n",
      "The EL agent with α = 0 and d = 10 (the paper writes δ = 10 here; "
      "for the EL agent that is its depth d): the number of enacted "
      "primitive interactions with a negative valence (bumps, turns) in each "
      "window of 100 ticks, mean and standard deviation across runs.\n\n",
      r.Figure("fig1-negative-valence.png", "negative valence per window"),
      "| window | ticks | mean | sd | min | max "
      "|\n|---|---|---|---|---|---|\n");
  for (size_t k = 0; k < r.data.negative_valence.size(); ++k) {
    const Stats s = Summarize(r.data.negative_valence[k]);
    absl::StrAppend(
        &md, absl::StrFormat("| %d | %d–%d | %.1f | %.1f | %s | "
                             "%s |\n",
                             k + 1, k * window, (k + 1) * window - 1, s.mean,
                             s.sd, Num(s.min), Num(s.max)));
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
  // == 0 (session.proto): the most any agent can eat.
  const auto& food = r.config.food();
  const uint64_t food_placed =
      food.initial() +
      uint64_t{food.batch()} * ((r.sweep.spec.ticks() - 1) / food.period());
  const std::string placed = absl::StrFormat(
      "%d units of food are placed in a run (%d at tick 0, %d every %d "
      "ticks): the most an agent can eat.",
      food_placed, food.initial(), food.batch(), food.period());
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

std::string ClaimsSection(const std::vector<Claim>& claims) {
  int held = 0;
  for (const Claim& c : claims) held += c.held ? 1 : 0;
  std::string md = absl::StrCat(
      "\n## 4. The paper's claims\n\n",
      absl::StrFormat(
          "%d of %d held. Each criterion was fixed before the runs and is the "
          "same for every run of `umwelt reproduce`; SE is the standard error "
          "of a mean (sd / √n), figures are mean ± sd.\n\n",
          held, claims.size()),
      "| # | claim | criterion | measured | verdict "
      "|\n|---|---|---|---|---|\n");
  for (size_t i = 0; i < claims.size(); ++i) {
    const Claim& c = claims[i];
    absl::StrAppend(&md, "| ", i + 1, " | ", c.claim, " | ", c.criterion, " | ",
                    c.measured, " | **", c.held ? "held" : "not held",
                    "** |\n");
  }
  return md;
}

std::string NotesSection(const ReportContext& r) {
  return absl::StrCat(
      "\n## Notes\n\n",
      "- Nothing was tuned to make a claim hold: the maze, the valences "
      "(+10, −1, −0.3, −0.3), the rewards (+5, +0.04, −9) and the agents are "
      "the paper's settings as `docs/paper.md` reads them, and the criteria "
      "above are fixed in `experiments/report.cc`.\n",
      "- The paper's text speaks of an 8 × 20 maze in one place and of "
      "δ ≃ 20 covering it; its environment section says 8 × 10, which is "
      "what is used here. A scope covers this maze from δ = ",
      absl::StrFormat("%.1f", r.data.maze_diagonal), " (its diagonal).\n",
      "- `negative_valence` counts the enacted primitive interactions with a "
      "negative valence under the EL valences, for both agents alike; the "
      "RL agent's figures use the same table.\n",
      "- The RL agent's Q-learning variant (`rl_algorithm: "
      "RL_ALGORITHM_Q`) is not part of this report; sweep it with `umwelt "
      "sweep`.\n");
}

}  // namespace

absl::StatusOr<ReportOutcome> WriteReport(const Sweep& sweep,
                                          const ReportOptions& options) {
  auto data = ReadPaperData(options.dir, sweep);
  if (!data.ok()) return data.status();
  ReportOutcome outcome;
  outcome.claims = EvaluateClaims(*data);
  const std::string figures = options.dir + "/figures";
  mkdir(figures.c_str(), 0755);
  const absl::Status plotted =
      WriteFigures(sweep, *data, figures, options.gnuplot);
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
      sweep, options, *data, resolved->config, *resolved->world.maze, plotted};
  const std::string md = absl::StrCat(
      HeaderSection(r), MazeSection(r), NegativeValenceSection(r),
      ForagingSections(r), ClaimsSection(outcome.claims), NotesSection(r));
  outcome.report_path = options.dir + "/REPORT.md";
  if (absl::Status s = WriteText(outcome.report_path, md); !s.ok()) return s;
  if (!plotted.ok() && !options.gnuplot.empty()) return plotted;
  return outcome;
}

}  // namespace umwelt::experiments
