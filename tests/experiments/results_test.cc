// What a trial measured and the files a sweep writes: the meter, the CSV
// rows and columns, the output directory (new, resumed, overwritten; torn
// lines and unfinished trials), merging, and the report's claims.
#include "experiments/results.h"

#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/config_file.h"
#include "experiments/report.h"
#include "experiments/sensitivity.h"
#include "experiments/statistics.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace umwelt::experiments {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::StartsWith;

v1::AgentEvent Event(v1::ExperimentType type, bool success,
                     bool ate_food = false) {
  v1::AgentEvent e;
  e.set_agent_id("agent-1");
  e.set_experiment(type);
  e.set_success(success);
  e.set_ate_food(ate_food);
  return e;
}

sweep::v1::Valences PaperValences() {
  sweep::v1::Valences v;
  v.set_step_ok(10);
  v.set_step_fail(-1);
  v.set_turn_left(-0.3);
  v.set_turn_right(-0.3);
  return v;
}

Sweep SmallSweep() {
  auto spec = ParseSweepSpec(
      "ticks: 4 window: 2 repetitions: 2 arms { agent: AGENT_KIND_EL alpha { "
      "values: [0, 0.5] } }",
      "small.txtpb");
  EXPECT_TRUE(spec.ok());
  auto sweep = ResolveSweep(*spec);
  EXPECT_TRUE(sweep.ok()) << sweep.status();
  return *sweep;
}

std::string TempDir(const std::string& name) {
  return absl::StrCat(::testing::TempDir(), "/results_test_", name, "_",
                      ::testing::UnitTest::GetInstance()->random_seed());
}

std::string Read(const std::string& path) {
  auto text = client::ReadTextFile(path);
  return text.ok() ? *text : "<unreadable>";
}

void Write(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::trunc) << text;
}

TrialResult SomeResult(uint64_t food) {
  Meter meter(PaperValences(), 2);
  meter.Add(0, Event(v1::EXPERIMENT_TYPE_STEP, true, food > 0));
  meter.Add(1, Event(v1::EXPERIMENT_TYPE_TURN_LEFT, true));
  meter.Add(2, Event(v1::EXPERIMENT_TYPE_STEP, false));
  v1::AgentEvent idle;
  idle.set_agent_id("agent-1");
  idle.set_idle(true);
  meter.Add(3, idle);
  TrialResult r = meter.result();
  r.memory = 7;
  r.wall_s = 0.25;
  return r;
}

TEST(MeterTest, CountsEveryKindOfTickPerWindow) {
  const TrialResult r = SomeResult(1);
  EXPECT_EQ(r.total.ticks, 3u);
  EXPECT_EQ(r.total.idles, 1u);
  EXPECT_EQ(r.total.food, 1u);
  EXPECT_EQ(r.total.steps, 1u);
  EXPECT_EQ(r.total.bumps, 1u);
  EXPECT_EQ(r.total.turns, 1u);
  EXPECT_EQ(r.total.negative_valence, 2u);  // the turn and the bump
  EXPECT_DOUBLE_EQ(r.total.valence, 10 - 0.3 - 1);
  ASSERT_EQ(r.windows.size(), 2u);
  EXPECT_EQ(r.windows[0].ticks, 2u);
  EXPECT_EQ(r.windows[0].negative_valence, 1u);
  EXPECT_EQ(r.windows[1].bumps, 1u);
  EXPECT_EQ(r.windows[1].idles, 1u);
}

TEST(MeterTest, ValencesAreTheArms) {
  sweep::v1::Valences v = PaperValences();
  v.set_turn_left(2);
  Meter meter(v, 100);
  meter.Add(0, Event(v1::EXPERIMENT_TYPE_TURN_LEFT, true));
  EXPECT_EQ(meter.result().total.negative_valence, 0u);
  EXPECT_DOUBLE_EQ(meter.result().total.valence, 2);
}

TEST(RowsTest, HaveTheDocumentedColumns) {
  // The columns come first, in its order.
  EXPECT_THAT(std::string(kTrialsHeader),
              StartsWith("trial,agent,alpha,depth,scope,rep,seed,ticks,food,"
                         "bumps,negative_valence,valence,memory,wall_s"));
  EXPECT_THAT(std::string(kWindowsHeader),
              StartsWith("trial,window,tick_begin,tick_end,food,bumps,"
                         "negative_valence,valence"));
  const Sweep sweep = SmallSweep();
  const Trial& t = sweep.trials[3];
  EXPECT_EQ(
      TrialRow(sweep, t, SomeResult(1)),
      absl::StrCat("3,el,0.5,4,,1,", t.seed, ",3,1,1,2,8.7,7,0.250,1,1,1,\n"));
  TrialResult placed = SomeResult(1);
  placed.food_placed = 98;
  EXPECT_EQ(TrialRow(sweep, t, placed),
            absl::StrCat("3,el,0.5,4,,1,", t.seed,
                         ",3,1,1,2,8.7,7,0.250,1,1,1,98\n"));
  EXPECT_EQ(WindowRows(sweep, t, SomeResult(1)),
            "3,0,0,2,1,0,1,9.7,1,1\n3,1,2,4,0,1,1,-1,0,0\n");
}

