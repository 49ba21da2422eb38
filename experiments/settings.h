// The paper's experiments (Hadfi, §5) as a sweep spec, and the settings of
// the modelling choices the paper leaves open (docs/paper.md) that a
// reproduction runs them under.
//
// The three experiments, one arm each (labels as in trials.csv):
//   el-negative-valence  EL, α = 0, d = 10: negative-valence counts per
//                        window (Figure "negValRed"), kept per 10 ticks
//   rl-foraging          RL, α ∈ {0, 0.5} × δ ∈ {2^1 … 2^11}: food
//   el-foraging          EL, α ∈ {0, 0.5} × d ∈ {2 … 20}: food
// each with `reps` repetitions (the paper: kPaperRepetitions) of the
// world's default trial length (1000 ticks).
//
// Seed sets: the experiments run on n independent seed sets (base seeds
// b, b + 1, …), each a sweep of its own in DIR/seed-set-K (K = 1 … n).
#ifndef UMWELT_EXPERIMENTS_SETTINGS_H_
#define UMWELT_EXPERIMENTS_SETTINGS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "experiments/spec.h"

namespace umwelt::experiments {

inline constexpr char kNegativeValenceArm[] = "el-negative-valence";
inline constexpr char kRlForagingArm[] = "rl-foraging";
inline constexpr char kElForagingArm[] = "el-foraging";
// Runs per setting in the paper.
inline constexpr uint32_t kPaperRepetitions = 15;
// The report's window (the paper's Figure "negValRed"): 100 ticks; the
// sweep's rows are bins of 10 ticks, so that claim 1 can also look inside
// the first window.
inline constexpr uint64_t kReportWindow = 100;
inline constexpr uint64_t kReportBin = 10;
// The paper's own figures (§5.B): at d = 2 the EL agent's food "within
// [50,60] compared to that of the RL agent (20)" (at δ = 2, α = 0).
inline constexpr double kPaperElFoodLow = 50;
inline constexpr double kPaperElFoodHigh = 60;
inline constexpr double kPaperRlFood = 20;

// "uniformly adding 20 food units every 200 ticks": in space, the batch
// of 20 at once (the default, as the text reads most plainly), or in time,
// one unit every 10 ticks (docs/paper.md).
enum class FoodReading { kBatch, kSpread };
const char* FoodReadingName(FoodReading food);  // "batch", "spread"

// The modelling choices one reproduction runs with.
struct Setting {
  std::string name;    // a directory name: "default", "rl-turns-first", …
  std::string change;  // what differs from the default, for people
  std::string maze = "paper-8x10";
  FoodReading food = FoodReading::kBatch;
  sweep::v1::ElProclivity proclivity =
      sweep::v1::EL_PROCLIVITY_EXPECTED_VALENCE;
  sweep::v1::ElProbability probability = sweep::v1::EL_PROBABILITY_SHARE;
  sweep::v1::ElDepthCounts depth_counts =
      sweep::v1::EL_DEPTH_COUNTS_INTENDED_STEPS;
  sweep::v1::RlTieOrder ties = sweep::v1::RL_TIE_ORDER_STEP_FIRST;
  sweep::v1::RlScopeMode scope_mode = sweep::v1::RL_SCOPE_MODE_MOVING;
};
// The defaults, chosen by the paper's text (docs/paper.md).
Setting DefaultSetting();
// The default first, then the default with one choice changed, for each
// choice and value; last, Georgeon's EL (both EL choices changed).
std::vector<Setting> SensitivitySettings();

// The spec of the paper's experiments under `setting`
// (deploy/sweeps/paper.txtpb is the default with reps = 15, base_seed = 1).
// The EL arms record their enactions (the trap analysis reads them).
sweep::v1::SweepSpec PaperSpec(uint32_t reps, uint64_t base_seed,
                               const Setting& setting = DefaultSetting());
// The session's food schedule of a reading of the text.
v1::FoodSchedule FoodScheduleOf(FoodReading food);
// DIR/seed-set-K, K from 1.
std::string SeedSetDir(const std::string& dir, int k);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_SETTINGS_H_
