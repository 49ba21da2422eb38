#include "experiments/factorial.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "client/config_file.h"
#include "experiments/factorial_report.h"
#include "experiments/spec_words.h"
#include "experiments/statistics.h"
#include "experiments/trap_stats.h"
#include "google/protobuf/text_format.h"

namespace umwelt::experiments {
namespace {

namespace sv1 = sweep::v1;

constexpr char kSpecFile[] = "factorial.txtpb";

const char* ProclivityWord(sv1::ElProclivity p) {
  return p == sv1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE ? "weight×valence"
                                                      : "expected";
}
const char* ProbabilityWord(sv1::ElProbability p) {
  return p == sv1::EL_PROBABILITY_LAPLACE ? "laplace" : "share";
}
const char* DepthWord(sv1::ElDepthCounts d) {
  return d == sv1::EL_DEPTH_COUNTS_LEARNED_STEPS ? "learned" : "intended";
}
const char* TiesWord(sv1::RlTieOrder t) {
  return t == sv1::RL_TIE_ORDER_TURNS_FIRST ? "turns-first"
         : t == sv1::RL_TIE_ORDER_RANDOM    ? "random"
                                            : "step-first";
}
const char* ScopeWord(sv1::RlScopeMode m) {
  return m == sv1::RL_SCOPE_MODE_FIXED_DISC ? "fixed-disc" : "moving";
}
std::string MazeWord(const std::string& maze) {
  return maze.substr(maze.rfind('-') + 1);  // "8x10"
}

// Each choice's values, the default first: the readings and the report's
// table of choices are both made from these.
constexpr sv1::RlTieOrder kTies[] = {sv1::RL_TIE_ORDER_STEP_FIRST,
                                     sv1::RL_TIE_ORDER_TURNS_FIRST,
                                     sv1::RL_TIE_ORDER_RANDOM};
constexpr sv1::RlScopeMode kScopes[] = {sv1::RL_SCOPE_MODE_MOVING,
                                        sv1::RL_SCOPE_MODE_FIXED_DISC};
constexpr sv1::ElProclivity kProclivities[] = {
    sv1::EL_PROCLIVITY_EXPECTED_VALENCE,
    sv1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE};
constexpr sv1::ElProbability kProbabilities[] = {sv1::EL_PROBABILITY_SHARE,
                                                 sv1::EL_PROBABILITY_LAPLACE};
constexpr sv1::ElDepthCounts kDepths[] = {sv1::EL_DEPTH_COUNTS_INTENDED_STEPS,
                                          sv1::EL_DEPTH_COUNTS_LEARNED_STEPS};
constexpr const char* kMazes[] = {"paper-8x10", "paper-8x20"};
constexpr FoodReading kFoods[] = {FoodReading::kBatch, FoodReading::kSpread};

// The words of `values` under `word`.
template <typename T, size_t N, typename Word>
std::vector<std::string> WordsOf(const T (&values)[N], Word word) {
  std::vector<std::string> out;
  for (const T& v : values) out.push_back(word(v));
  return out;
}

bool Moot(const Setting& s) {
  return s.proclivity == sv1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE;
}

Reading MakeReading(const Setting& s) {
  Reading r;
  r.setting = s;
  r.values = {TiesWord(s.ties),
              ScopeWord(s.scope_mode),
              ProclivityWord(s.proclivity),
              Moot(s) ? "–" : ProbabilityWord(s.probability),
              DepthWord(s.depth_counts),
              MazeWord(s.maze),
              FoodReadingName(s.food)};
  const std::string world =
      absl::StrCat(MazeWord(s.maze), "-", FoodReadingName(s.food));
  r.el_key = absl::StrCat(
      Moot(s) ? "weighted" : absl::StrCat("expected-", r.values[3]), "-",
      r.values[4], "-", world);
  r.rl_key = absl::StrCat(r.values[0], "-", r.values[1], "-", world);
  r.setting.name = absl::StrCat(r.rl_key, "+", r.el_key);
  return r;
}

// The directory of one arm of `reading` in the seed set `set_dir`.
std::string ArmDir(const std::string& set_dir, const Reading& reading,
                   bool el) {
  return absl::StrCat(set_dir, el ? "/el/" : "/rl/",
                      el ? reading.el_key : reading.rl_key);
}

// The distinct arms of `readings` (by key), one reading that has each.
std::vector<std::pair<const Reading*, bool>> DistinctArms(
    const std::vector<const Reading*>& readings) {
  std::vector<std::pair<const Reading*, bool>> arms;
  std::vector<std::string> seen;
  for (const Reading* r : readings) {
    for (bool el : {true, false}) {
      const std::string key = absl::StrCat(el, el ? r->el_key : r->rl_key);
      if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
      seen.push_back(key);
      arms.push_back({r, el});
    }
  }
  return arms;
}

double Mean(const std::vector<double>* v) {
  return v == nullptr || v->empty() ? 0 : Summarize(*v).mean;
}

// How far `x` is from [low, high].
double Outside(double x, double low, double high) {
  return x < low ? low - x : x > high ? x - high : 0;
}

// A seed set's base seed: K = 1 … 2S, from the spec's.
uint64_t BaseSeed(const sv1::FactorialSpec& spec, int k) {
  return spec.base_seed() + static_cast<uint64_t>(k) - 1;
}

// Trials already in `dir`/trials.csv (0 when there is none).
uint64_t DoneIn(const std::string& dir) {
  auto table = ReadTable(dir + "/trials.csv", kTrialsHeader);
  return table.ok() ? table->rows.size() : 0;
}

// One phase: every arm of `readings` on the seed sets [first, last], each
// into `set_dir(k)`, trials counted into `progress`.
absl::Status RunArms(const FactorialOptions& options,
                     const std::vector<const Reading*>& readings, int first,
                     int last, std::string (*set_dir)(const std::string&, int),
                     Progress* progress) {
  for (int k = first; k <= last; ++k) {
    for (const auto& [reading, el] : DistinctArms(readings)) {
      auto sweep =
          ArmSweep(options.spec, BaseSeed(options.spec, k), *reading, el);
      if (!sweep.ok()) return sweep.status();
      SweepOptions o = options.sweep;
      o.out_dir = ArmDir(set_dir(options.dir, k), *reading, el);
      o.mode = ResultsDir::Mode::kResume;
      o.shared_progress = progress;
      auto summary = RunSweep(*sweep, o);
      if (!summary.ok()) return summary.status();
      if (summary->interrupted) {
        return absl::CancelledError(
            "interrupted; run the same command with --resume to finish");
      }
      if (!summary->failures.empty()) {
        const Failure& f = summary->failures.front();
        return absl::AbortedError(absl::StrCat(
            summary->failures.size(), " trials failed in ", o.out_dir,
            " (trial ", f.trial, ": ", f.why, "); resume to retry them"));
      }
    }
  }
  return absl::OkStatus();
}

// The trials a phase runs that its directories do not hold yet.
std::pair<uint64_t, uint64_t> CountTrials(
    const FactorialOptions& options,
    const std::vector<const Reading*>& readings, int first, int last,
    std::string (*set_dir)(const std::string&, int)) {
  uint64_t total = 0, done = 0;
  for (int k = first; k <= last; ++k) {
    for (const auto& [reading, el] : DistinctArms(readings)) {
      auto sweep =
          ArmSweep(options.spec, BaseSeed(options.spec, k), *reading, el);
      if (!sweep.ok()) continue;  // RunArms says why
      uint64_t n = 0;
      for (const Trial& t : sweep->trials) {
        n += options.sweep.shard.Has(t.number) ? 1 : 0;
      }
      total += n;
      done +=
          std::min(n, DoneIn(ArmDir(set_dir(options.dir, k), *reading, el)));
    }
  }
  return {total, done};
}

// Every reading evaluated on the seed sets [first, last] of `set_dir`.
absl::StatusOr<std::vector<ReadingResult>> EvaluateAll(
    const FactorialOptions& options,
    const std::vector<const Reading*>& readings, int first, int last,
    std::string (*set_dir)(const std::string&, int)) {
  std::vector<ReadingResult> results;
  for (const Reading* r : readings) {
    std::vector<PaperData> data;
    for (int k = first; k <= last; ++k) {
      auto d = ReadReading(options.spec, set_dir(options.dir, k),
                           BaseSeed(options.spec, k), *r);
      if (!d.ok()) return d.status();
      data.push_back(*std::move(d));
    }
    results.push_back(Evaluate(*r, data));
  }
  return results;
}

absl::Status WriteSpec(const std::string& dir, const sv1::FactorialSpec& spec) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(spec, &text);
  const std::string path = absl::StrCat(dir, "/", kSpecFile);
  auto old = client::ReadTextFile(path);
  if (old.ok() && *old != text) {
    return absl::FailedPreconditionError(absl::StrCat(
        path,
        " holds a factorial of other parameters; resume with the same "
        "--reps, --base-seed and --seed-sets, or choose another --out"));
  }
  return WriteFileAtomically(path, text);
}

}  // namespace

