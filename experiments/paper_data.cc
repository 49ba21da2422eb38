#include "experiments/paper_data.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "experiments/results.h"
#include "experiments/settings.h"
#include "wire/config.h"

namespace umwelt::experiments {
namespace {

using ArmOfTrial = std::map<uint64_t, std::string>;

// The traps of the el-foraging runs whose enactions `dir`/enactions.csv
// holds (none when there is no such file), by their trials' points.
absl::Status ReadTraps(const std::string& dir, const Table& trials,
                       TrapsByPoint* traps) {
  const std::string path = dir + "/enactions.csv";
  if (access(path.c_str(), R_OK) != 0) return absl::OkStatus();
  auto table = ReadTable(path, kEnactionsHeader);
  if (!table.ok()) return table.status();
  std::map<std::string, const std::string*> letters;
  for (const auto& row : table->rows) letters[row[0]] = &row[1];
  const int c_trial = trials.Column("trial"), c_agent = trials.Column("agent"),
            c_alpha = trials.Column("alpha"), c_depth = trials.Column("depth"),
            c_food = trials.Column("food");
  for (const auto& row : trials.rows) {
    if (row[c_agent] != kElForagingArm) continue;
    auto it = letters.find(row[c_trial]);
    RunTrap run;
    double alpha = 0, depth = 0;
    if (it == letters.end() || !absl::SimpleAtoi(row[c_trial], &run.trial) ||
        !absl::SimpleAtod(row[c_alpha], &alpha) ||
        !absl::SimpleAtod(row[c_depth], &depth) ||
        !absl::SimpleAtod(row[c_food], &run.food)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": no enactions of trial ", row[c_trial],
                       ", an el-foraging run of trials.csv"));
    }
    run.trap = ClassifyTrap(*it->second);
    (*traps)[{alpha, depth}].push_back(std::move(run));
  }
  return absl::OkStatus();
}

// Sorts `rows` by their trial number (column `c_trial`); leaves them as
// they are when one does not parse (the reader then says which).
void SortByTrial(int c_trial, std::vector<std::vector<std::string>>* rows) {
  std::vector<std::pair<uint64_t, size_t>> keys;
  for (size_t i = 0; i < rows->size(); ++i) {
    uint64_t trial = 0;
    if (!absl::SimpleAtoi((*rows)[i][c_trial], &trial)) return;
    keys.push_back({trial, i});
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::vector<std::string>> sorted;
  sorted.reserve(rows->size());
  for (const auto& [trial, i] : keys) sorted.push_back(std::move((*rows)[i]));
  *rows = std::move(sorted);
}

// The foraging food and food_placed of trials.csv's rows into `data`; the
// arm of every trial into `arm_of`.
absl::Status ReadTrials(const std::string& dir, PaperData* data,
                        ArmOfTrial* arm_of) {
  auto trials = ReadTable(dir + "/trials.csv", kTrialsHeader);
  if (!trials.ok()) return trials.status();
  const int c_trial = trials->Column("trial"),
            c_agent = trials->Column("agent"),
            c_alpha = trials->Column("alpha"),
            c_depth = trials->Column("depth"),
            c_scope = trials->Column("scope"), c_food = trials->Column("food"),
            c_placed = trials->Column("food_placed");
  // Rows are written as trials end, in no fixed order; read in trial order,
  // every run's figures come in the same order (and sum to the same last
  // bit) on every run of the same spec.
  SortByTrial(c_trial, &trials->rows);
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
    (*arm_of)[trial] = agent;
    if (double placed = 0; absl::SimpleAtod(row[c_placed], &placed)) {
      data->food_placed.push_back(placed);
    }
    if (!el && !rl) continue;
    if (!absl::SimpleAtod(row[el ? c_depth : c_scope], &x)) {
      return absl::InvalidArgumentError(absl::StrCat(dir, "/trials.csv: trial ",
                                                     trial, " has no ",
                                                     el ? "depth" : "scope"));
    }
    (el ? data->el_food : data->rl_food)[{alpha, x}].push_back(food);
  }
  return ReadTraps(dir, *trials, &data->el_traps);
}

// One run of the negative-valence arm, summed per window and bin.
struct RunSums {
  std::vector<double> nv, bumps, turns, bins;
};

// The rows of windows.csv of the negative-valence arm's trials, summed
// into windows of kReportWindow ticks (and bins of kReportBin in the first
// window when `binned`), run by run.
absl::StatusOr<std::map<uint64_t, RunSums>> ReadWindows(
    const std::string& dir, const ArmOfTrial& arm_of, bool binned) {
  auto windows = ReadTable(dir + "/windows.csv", kWindowsHeader);
  if (!windows.ok()) return windows.status();
  const int w_trial = windows->Column("trial"),
            w_begin = windows->Column("tick_begin"),
            w_end = windows->Column("tick_end"),
            w_nv = windows->Column("negative_valence"),
            w_bumps = windows->Column("bumps"),
            w_turns = windows->Column("turns");
  std::map<uint64_t, RunSums> runs;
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
    RunSums& sums = runs[trial];
    const size_t w = static_cast<size_t>(begin / kReportWindow);
    for (auto* v : {&sums.nv, &sums.bumps, &sums.turns}) {
      if (v->size() <= w) v->resize(w + 1);
    }
    sums.nv[w] += nv;
    sums.bumps[w] += bumps;
    sums.turns[w] += turns;
    if (binned && begin < kReportWindow) {
      const size_t b = static_cast<size_t>(begin / kReportBin);
      if (sums.bins.size() <= b) sums.bins.resize(b + 1);
      sums.bins[b] += nv;
    }
  }
  return runs;
}

// Appends each window k of `run` to out[k].
void Gather(std::vector<std::vector<double>>& out,
            const std::vector<double>& run) {
  if (out.size() < run.size()) out.resize(run.size());
  for (size_t k = 0; k < run.size(); ++k) out[k].push_back(run[k]);
}

}  // namespace

absl::StatusOr<PaperData> ReadPaperData(const std::string& dir,
                                        const Sweep& sweep) {
  PaperData data;
  ArmOfTrial arm_of;
  if (absl::Status s = ReadTrials(dir, &data, &arm_of); !s.ok()) return s;
  const bool binned = sweep.spec.window() <= kReportBin &&
                      kReportBin % sweep.spec.window() == 0;
  auto runs = ReadWindows(dir, arm_of, binned);
  if (!runs.ok()) return runs.status();
  for (const auto& [trial, sums] : *runs) {
    Gather(data.negative_valence, sums.nv);
    Gather(data.bumps, sums.bumps);
    Gather(data.turns, sums.turns);
    Gather(data.negative_valence_bins, sums.bins);
  }
  auto resolved = wire::Resolve(TrialSession(sweep.spec, sweep.trials.front()),
                                wire::Limits(), 1);
  if (!resolved.ok()) return resolved.status();
  const auto& maze = *resolved->world.maze;
  data.maze_diagonal = std::hypot(maze.width(), maze.height());
  return data;
}

const std::vector<double>* FoodAt(const FoodByPoint& food, double alpha,
                                  double x) {
  auto it = food.find({alpha, x});
  return it == food.end() || it->second.empty() ? nullptr : &it->second;
}

std::vector<double> PoolFrom(const FoodByPoint& food, double alpha,
                             double from_x) {
  std::vector<double> out;
  for (const auto& [key, values] : food) {
    if (key.first == alpha && key.second >= from_x) {
      out.insert(out.end(), values.begin(), values.end());
    }
  }
  return out;
}

}  // namespace umwelt::experiments