TEST(TableTest, ReadsRowsAndDropsATornLastLine) {
  const std::string path = TempDir("table.csv");
  Write(path, "a,b\n1,2\n3,4\n5,");
  auto table = ReadTable(path, "a,b");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_THAT(table->columns, ElementsAre("a", "b"));
  EXPECT_EQ(table->rows.size(), 2u);
  EXPECT_EQ(table->Column("b"), 1);
  EXPECT_EQ(table->Column("c"), -1);

  Write(path, "a,b\n1,2,3\n");
  auto bad = ReadTable(path, "a,b");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("line 2: 3 fields"));
  auto header = ReadTable(path, "x,y");
  ASSERT_FALSE(header.ok());
  EXPECT_THAT(header.status().message(), HasSubstr("line 1: the header"));
}

TEST(ResultsDirTest, NewResumeAndOverwrite) {
  const Sweep sweep = SmallSweep();
  const std::string dir = TempDir("dir");
  const std::string spec_text = SpecText(sweep.spec);
  {
    auto results =
        ResultsDir::Open(dir, sweep, spec_text, ResultsDir::Mode::kNew);
    ASSERT_TRUE(results.ok()) << results.status();
    ASSERT_TRUE((*results)->Append(sweep.trials[0], SomeResult(1)).ok());
    ASSERT_TRUE((*results)->Append(sweep.trials[2], SomeResult(0)).ok());
    EXPECT_TRUE((*results)->Done(2));
    EXPECT_FALSE((*results)->Done(1));
  }
  EXPECT_EQ(Read(dir + "/spec.txtpb"), spec_text);

  // Not again without --resume.
  auto again = ResultsDir::Open(dir, sweep, spec_text, ResultsDir::Mode::kNew);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(again.status().message(), HasSubstr("already holds 2 trials"));
  EXPECT_THAT(again.status().message(), HasSubstr("--resume"));

  // A crash: trial 1's windows were written, its row only in part.
  {
    std::ofstream(dir + "/windows.csv", std::ios::app)
        << WindowRows(sweep, sweep.trials[1], SomeResult(1));
    std::ofstream(dir + "/trials.csv", std::ios::app) << "1,el,0,4";
  }
  {
    auto resumed =
        ResultsDir::Open(dir, sweep, spec_text, ResultsDir::Mode::kResume);
    ASSERT_TRUE(resumed.ok()) << resumed.status();
    EXPECT_EQ((*resumed)->done_count(), 2u);
    EXPECT_FALSE((*resumed)->Done(1));
  }
  EXPECT_EQ(Read(dir + "/trials.csv"),
            absl::StrCat(kTrialsHeader, "\n",
                         TrialRow(sweep, sweep.trials[0], SomeResult(1)),
                         TrialRow(sweep, sweep.trials[2], SomeResult(0))));
  EXPECT_EQ(Read(dir + "/windows.csv"),
            absl::StrCat(kWindowsHeader, "\n",
                         WindowRows(sweep, sweep.trials[0], SomeResult(1)),
                         WindowRows(sweep, sweep.trials[2], SomeResult(0))));

  // Another spec cannot resume here.
  auto other = ResultsDir::Open(dir, sweep, spec_text + "# other\n",
                                ResultsDir::Mode::kResume);
  ASSERT_FALSE(other.ok());
  EXPECT_THAT(other.status().message(), HasSubstr("another spec"));

  // Overwrite starts afresh.
  auto fresh =
      ResultsDir::Open(dir, sweep, spec_text, ResultsDir::Mode::kOverwrite);
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ((*fresh)->done_count(), 0u);
  EXPECT_EQ(Read(dir + "/trials.csv"), absl::StrCat(kTrialsHeader, "\n"));
}