const std::vector<Factor>& Factors() {
  static const std::vector<Factor> factors = {
      {"RL ties", WordsOf(kTies, TiesWord), false, true},
      {"RL scope", WordsOf(kScopes, ScopeWord), false, true},
      {"EL proclivity", WordsOf(kProclivities, ProclivityWord), true, false},
      {"EL probability", WordsOf(kProbabilities, ProbabilityWord), true, false},
      {"EL d counts", WordsOf(kDepths, DepthWord), true, false},
      {"maze", WordsOf(kMazes, MazeWord), true, true},
      {"food", WordsOf(kFoods, FoodReadingName), true, true},
  };
  return factors;
}

std::vector<Reading> Readings() {
  std::vector<Reading> out;
  for (auto food : kFoods) {
    for (const char* maze : kMazes) {
      for (auto ties : kTies) {
        for (auto scope : kScopes) {
          for (auto proclivity : kProclivities) {
            for (auto probability : kProbabilities) {
              if (proclivity == sv1::EL_PROCLIVITY_WEIGHT_TIMES_VALENCE &&
                  probability != kProbabilities[0]) {
                continue;  // moot: one reading
              }
              for (auto depth : kDepths) {
                Setting s = DefaultSetting();
                s.food = food;
                s.maze = maze;
                s.ties = ties;
                s.scope_mode = scope;
                s.proclivity = proclivity;
                s.probability = probability;
                s.depth_counts = depth;
                out.push_back(MakeReading(s));
              }
            }
          }
        }
      }
    }
  }
  return out;
}

