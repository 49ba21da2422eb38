// The paper's two behavioural claims, averaged over 15 seeded trials of
// 1000 ticks on paper-8x10, each agent a gRPC client of a real server:
//   - the EL agent (α = 0, default d) enacts fewer negative-valence
//     interactions in the last 100-tick window than in the first (§5.A);
//   - the RL agent eats more food with a scope that covers the maze than
//     with δ = 2 (§5.B).
// Nothing here is tuned to make a claim hold: seeds are 1 … 15 for the
// world and the agent alike, and every figure is printed.
#include <cstdio>
#include <functional>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "agents/harness/run.h"
#include "gtest/gtest.h"
#include "tests/agents/test_support.h"

namespace umwelt::harness::testing {
namespace {

constexpr int kTrials = 15;
// The farthest two cells of the 10x8 maze are sqrt(9² + 7²) ≈ 11.4 apart.
constexpr double kWholeMaze = 12;

// Plays `trials` trials of `make(seed)` over gRPC, two at a time (the
// machines this runs on have two cores), and returns the reports by trial.
std::vector<Report> PlayTrials(
    const std::string& address, int trials,
    const std::function<std::unique_ptr<Policy>(uint64_t)>& make) {
  std::vector<Report> reports(static_cast<size_t>(trials));
  absl::Mutex mu;
  int next = 0;
  auto worker = [&] {
    while (true) {
      int trial;
      {
        absl::MutexLock lock(&mu);
        if (next == trials) return;
        trial = next++;
      }
      const uint64_t seed = static_cast<uint64_t>(trial) + 1;
      const std::string id = CreateSession(
          address,
          Config(absl::StrFormat("maze { builtin: \"paper-8x10\" } seed: %d "
                                 "tick_limit: 1000",
                                 seed)));
      auto policy = make(seed);
      auto report = harness::Run(*policy, JoinOptions(address, id));
      EXPECT_TRUE(report.ok()) << report.status();
      if (report.ok()) reports[static_cast<size_t>(trial)] = *report;
    }
  };
  std::thread a(worker), b(worker);
  a.join();
  b.join();
  return reports;
}

TEST(BehaviourTest, ElNegativeValenceFallsFromTheFirstToTheLastWindow) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  auto reports = PlayTrials(server->address(), kTrials, [](uint64_t seed) {
    return std::unique_ptr<Policy>(MakeEl(seed, /*alpha=*/0));
  });
  double first = 0, last = 0;
  std::string table = "seed  first-window  last-window\n";
  for (size_t i = 0; i < reports.size(); ++i) {
    ASSERT_EQ(reports[i].windows.size(), 10u) << "trial " << i;
    const uint64_t f = reports[i].windows.front().totals.negatives;
    const uint64_t l = reports[i].windows.back().totals.negatives;
    first += static_cast<double>(f);
    last += static_cast<double>(l);
    table += absl::StrFormat("%4d  %12d  %11d\n", i + 1, f, l);
  }
  first /= kTrials;
  last /= kTrials;
  table += absl::StrFormat("mean  %12.2f  %11.2f\n", first, last);
  std::printf(
      "EL negative-valence enactions per 100-tick window, d=%d, "
      "alpha=0:\n%s",
      el::Options().depth, table.c_str());
  ::testing::Test::RecordProperty("el_negatives_first_window_mean",
                                  absl::StrFormat("%.2f", first));
  ::testing::Test::RecordProperty("el_negatives_last_window_mean",
                                  absl::StrFormat("%.2f", last));
  EXPECT_LT(last, first) << table;
}

TEST(BehaviourTest, RlWithTheWholeMazeInScopeEatsMoreThanWithScopeTwo) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  auto whole = PlayTrials(server->address(), kTrials, [](uint64_t seed) {
    return std::unique_ptr<Policy>(MakeRl(seed, kWholeMaze));
  });
  auto narrow = PlayTrials(server->address(), kTrials, [](uint64_t seed) {
    return std::unique_ptr<Policy>(MakeRl(seed, 2));
  });
  double whole_food = 0, narrow_food = 0;
  std::string table = absl::StrFormat("seed  scope %g  scope 2\n", kWholeMaze);
  for (int i = 0; i < kTrials; ++i) {
    const uint64_t w = whole[static_cast<size_t>(i)].score.food();
    const uint64_t n = narrow[static_cast<size_t>(i)].score.food();
    ASSERT_EQ(whole[static_cast<size_t>(i)].totals.ticks, 1000u);
    ASSERT_EQ(narrow[static_cast<size_t>(i)].totals.ticks, 1000u);
    whole_food += static_cast<double>(w);
    narrow_food += static_cast<double>(n);
    table += absl::StrFormat("%4d  %8d  %7d\n", i + 1, w, n);
  }
  whole_food /= kTrials;
  narrow_food /= kTrials;
  table += absl::StrFormat("mean  %8.2f  %7.2f\n", whole_food, narrow_food);
  std::printf("RL (planner, gamma=0.9, alpha=0) food eaten in 1000 ticks:\n%s",
              table.c_str());
  ::testing::Test::RecordProperty("rl_food_whole_maze_mean",
                                  absl::StrFormat("%.2f", whole_food));
  ::testing::Test::RecordProperty("rl_food_scope_2_mean",
                                  absl::StrFormat("%.2f", narrow_food));
  EXPECT_GT(whole_food, narrow_food) << table;
}

}  // namespace
}  // namespace umwelt::harness::testing
