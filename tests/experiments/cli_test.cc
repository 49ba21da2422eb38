// `umwelt sweep`, `umwelt merge` and `umwelt reproduce` as a user runs them:
// exit codes, messages, and a small reproduction with its report, figures
// and claims table.
#include <signal.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "client/config_file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"
#include "tests/paths.h"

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
  // (This shard with two requests in flight on each stream.)
  ASSERT_EQ(RunCli({"sweep", spec, "--out", s1, "--shard", "1/2", "--quiet",
                    "--depth", "2"},
                   absl::Seconds(60))
                .exit_code,
            0);
  r = RunCli({"merge", "--out", merged, s0, s1});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(Read(merged + "/trials.csv")).size(), 5u);
  // The same shard over the embedded server's loopback port: the same rows.
  const std::string tcp = Dir("tcp");
  ASSERT_EQ(RunCli({"sweep", spec, "--out", tcp, "--shard", "1/2", "--quiet",
                    "--over-tcp"},
                   absl::Seconds(60))
                .exit_code,
            0);
  // (Rows are written as trials end: compared in any order.)
  auto rows = [](const std::string& path) {
    auto lines = Lines(Read(path));
    std::sort(lines.begin(), lines.end());
    return lines;
  };
  EXPECT_EQ(rows(tcp + "/windows.csv"), rows(s1 + "/windows.csv"));
  r = RunCli({"sweep", spec, "--out", Dir("tcp-remote"), "--over-tcp",
              "--server", "127.0.0.1:1"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--over-tcp"));
  r = RunCli({"sweep", spec, "--out", Dir("bad"), "--depth", "0"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--depth"));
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

// A small reproduction: the report, its three figures and the claims, each
// tested on three seed sets.
TEST(SweepCliTest, ReproduceWritesTheReport) {
  const std::string out = Dir("reproduce");
  RunResult r = RunCli({"reproduce", "--reps", "2", "--out", out, "--quiet"},
                       absl::Minutes(8));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("The paper's claims ("));
  EXPECT_THAT(r.out, HasSubstr("each tested on 3 seed sets"));
  const std::string report = Read(out + "/REPORT.md");
  for (const char* part : {"## The maze",
                           "S...#.....",
                           "## 1. Reduction in negative valence",
                           "## 2. Foraging of the RL agent",
                           "## 3. Foraging of the EL agent",
                           "## 5. The paper's claims",
                           "## 4. When the EL agent is trapped",
                           "figures/fig1-negative-valence.png",
                           "figures/fig2-rl-foraging.png",
                           "figures/fig3-el-foraging.png",
                           "figures/fig4-el-traps.png",
                           "### A trapped run and a free one",
                           "figures/trace-trapped.png",
                           "figures/trace-free.png",
                           "each 2 runs per setting",
                           "366 trials",
                           "base seeds 1, 2, 3",
                           "EL proclivity `EL_PROCLIVITY_EXPECTED_VALENCE`",
                           "(the defaults)",
                           "Placed, as the server counted",
                           "ticks 0–9"}) {
    EXPECT_THAT(report, HasSubstr(part));
  }
  int verdicts = 0;
  for (const auto& line : Lines(report)) {
    if (line.find("held in ") != std::string::npos &&
        line.find(" of 3** |") != std::string::npos) {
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
  for (int k = 1; k <= 3; ++k) {
    const std::string set = absl::StrCat(out, "/seed-set-", k);
    EXPECT_EQ(Lines(Read(set + "/trials.csv")).size(), 123u) << set;
    EXPECT_THAT(Read(set + "/spec.txtpb"),
                HasSubstr(absl::StrCat("base_seed: ", k)));
  }
}

// The sensitivity run: every setting's report, and the table of settings
// × claims whose cells are the settings' own verdicts.
TEST(SweepCliTest, ReproduceSensitivityWritesTheTable) {
  const std::string out = Dir("sensitivity");
  // In process: 10 settings of 2 seed sets are 2440 trials, and the table,
  // not the transport, is under test here (RunnerTest compares transports).
  RunResult r =
      RunCli({"reproduce", "--sensitivity", "--reps", "2", "--seed-sets", "2",
              "--transport", "in-process", "--out", out, "--quiet"},
             absl::Minutes(10));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("Which choice decides each claim:"));
  const std::string table = Read(out + "/SENSITIVITY.md");
  EXPECT_THAT(table, HasSubstr("## What decides each claim"));
  int rows = 0, claims = 0;
  for (const auto& line : Lines(table)) {
    if (line.rfind("| [", 0) == 0) ++rows;
    if (line.rfind("- Claim ", 0) == 0) ++claims;
  }
  EXPECT_EQ(claims, 7);
  EXPECT_EQ(rows, 10);
  // Each row's cells are its setting's report's verdicts, "k/n" for "held
  // in k of n".
  for (const auto& line : Lines(table)) {
    if (line.rfind("| [", 0) != 0) continue;
    const std::string name = line.substr(3, line.find(']') - 3);
    std::vector<std::string> cells = absl::StrSplit(line, '|');
    std::vector<std::string> from_table;
    for (size_t i = 3; i + 2 < cells.size(); ++i) {
      from_table.push_back(absl::StrReplaceAll(
          std::string(absl::StripAsciiWhitespace(cells[i])), {{"**", ""}}));
    }
    std::vector<std::string> from_report;
    for (const auto& l :
         Lines(Read(absl::StrCat(out, "/sensitivity/", name, "/REPORT.md")))) {
      const size_t at = l.find("held in ");
      if (at == std::string::npos || l.rfind("| ", 0) != 0) continue;
      const std::string k_of_n = l.substr(at + 8, l.find("**", at) - at - 8);
      from_report.push_back(absl::StrReplaceAll(k_of_n, {{" of ", "/"}}));
    }
    EXPECT_EQ(from_table, from_report) << name;
  }
  for (const char* name :
       {"default", "rl-turns-first", "rl-random-ties", "rl-fixed-disc",
        "el-weighted", "el-learned-depth", "maze-8x20", "el-georgeon",
        "el-laplace", "food-spread"}) {
    const std::string dir = absl::StrCat(out, "/sensitivity/", name);
    const std::string report = Read(dir + "/REPORT.md");
    EXPECT_THAT(report, HasSubstr("../../SENSITIVITY.md")) << name;
    EXPECT_THAT(table, HasSubstr(absl::StrCat("[", name, "](sensitivity/", name,
                                              "/REPORT.md)")));
    EXPECT_EQ(Lines(Read(dir + "/seed-set-2/trials.csv")).size(), 123u) << name;
  }
  EXPECT_THAT(Read(out + "/sensitivity/maze-8x20/REPORT.md"),
              HasSubstr("S...#.........#....."));
  // An independent reading of the CSV files gives every cell again.
  RunResult check =
      Subprocess::Start(
          {"/usr/bin/python3",
           UMWELT_TEST_SOURCE("tests/experiments/check_claims.py"), out})
          ->Wait(absl::Minutes(3));
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
  EXPECT_THAT(check.out, HasSubstr("460 of 460 cells"));
  EXPECT_THAT(Read(out + "/sensitivity/rl-fixed-disc/seed-set-1/spec.txtpb"),
              HasSubstr("scope_mode: RL_SCOPE_MODE_FIXED_DISC"));
}

}  // namespace
}  // namespace umwelt::client::testing