absl::StatusOr<sv1::FactorialSpec> ResolveFactorial(sv1::FactorialSpec spec) {
  if (!spec.has_repetitions()) spec.set_repetitions(kPaperRepetitions);
  if (!spec.has_base_seed()) spec.set_base_seed(1);
  if (!spec.has_seed_sets()) spec.set_seed_sets(3);
  if (spec.repetitions() < 1 || spec.repetitions() > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "repetitions is ", spec.repetitions(), "; it must be 1 … 1000"));
  }
  if (spec.seed_sets() < 1 || spec.seed_sets() > 10) {
    return absl::InvalidArgumentError(
        absl::StrCat("seed_sets is ", spec.seed_sets(), "; it must be 1 … 10"));
  }
  return spec;
}

std::string ChooseDir(const std::string& dir, int k) {
  return absl::StrCat(dir, "/choose/seed-set-", k);
}

std::string ConfirmDir(const std::string& dir, int k) {
  return absl::StrCat(dir, "/confirm/seed-set-", k);
}

absl::StatusOr<Sweep> ArmSweep(const sv1::FactorialSpec& spec,
                               uint64_t base_seed, const Reading& reading,
                               bool el) {
  sv1::SweepSpec sweep =
      PaperSpec(spec.repetitions(), base_seed, reading.setting);
  sweep.set_name(absl::StrCat("the paper's experiments, ",
                              el ? reading.el_key : reading.rl_key));
  for (auto& arm : *sweep.mutable_arms()) {
    const bool el_arm = arm.agent() == sv1::AGENT_KIND_EL;
    arm.set_skipped(el_arm != el);
  }
  return ResolveSweep(sweep);
}

