#include "experiments/report.h"

#include <sys/stat.h>

#include <map>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "experiments/figures.h"
#include "experiments/paper_data.h"
#include "experiments/results.h"
#include "experiments/spec_words.h"
#include "experiments/statistics.h"
#include "experiments/trap_stats.h"
#include "experiments/trap_traces.h"
#include "wire/config.h"

namespace umwelt::experiments {
namespace {

std::string Num(double v) { return FormatNumber(v); }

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
  std::string Figure(FigureId id) const {
    const FigureName& f = NameOf(id);
    return plotted.ok()
               ? absl::StrCat("![", f.alt, "](figures/", f.png, ")\n\n")
               : absl::StrCat("*(figure not drawn: ", plotted.message(),
                              ")*\n\n");
  }
  // The arm labelled `label` (every arm of PaperSpec is there).
  const sweep::v1::SweepArm& arm(const char* label) const {
    static const sweep::v1::SweepArm kNone;
    const sweep::v1::SweepArm* a = ArmNamed(sweep().spec, label);
    return a != nullptr ? *a : kNone;
  }
};

std::string ChoicesLine(const Setting& s) {
  return absl::StrFormat(
      "- Modelling choices (docs/paper.md): maze `%s`, food `%s`; EL "
      "proclivity `%s`, EL probability `%s`, EL depth counts `%s`; RL ties "
      "`%s`, RL scope `%s`%s.\n",
      s.maze, FoodReadingName(s.food),
      sweep::v1::ElProclivity_Name(s.proclivity),
      sweep::v1::ElProbability_Name(s.probability),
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
          "paper: %d) of %d ticks; rows per window of %d ticks; every "
          "trial's seed is in its `trials.csv`. Figures and tables show seed "
          "set 1; each claim is tested on every set.\n",
          r.seed_sets.size(), absl::StrJoin(seeds, ", "), spec.repetitions(),
          kPaperRepetitions, spec.ticks(), spec.window()),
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
  const sweep::v1::SweepArm& arm = r.arm(kNegativeValenceArm);
  const std::string depth = FirstValue(arm.depth());
  std::string md = absl::StrCat(
      "## 1. Reduction in negative valence\n\n",
      "The EL agent with α = ", FirstValue(arm.alpha()), " and d = ", depth,
      " (the paper writes δ = ", depth,
      " here; for the EL agent that is its depth d): the number of enacted "
      "primitive interactions with a negative valence (bumps, turns) in each "
      "window of ",
      kReportWindow, " ticks, mean and standard deviation across runs.\n\n",
      r.Figure(FigureId::kNegativeValence),
      "| window | ticks | mean | sd | min | max | bumps | turns "
      "|\n|---|---|---|---|---|---|---|---|\n");
  const auto& d = r.data;
  for (size_t k = 0; k < d.negative_valence.size(); ++k) {
    const SampleStats s = Summarize(d.negative_valence[k]);
    absl::StrAppend(
        &md,
        absl::StrFormat("| %d | %d–%d | %.1f | %.1f | %s | %s | %.1f | "
                        "%.1f |\n",
                        k + 1, k * kReportWindow, (k + 1) * kReportWindow - 1,
                        s.mean, s.sd, Num(s.min), Num(s.max),
                        k < d.bumps.size() ? Summarize(d.bumps[k]).mean : 0,
                        k < d.turns.size() ? Summarize(d.turns[k]).mean : 0));
  }
  if (!d.negative_valence_bins.empty()) {
    absl::StrAppend(&md, "\nThe first window in ", kReportBin,
                    "-tick bins (mean ± sd):\n\n| "
                    "ticks | negative valence |\n|---|---|\n");
    for (size_t b = 0; b < d.negative_valence_bins.size(); ++b) {
      absl::StrAppend(
          &md, absl::StrFormat("| %d–%d | %s |\n", b * kReportBin,
                               (b + 1) * kReportBin - 1,
                               MeanSd(Summarize(d.negative_valence_bins[b]))));
    }
  }
  return md;
}

// A table of food by x (δ or d), α = 0 and α = 0.5 side by side.
std::string FoodTable(const FoodByPoint& food, const char* x_name) {
  std::string out =
      absl::StrCat("| ", x_name,
                   " | α = 0: mean ± sd | min–max | α = 0.5: "
                   "mean ± sd | min–max |\n|---|---|---|---|---|\n");
  std::map<double, std::pair<SampleStats, SampleStats>> rows;
  for (const auto& [key, values] : food) {
    auto& row = rows[key.second];
    (key.first == 0 ? row.first : row.second) = Summarize(values);
  }
  for (const auto& [x, row] : rows) {
    auto cell = [](const SampleStats& s) {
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
    const SampleStats p = Summarize(r.data.food_placed);
    absl::StrAppend(&placed,
                    absl::StrFormat(" Placed, as the server counted "
                                    "(`food_placed`): %s per run (%s–%s): "
                                    "the most an agent could eat.",
                                    MeanSd(p), Num(p.min), Num(p.max)));
  }
  const sweep::v1::SweepArm& rl = r.arm(kRlForagingArm);
  const sweep::v1::SweepArm& el = r.arm(kElForagingArm);
  const uint64_t ticks = r.sweep().spec.ticks();
  return absl::StrCat(
      "\n## 2. Foraging of the RL agent\n\n", "Food eaten in ", ticks,
      " ticks by the RL agent (",
      rl.rl_algorithm() == sweep::v1::RL_ALGORITHM_Q ? "Q-learning within"
                                                     : "value iteration over",
      " what it sees within its scope δ, γ = ", Num(rl.gamma()), ") for α ∈ ",
      ValueSet(rl.alpha()), " and δ ∈ ", ValueSet(rl.scope()), ". ", placed,
      "\n\n", r.Figure(FigureId::kRlForaging), FoodTable(r.data.rl_food, "δ"),
      "\n## 3. Foraging of the EL agent\n\n", "Food eaten in ", ticks,
      " ticks by the EL agent for α ∈ ", ValueSet(el.alpha()), " and d ∈ ",
      ValueSet(el.depth()),
      ". The enactive body is not told when it eats: the server "
      "counts it.\n\n",
      r.Figure(FigureId::kElForaging), FoodTable(r.data.el_food, "d"));
}

}  // namespace

std::string TrapDefinition() {
  const TrapOptions o;
  return absl::StrFormat(
      "A run is trapped from the tick after which, for at least %d ticks and "
      "to its end, its body never steps again (*stuck*: it turns and bumps "
      "on one cell), moves among at most %d cells (*confined*), or repeats "
      "one cycle of at most %d enactions over more cells (*cycling*); the "
      "earliest such tick counts, and the kind is the state the run ends in "
      "(a body that walks among a few cells and then only turns is stuck, "
      "from the tick it entered them). The cells are replayed from the run's "
      "enactions "
      "(`enactions.csv`, one letter a tick: `S` a step, `b` a bump, `L` and "
      "`R` the turns).",
      o.min_ticks, o.max_cells, o.max_period);
}

namespace {

// Seed set 1's trapped and free run of one setting, as enaction traces.
std::string TracesPart(const ReportContext& r) {
  const std::string traces = TrapTracesSection(
      r.data.el_traps, SeedSetDir(r.options.dir, 1), r.options.dir + "/figures",
      "figures/", ElValences(r.arm(kElForagingArm).valences()),
      r.options.gnuplot);
  return traces.empty()
             ? ""
             : absl::StrCat("\n### A trapped run and a free one\n\n", traces);
}

std::string TrapSection(const ReportContext& r,
                        const std::vector<PaperData>& sets) {
  if (r.data.el_traps.empty()) return "";
  std::vector<std::string> shares;
  for (const PaperData& d : sets) {
    shares.push_back(
        absl::StrFormat("%.0f %%", 100 * TrappedShare(d.el_traps, 0)));
  }
  return absl::StrCat(
      "\n## 4. When the EL agent is trapped\n\n",
      "The paper: long enactions \"trap him in suboptimal areas\". ",
      TrapDefinition(), " At α = 0, ", absl::StrJoin(shares, ", "),
      " of the EL foraging runs were trapped on the seed sets in turn; by d "
      "on seed set 1:\n\n",
      r.Figure(FigureId::kElTraps), TrapTables(r.data.el_traps), TracesPart(r));
}

std::string ClaimsSection(const std::vector<Verdict>& claims) {
  const size_t sets = claims.empty() ? 0 : claims.front().per_set.size();
  std::string md = absl::StrCat(
      "\n## 5. The paper's claims\n\n",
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

// "(+10, −1, −0.3, −0.3)": the EL agent's valences; "(+5, +0.04, −9)": the
// rewards of food, a free cell and an obstacle.
std::string ValencesAndRewards(const ReportContext& r) {
  const sweep::v1::Valences& v = r.arm(kElForagingArm).valences();
  const v1::RewardTable& w = r.config.rewards();
  return absl::StrCat("the valences (", Signed(v.step_ok()), ", ",
                      Signed(v.step_fail()), ", ", Signed(v.turn_left()), ", ",
                      Signed(v.turn_right()), "), the rewards (",
                      Signed(w.food()), ", ", Signed(w.free()), ", ",
                      Signed(w.obstacle()), ")");
}

std::string NotesSection(const ReportContext& r) {
  return absl::StrCat(
      "\n## Notes\n\n", "- Nothing was tuned to make a claim hold: the maze, ",
      ValencesAndRewards(r),
      " and the agents are "
      "the paper's settings as `docs/paper.md` reads them, its defaults for "
      "what the paper leaves open are chosen by the paper's words there, and "
      "the criteria above are fixed in `experiments/claims.cc`.\n",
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
  if (plotted.ok()) outcome.figures = FigurePaths(figures, data.front());

  auto resolved = wire::Resolve(TrialSession(sweep.spec, sweep.trials.front()),
                                wire::Limits(), 1);
  if (!resolved.ok()) return resolved.status();
  const ReportContext r{
      seed_sets, options, data.front(), resolved->config, *resolved->world.maze,
      plotted};
  const std::string md =
      absl::StrCat(HeaderSection(r), MazeSection(r), NegativeValenceSection(r),
                   ForagingSections(r), TrapSection(r, data),
                   ClaimsSection(outcome.claims), NotesSection(r));
  outcome.report_path = options.dir + "/REPORT.md";
  if (absl::Status s = WriteFileAtomically(outcome.report_path, md); !s.ok()) {
    return s;
  }
  if (!plotted.ok() && !options.gnuplot.empty()) return plotted;
  return outcome;
}

}  // namespace umwelt::experiments