TEST(MergeTest, JoinsShardsSortedAndChecksThem) {
  const Sweep sweep = SmallSweep();
  const std::string spec_text = SpecText(sweep.spec);
  const std::string a = TempDir("shard_a"), b = TempDir("shard_b"),
                    out = TempDir("merged");
  {
    auto ra = ResultsDir::Open(a, sweep, spec_text, ResultsDir::Mode::kNew);
    auto rb = ResultsDir::Open(b, sweep, spec_text, ResultsDir::Mode::kNew);
    ASSERT_TRUE(ra.ok() && rb.ok());
    ASSERT_TRUE((*ra)->Append(sweep.trials[2], SomeResult(0)).ok());
    ASSERT_TRUE((*ra)->Append(sweep.trials[0], SomeResult(1)).ok());
    ASSERT_TRUE((*rb)->Append(sweep.trials[1], SomeResult(1)).ok());
    // A trial in both, with another wall time: the same trial.
    TrialResult later = SomeResult(1);
    later.wall_s = 9;
    ASSERT_TRUE((*rb)->Append(sweep.trials[0], later).ok());
  }
  std::vector<uint64_t> missing;
  ASSERT_TRUE(Merge({a, b}, out, &missing).ok());
  EXPECT_THAT(missing, ElementsAre(3));
  EXPECT_EQ(Read(out + "/spec.txtpb"), spec_text);
  EXPECT_EQ(Read(out + "/trials.csv"),
            absl::StrCat(kTrialsHeader, "\n",
                         TrialRow(sweep, sweep.trials[0], SomeResult(1)),
                         TrialRow(sweep, sweep.trials[1], SomeResult(1)),
                         TrialRow(sweep, sweep.trials[2], SomeResult(0))));
  EXPECT_EQ(Read(out + "/windows.csv"),
            absl::StrCat(kWindowsHeader, "\n",
                         WindowRows(sweep, sweep.trials[0], SomeResult(1)),
                         WindowRows(sweep, sweep.trials[1], SomeResult(1)),
                         WindowRows(sweep, sweep.trials[2], SomeResult(0))));

  // Different results for one trial are an error.
  {
    auto rb = ResultsDir::Open(b, sweep, spec_text, ResultsDir::Mode::kResume);
    ASSERT_TRUE(rb.ok());
    ASSERT_TRUE((*rb)->Append(sweep.trials[2], SomeResult(1)).ok());
  }
  auto conflict = Merge({a, b}, out, &missing);
  ASSERT_FALSE(conflict.ok());
  EXPECT_THAT(conflict.message(), HasSubstr("trial 2 has different results"));

  // Runs of different specs are not merged.
  Write(b + "/spec.txtpb", spec_text + "# --agent-cmd prog\n");
  auto specs = Merge({a, b}, out, &missing);
  ASSERT_FALSE(specs.ok());
  EXPECT_THAT(specs.message(), HasSubstr("only runs of one spec"));
}

// The claims' verdicts follow their criteria, on made-up data.
TEST(ClaimsTest, VerdictsFollowTheCriteria) {
  PaperData data;
  data.maze_diagonal = 12.8;
  data.negative_valence = {{60, 62, 64, 66}, {50}, {40, 41, 42, 43}};
  for (double scope : {2.0, 4.0, 8.0, 16.0}) {
    data.rl_food[{0, scope}] = {20, 21, 22};
    data.rl_food[{0.5, scope}] = scope < 10 ? std::vector<double>{40, 41, 42}
                                            : std::vector<double>{10, 11, 12};
  }
  for (int d = 2; d <= 20; ++d) {
    data.el_food[{0, double(d)}] = {60.0 - 2 * d, 61.0 - 2 * d, 59.0 - 2 * d};
    data.el_food[{0.5, double(d)}] = {70, 71, 72};
  }
  std::vector<Claim> claims = EvaluateClaims(data);
  ASSERT_EQ(claims.size(), 7u);
  for (const Claim& c : claims) {
    EXPECT_TRUE(c.held) << c.claim << ": " << c.measured;
    EXPECT_FALSE(c.criterion.empty());
  }
  EXPECT_THAT(claims[0].measured, HasSubstr("window 1: 63.0 ± 2.6"));

  // Reverse every effect: nothing holds.
  data.negative_valence = {{40, 41, 42, 43}, {50}, {60, 70, 80, 90}};
  for (auto& [key, food] : data.rl_food) food = {30, 31, 32};
  for (int d = 2; d <= 20; ++d) {
    data.el_food[{0, double(d)}] = {10.0 + d, 11.0 + d, 9.0 + d};
    data.el_food[{0.5, double(d)}] = {1, 2, 3};
  }
  claims = EvaluateClaims(data);
  for (const Claim& c : claims) {
    EXPECT_FALSE(c.held) << c.claim << ": " << c.measured;
  }

  // No data: not held, and said so.
  claims = EvaluateClaims(PaperData());
  ASSERT_EQ(claims.size(), 7u);
  for (const Claim& c : claims) {
    EXPECT_FALSE(c.held);
    EXPECT_THAT(c.measured, HasSubstr("not measured"));
  }
}