absl::StatusOr<PaperData> ReadReading(const sv1::FactorialSpec& spec,
                                      const std::string& set_dir,
                                      uint64_t base_seed,
                                      const Reading& reading) {
  auto el = ArmSweep(spec, base_seed, reading, true);
  auto rl = ArmSweep(spec, base_seed, reading, false);
  if (!el.ok()) return el.status();
  if (!rl.ok()) return rl.status();
  auto data = ReadPaperData(ArmDir(set_dir, reading, true), *el);
  auto rl_data = ReadPaperData(ArmDir(set_dir, reading, false), *rl);
  if (!data.ok()) return data.status();
  if (!rl_data.ok()) return rl_data.status();
  data->rl_food = std::move(rl_data->rl_food);
  data->food_placed.insert(data->food_placed.end(),
                           rl_data->food_placed.begin(),
                           rl_data->food_placed.end());
  return data;
}

ReadingResult Evaluate(const Reading& reading,
                       const std::vector<PaperData>& data) {
  ReadingResult r;
  r.reading = &reading;
  r.claims = EvaluateSeedSets(data);
  r.held = HeldCount(r.claims);
  for (const Verdict& v : r.claims) r.support += v.held_in();
  const double n = static_cast<double>(data.size());
  for (const PaperData& d : data) {
    for (const auto& [key, food] : d.rl_food) {
      if (key.first == 0) r.rl_food[key.second] += Mean(&food) / n;
    }
    for (const auto& [key, food] : d.el_food) {
      if (key.first == 0) r.el_food[key.second] += Mean(&food) / n;
    }
    r.trapped += TrappedShare(d.el_traps, 0) / n;
  }
  r.el_d2 = r.el_food[2];
  r.rl_d2 = r.rl_food[2];
  r.distance = Outside(r.el_d2, kPaperElFoodLow, kPaperElFoodHigh) +
               std::abs(r.rl_d2 - kPaperRlFood);
  return r;
}

bool RanksAbove(const ReadingResult& a, const ReadingResult& b) {
  if (a.held != b.held) return a.held > b.held;
  if (a.support != b.support) return a.support > b.support;
  return a.distance < b.distance;
}

namespace {

// After every choose sweep: the readings ranked, the defaults and the best
// rerun on fresh seed sets, and the report.
absl::StatusOr<FactorialOutcome> ConfirmAndReport(
    const FactorialOptions& options, const std::vector<Reading>& readings,
    Progress* progress, absl::Time start) {
  std::vector<const Reading*> all;
  for (const Reading& r : readings) all.push_back(&r);
  const int sets = static_cast<int>(options.spec.seed_sets());
  auto chosen = EvaluateAll(options, all, 1, sets, ChooseDir);
  if (!chosen.ok()) return chosen.status();
  const ReadingResult& best = *std::min_element(
      chosen->begin(), chosen->end(),
      [](const auto& a, const auto& b) { return RanksAbove(a, b); });
  std::vector<const Reading*> confirm = {&readings.front()};
  if (best.reading != &readings.front()) confirm.push_back(best.reading);
  const auto [more, more_done] =
      CountTrials(options, confirm, sets + 1, 2 * sets, ConfirmDir);
  progress->AddToTotal(more - more_done);
  if (absl::Status s =
          RunArms(options, confirm, sets + 1, 2 * sets, ConfirmDir, progress);
      !s.ok()) {
    return s;
  }
  progress->Finish();
  auto confirmed =
      EvaluateAll(options, confirm, sets + 1, 2 * sets, ConfirmDir);
  if (!confirmed.ok()) return confirmed.status();
  FactorialReportInput input{
      .dir = options.dir,
      .spec = options.spec,
      .command_line = options.command_line,
      .gnuplot = options.gnuplot,
      .chosen = *chosen,
      .confirmed = *confirmed,
      .wall_s = absl::ToDoubleSeconds(absl::Now() - start)};
  auto written = WriteFactorialReport(input);
  if (!written.ok()) return written.status();
  FactorialOutcome outcome;
  outcome.report_path = *written;
  outcome.default_held = chosen->front().held;
  outcome.best_held = best.held;
  outcome.best_confirmed = confirmed->back().held;
  outcome.best = absl::StrJoin(best.reading->values, " · ");
  outcome.wall_s = input.wall_s;
  return outcome;
}

}  // namespace

