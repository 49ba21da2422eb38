// `umwelt sweep`, `umwelt merge` and `umwelt reproduce` as a user runs them:
// exit codes, messages, and a small reproduction with its report, figures
// and claims table.
#include <signal.h>
#include <sys/stat.h>

#include <fstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/config_file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"

namespace umwelt::client::testing {
namespace {

using ::testing::HasSubstr;

std::string Dir(const std::string& name) {
  return absl::StrCat(::testing::TempDir(), "/sweep_cli_", name, "_",
                      ::testing::UnitTest::GetInstance()->random_seed());
}

std::string Read(const std::string& path) {
  auto text = ReadTextFile(path);
  return text.ok() ? *text : "";
}

TEST(SweepCliTest, ABadSpecIsAUsageErrorNamingTheField) {
  const std::string spec = WriteTempFile(
      ".txtpb", "arms { agent: AGENT_KIND_RL scope { values: -1 } }\n");
  RunResult r = RunCli({"sweep", spec, "--out", Dir("bad")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("arms[0].scope: scope -1 is not in (0, 1e6]"));
  EXPECT_THAT(r.err, HasSubstr(spec));

  const std::string typo = WriteTempFile(".txtpb", "arms { agnet: 1 }\n");
  r = RunCli({"sweep", typo});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(":1:8"));

  r = RunCli({"sweep", spec, "--shard", "3/3"});
  EXPECT_EQ(r.exit_code, 2);
}

TEST(SweepCliTest, SweepsResumesAndMerges) {
  const std::string spec = WriteTempFile(
      ".txtpb",
      "ticks: 40 window: 20 repetitions: 2 arms { agent: AGENT_KIND_RL alpha "
      "{ values: [0, 0.5] } }\n");
  const std::string out = Dir("out");
  RunResult r = RunCli({"sweep", spec, "--out", out}, absl::Seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("4 of 4 done"));
  EXPECT_EQ(Lines(Read(out + "/trials.csv")).size(), 5u);

  // Again into the same directory: refused without --resume …
  r = RunCli({"sweep", spec, "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--resume"));
  // … and nothing to do with it.
  r = RunCli({"sweep", spec, "--out", out, "--resume"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 trials run"));

  // Two shards, merged.
  const std::string s0 = Dir("s0"), s1 = Dir("s1"), merged = Dir("merged");
  ASSERT_EQ(RunCli({"sweep", spec, "--out", s0, "--shard", "0/2", "--quiet"},
                   absl::Seconds(60))
                .exit_code,
            0);
  r = RunCli({"merge", "--out", merged, s0});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("2 trials are in none of the directories"));
  ASSERT_EQ(RunCli({"sweep", spec, "--out", s1, "--shard", "1/2", "--quiet"},
                   absl::Seconds(60))
                .exit_code,
            0);
  r = RunCli({"merge", "--out", merged, s0, s1});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(Read(merged + "/trials.csv")).size(), 5u);
}

TEST(SweepCliTest, InterruptedSweepSaysHowToResume) {
  const std::string spec = WriteTempFile(
      ".txtpb",
      "ticks: 20 concurrency: 1 arms { agent: AGENT_KIND_COMMAND command: "
      "\"sleep 20\" alpha { values: [0, 0.5, 1] } }\n");
  const std::string out = Dir("interrupted");
  auto child = StartCli({"sweep", spec, "--out", out});
  // Interrupt once the first trial's agent runs: the sweep has caught
  // SIGINT by then (before it, the signal would kill the process).
  const absl::Time until = absl::Now() + absl::Seconds(60);
  struct stat st {};
  while (stat((out + "/logs").c_str(), &st) != 0 && absl::Now() < until) {
    absl::SleepFor(absl::Milliseconds(10));
  }
  ASSERT_EQ(stat((out + "/logs").c_str(), &st), 0) << "no trial started";
  kill(child->pid(), SIGINT);
  RunResult r = child->Wait(absl::Seconds(15));
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err,
              HasSubstr("interrupted; run the same command with --resume"));
}

// A small reproduction: the report, its three figures and the claims.
TEST(SweepCliTest, ReproduceWritesTheReport) {
  const std::string out = Dir("reproduce");
  RunResult r = RunCli({"reproduce", "--reps", "2", "--out", out, "--quiet"},
                       absl::Minutes(8));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("The paper's claims ("));
  const std::string report = Read(out + "/REPORT.md");
  for (const char* part :
       {"## The maze", "S...#.....", "## 1. Reduction in negative valence",
        "## 2. Foraging of the RL agent", "## 3. Foraging of the EL agent",
        "## 4. The paper's claims", "figures/fig1-negative-valence.png",
        "figures/fig2-rl-foraging.png", "figures/fig3-el-foraging.png",
        "2 runs per setting", "122 trials"}) {
    EXPECT_THAT(report, HasSubstr(part));
  }
  int verdicts = 0;
  for (const auto& line : Lines(report)) {
    if (line.find("| **held** |") != std::string::npos ||
        line.find("| **not held** |") != std::string::npos) {
      ++verdicts;
    }
  }
  EXPECT_EQ(verdicts, 7);
  for (const char* png : {"fig1-negative-valence.png", "fig2-rl-foraging.png",
                          "fig3-el-foraging.png"}) {
    const std::string data = Read(absl::StrCat(out, "/figures/", png));
    ASSERT_GT(data.size(), 1000u) << png;
    EXPECT_EQ(data.substr(1, 3), "PNG") << png;
  }
  EXPECT_EQ(Lines(Read(out + "/trials.csv")).size(), 123u);
}

}  // namespace
}  // namespace umwelt::client::testing