// Claim 1 also looks inside the first window, and says bumps and turns
// apart; claim 2 needs the bootstrap interval below 1, not just a lower sd.
TEST(ClaimsTest, FinerCriteria) {
  PaperData data;
  data.negative_valence = {{50, 52, 54, 56}, {50, 52, 54, 56}};
  data.bumps = {{20, 21, 22, 23}, {10, 11, 12, 13}};
  data.turns = {{30, 31, 32, 33}, {40, 41, 42, 43}};
  std::vector<Claim> claims = EvaluateClaims(data);
  EXPECT_FALSE(claims[0].held) << claims[0].measured;
  EXPECT_THAT(claims[0].measured, HasSubstr("bumps 21.5 ± 1.3 → 11.5 ± 1.3"));
  data.negative_valence_bins.assign(10, {2, 3, 2, 3});
  data.negative_valence_bins[0] = {9, 10, 9, 10};
  claims = EvaluateClaims(data);
  EXPECT_TRUE(claims[0].held) << claims[0].measured;
  EXPECT_THAT(claims[0].measured, HasSubstr("ticks 0–9: 9.5 ± 0.6"));

  // A lower sd by chance: sd ratio below 1, interval not.
  data.negative_valence = {{40, 60, 45, 55, 50}, {50, 58, 42, 54, 46}};
  claims = EvaluateClaims(data);
  EXPECT_FALSE(claims[1].held) << claims[1].measured;
  EXPECT_THAT(claims[1].measured, HasSubstr("ratio 0.80"));
}

TEST(ClaimsTest, SdRatioInterval) {
  const std::vector<double> first = {10, 20, 30, 40, 50, 60, 70, 80};
  std::vector<double> half;
  for (double v : first) half.push_back(v / 2);
  const Ratio r = SdRatio(first, half);
  EXPECT_DOUBLE_EQ(r.value, 0.5);
  EXPECT_DOUBLE_EQ(r.high, 0.5);  // every resample has the same ratio
  EXPECT_EQ(SdRatio(first, half).low, r.low);  // seeded: reproducible
  const Ratio noisy = SdRatio(first, {45, 40, 50, 35, 30, 55, 60, 25});
  EXPECT_LT(noisy.low, noisy.value);
  EXPECT_GT(noisy.high, noisy.value);
}

// Verdicts over seed sets: held in more than half; the deciding choices
// are the settings whose verdict differs from the default's.
TEST(ClaimsTest, SeedSetsAndDecidingChoices) {
  auto verdict = [](std::vector<bool> held) {
    Verdict v;
    for (bool h : held) v.per_set.push_back(Claim{"c", "k", "m", h});
    return v;
  };
  EXPECT_TRUE(verdict({true, true, false}).held());
  EXPECT_FALSE(verdict({true, false}).held());
  EXPECT_EQ(verdict({true, false, true}).held_in(), 2);

  std::vector<SettingResult> results(3);
  results[0].setting = DefaultSetting();
  results[0].claims = {verdict({true, true, true}),
                       verdict({false, false, true})};
  results[1].setting.change = "RL ties: turns first";
  results[1].claims = {verdict({false, false, true}),
                       verdict({false, false, false})};
  results[2].setting.change = "maze paper-8x20";
  results[2].claims = {verdict({true, true, true}),
                       verdict({true, true, false})};
  const std::string text = DecidingChoices(results);
  EXPECT_THAT(text, HasSubstr("Claim 1 holds by default (3 of 3). It no longer "
                              "holds with: RL ties: turns first (1 of 3)."));
  EXPECT_THAT(text, HasSubstr("Claim 2 does not hold by default (1 of 3). It "
                              "holds with: maze paper-8x20 (2 of 3)."));
}

TEST(StatsTest, MeanAndSampleStandardDeviation) {
  const SampleStats s = Summarize({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5);
  EXPECT_NEAR(s.sd, 2.138, 1e-3);
  EXPECT_EQ(s.min, 2);
  EXPECT_EQ(s.max, 9);
  EXPECT_EQ(Summarize({3}).sd, 0);
  EXPECT_EQ(Summarize({}).n, 0u);
}

TEST(StatsTest, MedianOfOddAndEvenCounts) {
  EXPECT_EQ(Median({5, 1, 3}), 3);
  EXPECT_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(Median({7}), 7);
  EXPECT_EQ(Median({}), 0);
}

}  // namespace
}  // namespace umwelt::experiments