absl::StatusOr<FactorialOutcome> RunFactorial(const FactorialOptions& options) {
  const absl::Time start = absl::Now();
  if (!options.resume && IsFactorialDir(options.dir)) {
    return absl::FailedPreconditionError(
        absl::StrCat(options.dir,
                     " already holds a factorial; add --resume to continue "
                     "it, or choose another --out"));
  }
  mkdir(options.dir.c_str(), 0755);
  if (absl::Status s = WriteSpec(options.dir, options.spec); !s.ok()) return s;
  const std::vector<Reading> readings = Readings();
  std::vector<const Reading*> all;
  for (const Reading& r : readings) all.push_back(&r);
  const int sets = static_cast<int>(options.spec.seed_sets());
  const auto [total, done] = CountTrials(options, all, 1, sets, ChooseDir);
  Progress progress(options.sweep.progress, options.sweep.progress_is_terminal,
                    total, done);
  if (absl::Status s = RunArms(options, all, 1, sets, ChooseDir, &progress);
      !s.ok()) {
    return s;
  }
  if (options.sweep.shard.count > 1) {  // the merge finishes the run
    progress.Finish();
    FactorialOutcome outcome;
    outcome.sharded = true;
    outcome.wall_s = absl::ToDoubleSeconds(absl::Now() - start);
    return outcome;
  }
  return ConfirmAndReport(options, readings, &progress, start);
}

bool IsFactorialDir(const std::string& dir) {
  return access(absl::StrCat(dir, "/", kSpecFile).c_str(), R_OK) == 0;
}

absl::StatusOr<sv1::FactorialSpec> LoadFactorial(const std::string& dir) {
  const std::string path = absl::StrCat(dir, "/", kSpecFile);
  auto text = client::ReadTextFile(path);
  if (!text.ok()) return text.status();
  sv1::FactorialSpec spec;
  if (absl::Status s = client::ParseConfigMessage(
          *text, path, client::ConfigFormat::kText, &spec);
      !s.ok()) {
    return s;
  }
  auto resolved = ResolveFactorial(spec);
  if (!resolved.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", resolved.status().message()));
  }
  return resolved;
}

absl::Status MergeFactorial(const std::vector<std::string>& shards,
                            const std::string& out, uint64_t* missing) {
  auto spec = LoadFactorial(shards.front());
  if (!spec.ok()) return spec.status();
  for (const std::string& shard : shards) {
    auto other = LoadFactorial(shard);
    if (!other.ok()) return other.status();
    if (other->SerializeAsString() != spec->SerializeAsString()) {
      return absl::FailedPreconditionError(
          absl::StrCat(shard, "/", kSpecFile, " differs from ", shards.front(),
                       "/", kSpecFile, ": only shards of one factorial merge"));
    }
  }
  mkdir(out.c_str(), 0755);
  if (absl::Status s = WriteSpec(out, *spec); !s.ok()) return s;
  const std::vector<Reading> readings = Readings();
  std::vector<const Reading*> all;
  for (const Reading& r : readings) all.push_back(&r);
  *missing = 0;
  for (int k = 1; k <= static_cast<int>(spec->seed_sets()); ++k) {
    for (const auto& [reading, el] : DistinctArms(all)) {
      std::vector<std::string> dirs;
      for (const std::string& shard : shards) {
        dirs.push_back(ArmDir(ChooseDir(shard, k), *reading, el));
      }
      std::vector<uint64_t> lost;
      if (absl::Status s =
              Merge(dirs, ArmDir(ChooseDir(out, k), *reading, el), &lost);
          !s.ok()) {
        return s;
      }
      *missing += lost.size();
    }
  }
  return absl::OkStatus();
}

}  // namespace umwelt::experiments
