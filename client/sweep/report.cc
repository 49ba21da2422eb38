#include "client/sweep/report.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "server/wire/config.h"

extern char** environ;

namespace umwelt::sweep {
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

Claim Missing(std::string claim, std::string criterion) {
  return {std::move(claim), std::move(criterion),
          "not measured: the results lack the runs it needs", false};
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
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  posix_spawn_file_actions_addopen(&actions, 2, "gnuplot.log",
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  std::string program = gnuplot, arg = script;
  char* argv[] = {program.data(), arg.data(), nullptr};
  pid_t pid = 0;
  const int err =
      posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot run ", gnuplot, ": ", std::strerror(err),
                     " (deploy/install-deps.sh installs gnuplot)"));
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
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

v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed) {
  v1::SweepSpec spec;
  spec.set_name("the paper's experiments (section 5)");
  spec.set_repetitions(reps);
  spec.set_base_seed(base_seed);
  spec.set_ticks(1000);
  spec.set_window(100);
  spec.mutable_maze()->set_builtin("paper-8x10");

  auto* nv = spec.add_arms();
  nv->set_agent(v1::AGENT_KIND_EL);
  nv->set_label(kNegativeValenceArm);
  nv->mutable_alpha()->add_values(0);
  nv->mutable_depth()->add_values(10);

  auto* rl = spec.add_arms();
  rl->set_agent(v1::AGENT_KIND_RL);
  rl->set_label(kRlForagingArm);
  rl->mutable_alpha()->add_values(0);
  rl->mutable_alpha()->add_values(0.5);
  rl->mutable_scope()->mutable_powers_of_two()->set_from_exponent(1);
  rl->mutable_scope()->mutable_powers_of_two()->set_to_exponent(11);

  auto* el = spec.add_arms();
  el->set_agent(v1::AGENT_KIND_EL);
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

std::vector<Claim> EvaluateClaims(const PaperData& data) {
  std::vector<Claim> claims;
  const auto& nv = data.negative_valence;

  // 1, 2: negative valence falls, and stabilises.
  {
    const std::string c1 =
        "The EL agent's negative-valence count falls over time (§5.A)";
    const std::string k1 =
        "mean of the last window below the first's by more than 2 standard "
        "errors of the difference";
    const std::string c2 =
        "…and stabilises: its spread across runs shrinks (§5.A, \"the "
        "reduction of variance reflects a stabilisation\")";
    const std::string k2 =
        "standard deviation across runs lower in the last window than in "
        "the first";
    if (nv.size() < 2 || nv.front().empty() || nv.back().empty()) {
      claims.push_back(Missing(c1, k1));
      claims.push_back(Missing(c2, k2));
    } else {
      const Stats first = Summarize(nv.front()), last = Summarize(nv.back());
      claims.push_back(
          {c1, k1,
           absl::StrFormat("window 1: %s, window %d: %s (difference %.1f, 2 "
                           "SE %.1f; %d runs)",
                           MeanSd(first), nv.size(), MeanSd(last),
                           first.mean - last.mean, TwoSe(first, last), first.n),
           Beats(first, last)});
      claims.push_back(
          {c2, k2,
           absl::StrFormat("sd %.1f in window 1, %.1f in window %d", first.sd,
                           last.sd, nv.size()),
           last.sd < first.sd});
    }
  }

  // 3: exploration helps the RL agent when its scope is small.
  {
    const std::string c =
        "Exploration (α = 0.5) improves the RL agent's gain when its scope is "
        "small (§5.B: \"scope [2-10]\")";
    const std::string k =
        "at each δ ∈ {2, 4, 8}: mean food with α = 0.5 above α = 0 by more "
        "than 2 SE";
    std::vector<std::string> parts;
    bool held = true, complete = true;
    for (double scope : {2.0, 4.0, 8.0}) {
      const auto* a0 = Find(data.rl_food, 0, scope);
      const auto* a5 = Find(data.rl_food, 0.5, scope);
      if (a0 == nullptr || a5 == nullptr) {
        complete = false;
        break;
      }
      const Stats s0 = Summarize(*a0), s5 = Summarize(*a5);
      held = held && Beats(s5, s0);
      parts.push_back(absl::StrFormat("δ = %s: %s vs %s", Num(scope),
                                      MeanSd(s5), MeanSd(s0)));
    }
    claims.push_back(complete ? Claim{c, k,
                                      absl::StrCat(absl::StrJoin(parts, "; "),
                                                   " (α = 0.5 vs α = 0)"),
                                      held}
                              : Missing(c, k));
  }

  // 4: with a scope that covers the maze, the gain comes from exploitation.
  {
    const std::string c =
        "When the scope covers the whole maze, the RL agent's gain is driven "
        "by exploitation (§5.B)";
    const std::string k = absl::StrFormat(
        "at every δ ≥ the maze's diagonal (%.1f cells): mean food with α = 0 "
        "above α = 0.5 by more than 2 SE",
        data.maze_diagonal);
    std::vector<std::string> parts;
    bool held = true;
    int points = 0;
    for (const auto& [key, values] : data.rl_food) {
      if (key.first != 0 || key.second < data.maze_diagonal) continue;
      const auto* a5 = Find(data.rl_food, 0.5, key.second);
      if (a5 == nullptr) continue;
      const Stats s0 = Summarize(values), s5 = Summarize(*a5);
      held = held && Beats(s0, s5);
      ++points;
      parts.push_back(absl::StrFormat("δ = %s: %s vs %s", Num(key.second),
                                      MeanSd(s0), MeanSd(s5)));
    }
    claims.push_back(points > 0 ? Claim{c, k,
                                        absl::StrCat(absl::StrJoin(parts, "; "),
                                                     " (α = 0 vs α = 0.5)"),
                                        held}
                                : Missing(c, k));
  }

  // 5: EL at d = 2 gathers more than RL at δ = 2.
  {
    const std::string c =
        "The EL agent at d = 2 gathers more food than the RL agent at δ = 2 "
        "(§5.B: \"[50,60] compared to … 20\")";
    const std::string k =
        "α = 0: mean food of EL d = 2 above RL δ = 2 by more than 2 SE";
    const auto* el = Find(data.el_food, 0, 2);
    const auto* rl = Find(data.rl_food, 0, 2);
    if (el == nullptr || rl == nullptr) {
      claims.push_back(Missing(c, k));
    } else {
      const Stats se = Summarize(*el), sr = Summarize(*rl);
      std::string measured =
          absl::StrFormat("EL d = 2: %s; RL δ = 2: %s", MeanSd(se), MeanSd(sr));
      const auto* el5 = Find(data.el_food, 0.5, 2);
      const auto* rl5 = Find(data.rl_food, 0.5, 2);
      if (el5 != nullptr && rl5 != nullptr) {
        absl::StrAppend(
            &measured,
            absl::StrFormat(" (with α = 0.5: EL %s, RL %s)",
                            MeanSd(Summarize(*el5)), MeanSd(Summarize(*rl5))));
      }
      claims.push_back({c, k, measured, Beats(se, sr)});
    }
  }

  // 6: EL's gain falls as d grows, at α = 0.
  {
    const std::string c =
        "The EL agent's gain falls as d grows, at α = 0 (§5.B)";
    const std::string k =
        "least-squares slope of food against d over every α = 0 run below 0 "
        "by more than 2 standard errors of the slope";
    std::vector<std::pair<double, double>> points;
    for (const auto& [key, values] : data.el_food) {
      if (key.first != 0) continue;
      for (double v : values) points.push_back({key.second, v});
    }
    const auto* d2 = Find(data.el_food, 0, 2);
    const auto* d20 = Find(data.el_food, 0, 20);
    if (points.size() < 3 || d2 == nullptr || d20 == nullptr) {
      claims.push_back(Missing(c, k));
    } else {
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
      claims.push_back(
          {c, k,
           absl::StrFormat("slope %.2f food per unit of d (SE %.2f); d = 2: "
                           "%s, d = 20: %s",
                           slope, se, MeanSd(Summarize(*d2)),
                           MeanSd(Summarize(*d20))),
           slope < 0 && -slope > 2 * se});
    }
  }

  // 7: α = 0.5 helps the EL agent at large d.
  {
    const std::string c =
        "Exploration (α = 0.5) yields more gain for the EL agent at high d "
        "(§5.B)";
    const std::string k =
        "runs with d ≥ 10 pooled: mean food with α = 0.5 above α = 0 by more "
        "than 2 SE";
    const auto a0 = Pool(data.el_food, 0, 10), a5 = Pool(data.el_food, 0.5, 10);
    if (a0.empty() || a5.empty()) {
      claims.push_back(Missing(c, k));
    } else {
      const Stats s0 = Summarize(a0), s5 = Summarize(a5);
      claims.push_back({c, k,
                        absl::StrFormat("α = 0.5: %s; α = 0: %s (%d runs each)",
                                        MeanSd(s5), MeanSd(s0), s0.n),
                        Beats(s5, s0)});
    }
  }
  return claims;
}

absl::StatusOr<ReportOutcome> WriteReport(const Sweep& sweep,
                                          const ReportOptions& options) {
  auto data = ReadPaperData(options.dir, sweep);
  if (!data.ok()) return data.status();
  ReportOutcome outcome;
  outcome.claims = EvaluateClaims(*data);
  const std::string figures = options.dir + "/figures";
  mkdir(figures.c_str(), 0755);

  // Data files and the gnuplot script.
  std::string nv_dat = "# window tick_begin mean sd n\n";
  for (size_t k = 0; k < data->negative_valence.size(); ++k) {
    const Stats s = Summarize(data->negative_valence[k]);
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
      data->negative_valence.size() + 0.5,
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
        std::pair{"rl-foraging.dat", food_dat(data->rl_food)},
        std::pair{"el-foraging.dat", food_dat(data->el_food)},
        std::pair{"figures.gp", script}}) {
    if (absl::Status s = WriteText(absl::StrCat(figures, "/", name), text);
        !s.ok()) {
      return s;
    }
  }
  absl::Status plotted = absl::FailedPreconditionError("no gnuplot given");
  if (!options.gnuplot.empty()) {
    plotted = RunGnuplot(options.gnuplot, figures, "figures.gp");
  }
  if (plotted.ok()) {
    for (const char* png : {"fig1-negative-valence.png", "fig2-rl-foraging.png",
                            "fig3-el-foraging.png"}) {
      outcome.figures.push_back(absl::StrCat(figures, "/", png));
    }
  }

  // The report.
  auto resolved = wire::Resolve(TrialSession(sweep.spec, sweep.trials.front()),
                                wire::Limits(), 1);
  if (!resolved.ok()) return resolved.status();
  const auto& config = resolved->config;
  const auto& maze = *resolved->world.maze;
  std::string md;
  absl::StrAppend(
      &md, "# Umwelt: the paper's experiments, reproduced\n\n",
      "Hadfi, *Enactive learning vs reinforcement learning in a foraging "
      "task* (`shared/seed`), §4–5, rerun with Umwelt's EL and RL agents as "
      "gRPC clients of an Umwelt server.\n\n",
      absl::StrFormat(
          "- Run: `%s`, finished %s UTC, %d trials in %.1f s on a machine "
          "with %d cores.\n",
          options.command_line,
          absl::FormatTime("%Y-%m-%d %H:%M", absl::Now(), absl::UTCTimeZone()),
          sweep.trials.size(), options.wall_s,
          std::thread::hardware_concurrency()),
      absl::StrFormat(
          "- %d runs per setting (the paper: 15), %d ticks each, windows of "
          "%d ticks, base seed %d; every trial's seed is in `trials.csv`.\n",
          reps, sweep.spec.ticks(), sweep.spec.window(),
          sweep.spec.base_seed()),
      "- Data: `spec.txtpb` (the sweep, every default filled in), "
      "`trials.csv` (one row per run), `windows.csv` (one row per window), "
      "`figures/` (the plotted data, the gnuplot script, the PNGs).\n\n");

  absl::StrAppend(
      &md, "## The maze\n\n",
      absl::StrFormat(
          "`%s`, %d columns × %d rows (the paper's 8 × 10, drawn once from "
          "its description and never tuned). `#` wall, `.` free, `S` the "
          "start, facing east; both agents start there. Food: %d units at "
          "tick 0 on random free cells, %d more every %d ticks; rewards of "
          "the RL agent: food %s, free %s, obstacle %s.\n\n",
          config.maze().builtin(), maze.width(), maze.height(),
          config.food().initial(), config.food().batch(),
          config.food().period(), Num(config.rewards().food()),
          Num(config.rewards().free()), Num(config.rewards().obstacle())),
      "```text\n", maze.ToText(), "```\n\n");

  // Batches come at the end of ticks t < ticks - 1 with (t + 1) % period
  // == 0 (session.proto): the most any agent can eat.
  const uint64_t food_placed =
      config.food().initial() +
      uint64_t{config.food().batch()} *
          ((sweep.spec.ticks() - 1) / config.food().period());
  const std::string placed = absl::StrFormat(
      "%d units of food are placed in a run (%d at tick 0, %d every %d "
      "ticks): the most an agent can eat.",
      food_placed, config.food().initial(), config.food().batch(),
      config.food().period());
  auto figure = [&](const char* png, const char* alt) {
    return plotted.ok()
               ? absl::StrCat("![", alt, "](figures/", png, ")\n\n")
               : absl::StrCat("*(figure not drawn: ", plotted.message(),
                              ")*\n\n");
  };

  absl::StrAppend(
      &md, "## 1. Reduction in negative valence\n\n",
      "The EL agent with α = 0 and d = 10 (the paper writes δ = 10 here; "
      "for the EL agent that is its depth d): the number of enacted "
      "primitive interactions with a negative valence (bumps, turns) in each "
      "window of 100 ticks, mean and standard deviation across runs.\n\n",
      figure("fig1-negative-valence.png", "negative valence per window"),
      "| window | ticks | mean | sd | min | max "
      "|\n|---|---|---|---|---|---|\n");
  for (size_t k = 0; k < data->negative_valence.size(); ++k) {
    const Stats s = Summarize(data->negative_valence[k]);
    absl::StrAppend(
        &md, absl::StrFormat("| %d | %d–%d | %.1f | %.1f | %s | %s |\n", k + 1,
                             k * sweep.spec.window(),
                             (k + 1) * sweep.spec.window() - 1, s.mean, s.sd,
                             Num(s.min), Num(s.max)));
  }
  auto food_table = [&](const auto& food, const char* x_name) {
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
  };
  absl::StrAppend(
      &md, "\n## 2. Foraging of the RL agent\n\n",
      "Food eaten in 1000 ticks by the RL agent (value iteration over what it "
      "sees within its scope δ, γ = 0.9) for α ∈ {0, 0.5} and δ ∈ {2^1 … "
      "2^11}. ",
      placed, "\n\n",
      figure("fig2-rl-foraging.png", "RL foraging against scope"),
      food_table(data->rl_food, "δ"));
  absl::StrAppend(
      &md, "\n## 3. Foraging of the EL agent\n\n",
      "Food eaten in 1000 ticks by the EL agent for α ∈ {0, 0.5} and d ∈ "
      "{2 … 20}. The enactive body is not told when it eats: the server "
      "counts it.\n\n",
      figure("fig3-el-foraging.png", "EL foraging against depth"),
      food_table(data->el_food, "d"));

  int held = 0;
  for (const Claim& c : outcome.claims) held += c.held ? 1 : 0;
  absl::StrAppend(
      &md, "\n## 4. The paper's claims\n\n",
      absl::StrFormat(
          "%d of %d held. Each criterion was fixed before the runs and is the "
          "same for every run of `umwelt reproduce`; SE is the standard error "
          "of a mean (sd / √n), figures are mean ± sd.\n\n",
          held, outcome.claims.size()),
      "| # | claim | criterion | measured | verdict "
      "|\n|---|---|---|---|---|\n");
  for (size_t i = 0; i < outcome.claims.size(); ++i) {
    const Claim& c = outcome.claims[i];
    absl::StrAppend(&md, "| ", i + 1, " | ", c.claim, " | ", c.criterion, " | ",
                    c.measured, " | **", c.held ? "held" : "not held",
                    "** |\n");
  }
  absl::StrAppend(
      &md, "\n## Notes\n\n",
      "- Nothing was tuned to make a claim hold: the maze, the valences "
      "(+10, −1, −0.3, −0.3), the rewards (+5, +0.04, −9) and the agents are "
      "the paper's settings as DESIGN.md reads them, and the criteria above "
      "are fixed in `client/sweep/report.cc`.\n",
      "- The paper's text speaks of an 8 × 20 maze in one place and of "
      "δ ≃ 20 covering it; its environment section says 8 × 10, which is "
      "what is used here. A scope covers this maze from δ = ",
      absl::StrFormat("%.1f", data->maze_diagonal), " (its diagonal).\n",
      "- `negative_valence` counts the enacted primitive interactions with a "
      "negative valence under the EL valences, for both agents alike; the "
      "RL agent's figures use the same table.\n",
      "- The RL agent's Q-learning variant (`rl_algorithm: "
      "RL_ALGORITHM_Q`) is not part of this report; sweep it with `umwelt "
      "sweep`.\n");

  outcome.report_path = options.dir + "/REPORT.md";
  if (absl::Status s = WriteText(outcome.report_path, md); !s.ok()) return s;
  if (!plotted.ok() && !options.gnuplot.empty()) return plotted;
  return outcome;
}

}  // namespace umwelt::sweep
