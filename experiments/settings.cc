#include "experiments/settings.h"

#include "absl/strings/str_cat.h"
#include "world/world.h"

namespace umwelt::experiments {

const char* FoodReadingName(FoodReading food) {
  return food == FoodReading::kBatch ? "batch" : "spread";
}

v1::FoodSchedule FoodScheduleOf(FoodReading food) {
  const world::FoodSchedule paper;
  v1::FoodSchedule schedule;
  schedule.set_initial(paper.initial);
  if (food == FoodReading::kBatch) {
    schedule.set_batch(paper.batch);
    schedule.set_period(paper.period);
  } else {
    // The same 20 units per 200 ticks, one at a time.
    schedule.set_batch(1);
    schedule.set_period(paper.period / paper.batch);
  }
  return schedule;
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
  with("el-laplace", "EL P: Laplace's rule",
       [](Setting& s) { s.probability = sweep::v1::EL_PROBABILITY_LAPLACE; });
  with("maze-8x20", "maze paper-8x20",
       [](Setting& s) { s.maze = "paper-8x20"; });
  with("food-spread", "food: one unit every 10 ticks",
       [](Setting& s) { s.food = FoodReading::kSpread; });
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
  // The trials are as long as the world's default (the paper's 1000
  // ticks), which ResolveSweep fills in.
  spec.set_window(kReportBin);
  spec.mutable_maze()->set_builtin(setting.maze);
  if (setting.food != FoodReading::kBatch) {
    *spec.mutable_session()->mutable_food() = FoodScheduleOf(setting.food);
  }

  auto el_choices = [&](sweep::v1::SweepArm* arm) {
    arm->set_proclivity(setting.proclivity);
    arm->set_probability(setting.probability);
    arm->set_depth_counts(setting.depth_counts);
    arm->set_record_enactions(true);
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

}  // namespace umwelt::experiments
