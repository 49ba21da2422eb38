#include "experiments/figures.h"

#include <cstdint>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "experiments/gnuplot.h"
#include "experiments/results.h"
#include "experiments/settings.h"
#include "experiments/spec_words.h"
#include "experiments/statistics.h"
#include "experiments/trap_stats.h"

namespace umwelt::experiments {
namespace {

std::string Num(double v) { return FormatNumber(v); }

// What a figure's data and commands are made from.
struct FigureContext {
  const Sweep& sweep;
  const PaperData& data;

  uint32_t reps() const { return sweep.spec.repetitions(); }
  uint64_t ticks() const { return sweep.spec.ticks(); }
  const sweep::v1::SweepArm& arm(const char* label) const {
    static const sweep::v1::SweepArm kNone;
    const sweep::v1::SweepArm* a = ArmNamed(sweep.spec, label);
    return a != nullptr ? *a : kNone;
  }
};

struct FigureSpec {
  FigureId id;
  FigureName name;
  const char* data_file;
  std::string (*data)(const FigureContext&);
  // Its gnuplot commands, from `set output` on.
  std::string (*commands)(const FigureContext&);
  // Whether the results hold what it shows; null: always.
  bool (*present)(const PaperData&) = nullptr;
};

std::string RunsOf(const FigureContext& f) {
  return absl::StrCat("(mean ± sd of ", f.reps(), " runs)");
}

std::string NegativeValenceData(const FigureContext& f) {
  std::string out = "# window tick_begin mean sd n\n";
  for (size_t k = 0; k < f.data.negative_valence.size(); ++k) {
    const SampleStats s = Summarize(f.data.negative_valence[k]);
    absl::StrAppend(&out, k + 1, " ", k * kReportWindow, " ", Num(s.mean), " ",
                    Num(s.sd), " ", s.n, "\n");
  }
  return out;
}

std::string NegativeValenceCommands(const FigureContext& f) {
  const sweep::v1::SweepArm& arm = f.arm(kNegativeValenceArm);
  const std::string d = FirstValue(arm.depth());
  return absl::StrCat(
      "set output 'fig1-negative-valence.png'\n",
      "set title 'EL agent, α = ", FirstValue(arm.alpha()), ", d = ", d,
      ": negative-valence enactions per window ", RunsOf(f), "'\n",
      "set xlabel 'window of ", kReportWindow,
      " ticks'\nset ylabel 'negative-valence count'\nset xrange [0.5:",
      f.data.negative_valence.size() + 0.5, "]\nset yrange [0:*]\n",
      "plot 'negative-valence.dat' using 1:3:4 with yerrorlines lw 2 pt 7 "
      "title 'EL, d = ",
      d, "'\n");
}

// The food of a foraging arm by x, one block per alpha of the arm.
std::string FoodData(const FoodByPoint& food, const sweep::v1::SweepArm& arm) {
  std::vector<std::string> alphas;
  for (double alpha : arm.alpha().values()) alphas.push_back(Num(alpha));
  std::string out = absl::StrCat("# x mean sd n; one block per alpha (",
                                 absl::StrJoin(alphas, ", then "), ")\n");
  for (double alpha : arm.alpha().values()) {
    absl::StrAppend(&out, "# alpha ", Num(alpha), "\n");
    for (const auto& [key, values] : food) {
      if (key.first != alpha) continue;
      const SampleStats s = Summarize(values);
      absl::StrAppend(&out, Num(key.second), " ", Num(s.mean), " ", Num(s.sd),
                      " ", s.n, "\n");
    }
    absl::StrAppend(&out, "\n\n");
  }
  return out;
}

// `plot` of FoodData's blocks, one line per alpha.
std::string PlotFood(const char* data_file, const sweep::v1::SweepArm& arm) {
  static constexpr int kPointTypes[] = {7, 5, 9, 11, 13};
  std::vector<std::string> lines;
  for (int k = 0; k < arm.alpha().values_size(); ++k) {
    lines.push_back(absl::StrCat(
        k == 0 ? absl::StrCat("'", data_file, "'") : std::string("''"),
        " index ", k, " using 1:2:3 with yerrorlines lw 2 pt ",
        kPointTypes[k % 5], " title 'α = ", Num(arm.alpha().values(k)), "'"));
  }
  return absl::StrCat("plot ", absl::StrJoin(lines, ", "), "\n");
}

std::string RlFoodData(const FigureContext& f) {
  return FoodData(f.data.rl_food, f.arm(kRlForagingArm));
}

std::string RlFoodCommands(const FigureContext& f) {
  return absl::StrCat(
      "set output 'fig2-rl-foraging.png'\n",
      "set title 'RL agent: food eaten in ", f.ticks(),
      " ticks against the scope δ ", RunsOf(f), "'\n",
      "set xlabel 'scope δ (cells)'\nset ylabel 'food'\nset logscale x 2\n"
      "set yrange [0:100]\nset xrange [1.6:2600]\nset key below\n",
      PlotFood("rl-foraging.dat", f.arm(kRlForagingArm)), "unset logscale x\n");
}

std::string ElFoodData(const FigureContext& f) {
  return FoodData(f.data.el_food, f.arm(kElForagingArm));
}

std::string ElFoodCommands(const FigureContext& f) {
  return absl::StrCat("set output 'fig3-el-foraging.png'\n",
                      "set title 'EL agent: food eaten in ", f.ticks(),
                      " ticks against the depth d ", RunsOf(f), "'\n",
                      "set xlabel 'depth d'\nset key below\nset xrange "
                      "[1.5:20.5]\n",
                      PlotFood("el-foraging.dat", f.arm(kElForagingArm)));
}

// The share of trapped el-foraging runs by d, one block per alpha, with
// each kind of trap apart.
std::string TrapData(const FigureContext& f) {
  std::string out =
      "# depth trapped_% stuck_% confined_% cycling_% runs; one block per "
      "alpha\n";
  double block = -1;
  for (const TrapRow& r : SummarizeTraps(f.data.el_traps)) {
    if (r.alpha != block && block >= 0) absl::StrAppend(&out, "\n\n");
    if (r.alpha != block) absl::StrAppend(&out, "# alpha ", Num(r.alpha), "\n");
    block = r.alpha;
    const double n = r.runs == 0 ? 1 : static_cast<double>(r.runs);
    absl::StrAppend(&out, Num(r.depth), " ", Num(100 * r.share()), " ",
                    Num(100 * r.stuck / n), " ", Num(100 * r.confined / n), " ",
                    Num(100 * r.cycling / n), " ", r.runs, "\n");
  }
  return out;
}

std::string TrapCommands(const FigureContext& f) {
  const sweep::v1::SweepArm& arm = f.arm(kElForagingArm);
  std::vector<std::string> lines;
  static constexpr int kPointTypes[] = {7, 5, 9, 11, 13};
  for (int k = 0; k < arm.alpha().values_size(); ++k) {
    lines.push_back(
        absl::StrCat(k == 0 ? "'traps.dat'" : "''", " index ", k,
                     " using 1:2 with linespoints lw 2 pt ", kPointTypes[k % 5],
                     " title 'trapped, α = ", Num(arm.alpha().values(k)), "'"));
  }
  lines.push_back(
      "'' index 0 using 1:3 with lines dt 2 title 'stuck (never steps "
      "again), α = 0'");
  return absl::StrCat(
      "set output 'fig4-el-traps.png'\n",
      "set title 'EL agent: runs trapped to the end of their ", f.ticks(),
      " ticks against the depth d (", f.reps(), " runs each)'\n",
      "set xlabel 'depth d'\nset ylabel 'runs (%)'\nset yrange [0:100]\n"
      "set key below\nset xrange [1.5:20.5]\n",
      "plot ", absl::StrJoin(lines, ", "), "\n");
}

bool HasTraps(const PaperData& data) { return !data.el_traps.empty(); }

const FigureSpec kFigures[] = {
    {FigureId::kNegativeValence,
     {"fig1-negative-valence.png", "negative valence per window"},
     "negative-valence.dat",
     NegativeValenceData,
     NegativeValenceCommands},
    {FigureId::kRlForaging,
     {"fig2-rl-foraging.png", "RL foraging against scope"},
     "rl-foraging.dat",
     RlFoodData,
     RlFoodCommands},
    {FigureId::kElForaging,
     {"fig3-el-foraging.png", "EL foraging against depth"},
     "el-foraging.dat",
     ElFoodData,
     ElFoodCommands},
    {FigureId::kElTraps,
     {"fig4-el-traps.png", "EL runs trapped against depth"},
     "traps.dat",
     TrapData,
     TrapCommands,
     HasTraps},
};

constexpr char kPreamble[] =
    "set terminal pngcairo size 800,500 font ',11'\nset grid\nset key below\n";

}  // namespace

const FigureName& NameOf(FigureId id) {
  for (const FigureSpec& f : kFigures) {
    if (f.id == id) return f.name;
  }
  return kFigures[0].name;  // every FigureId has an entry
}

std::vector<std::string> FigurePaths(const std::string& figures_dir,
                                     const PaperData& data) {
  std::vector<std::string> out;
  for (const FigureSpec& f : kFigures) {
    if (f.present != nullptr && !f.present(data)) continue;
    out.push_back(absl::StrCat(figures_dir, "/", f.name.png));
  }
  return out;
}

absl::Status WriteFigures(const Sweep& sweep, const PaperData& data,
                          const std::string& figures_dir,
                          const std::string& gnuplot) {
  const FigureContext context{sweep, data};
  std::string script = kPreamble;
  for (const FigureSpec& f : kFigures) {
    if (f.present != nullptr && !f.present(data)) continue;
    absl::StrAppend(&script, f.commands(context));
    if (absl::Status s = WriteFileAtomically(
            absl::StrCat(figures_dir, "/", f.data_file), f.data(context));
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s =
          WriteFileAtomically(absl::StrCat(figures_dir, "/figures.gp"), script);
      !s.ok()) {
    return s;
  }
  if (gnuplot.empty()) return absl::FailedPreconditionError("no gnuplot given");
  return RunGnuplot(gnuplot, figures_dir, "figures.gp");
}

}  // namespace umwelt::experiments
