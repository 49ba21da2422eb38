// `umwelt reproduce --factorial` as a user runs it: a small factorial (2
// runs per setting, 2 seed sets) with its report, checked again by
// tests/experiments/check_claims.py; then the same factorial in two shards,
// merged, which must give what the one run wrote.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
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
  return absl::StrCat(::testing::TempDir(), "/factorial_cli_", name, "_",
                      ::testing::UnitTest::GetInstance()->random_seed());
}

std::string Read(const std::string& path) {
  auto text = ReadTextFile(path);
  return text.ok() ? *text : "";
}

// A report without its "- Run:" line (the date and the time it took).
std::string WithoutRunLine(const std::string& report) {
  std::vector<std::string> kept;
  for (const auto& line : Lines(report)) {
    if (line.rfind("- Run:", 0) != 0) kept.push_back(line);
  }
  return absl::StrJoin(kept, "\n");
}

// A CSV file's rows in order, without a wall_s column (no two runs share
// it); the trials finish in any order.
std::string WithoutWallTime(const std::string& csv) {
  std::vector<std::string> rows = Lines(csv);
  if (rows.empty()) return "";
  std::sort(rows.begin() + 1, rows.end());
  std::vector<std::string> header = absl::StrSplit(rows[0], ',');
  const auto at = std::find(header.begin(), header.end(), "wall_s");
  const size_t col = static_cast<size_t>(at - header.begin());
  std::string out;
  for (const auto& row : rows) {
    std::vector<std::string> cells = absl::StrSplit(row, ',');
    if (col < cells.size()) cells.erase(cells.begin() + col);
    absl::StrAppend(&out, absl::StrJoin(cells, ","), "\n");
  }
  return out;
}

std::vector<std::string> Args(const std::string& out,
                              std::vector<std::string> more = {}) {
  std::vector<std::string> args = {
      "reproduce",   "--factorial", "--reps", "2", "--seed-sets", "2",
      "--transport", "in-process",  "--out",  out, "--quiet"};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

void ExpectSameRun(const std::string& one, const std::string& merged) {
  EXPECT_EQ(WithoutRunLine(Read(one + "/FACTORIAL.md")),
            WithoutRunLine(Read(merged + "/FACTORIAL.md")));
  int compared = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(one + "/choose")) {
    if (entry.path().filename() != "trials.csv" &&
        entry.path().filename() != "enactions.csv") {
      continue;
    }
    const std::string rel =
        std::filesystem::relative(entry.path(), one).string();
    EXPECT_EQ(WithoutWallTime(Read(entry.path().string())),
              WithoutWallTime(Read(merged + "/" + rel)))
        << rel;
    ++compared;
  }
  // 24 EL and 24 RL arms on 2 seed sets, each with its trials.csv and
  // enactions.csv (an RL arm's holds only its header).
  EXPECT_EQ(compared, 2 * (24 + 24) * 2);
}

TEST(FactorialCliTest, WritesTheReportChecksAgainAndShardsMergeToTheSame) {
  const std::string one = Dir("one");
  RunResult r = RunCli(Args(one), absl::Minutes(10));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("The factorial, in"));
  const std::string report = Read(one + "/FACTORIAL.md");
  for (const char* part :
       {"**The defaults**", "**The best-fitting reading**",
        "## Chosen on seed sets 1–2, confirmed on seed sets 3–4",
        "## The choices", "144 readings", "`paper-8x20` from δ = 21.5",
        "## Every reading", "## Which choice decides which claim",
        "## Can every claim hold?", "## The paper's numbers", "## Traps",
        "figures/defaults/fig4-el-traps.png", "### The best reading",
        "A trapped run and a free one"}) {
    EXPECT_THAT(report, HasSubstr(part));
  }
  int readings = 0;
  for (const auto& line : Lines(report)) {
    if (line.rfind("| ", 0) == 0 && line.size() > 2 && isdigit(line[2]) &&
        line.find("/2") != std::string::npos) {
      ++readings;
    }
  }
  EXPECT_EQ(readings, 144 + 7);  // the readings and the confirmation rows

  RunResult check =
      Subprocess::Start(
          {"/usr/bin/python3",
           UMWELT_TEST_SOURCE("tests/experiments/check_claims.py"), one})
          ->Wait(absl::Minutes(5));
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
  EXPECT_THAT(check.out, HasSubstr("cells recomputed"));
  EXPECT_THAT(check.out, ::testing::Not(HasSubstr("MISMATCH")));

  // A second run into the same directory is refused without --resume.
  r = RunCli(Args(one), absl::Minutes(1));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--resume"));

  const std::string a = Dir("shard0"), b = Dir("shard1"), m = Dir("merged");
  for (const auto& [dir, shard] : {std::pair{a, "0/2"}, std::pair{b, "1/2"}}) {
    r = RunCli(Args(dir, {"--shard", shard}), absl::Minutes(10));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, HasSubstr("merge the shards"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/FACTORIAL.md"));
  }
  r = RunCli({"merge", "--out", m, a, b}, absl::Minutes(10));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ExpectSameRun(one, m);
}

TEST(FactorialCliTest, AShardWithoutTheFactorialIsAUsageError) {
  RunResult r = RunCli({"reproduce", "--shard", "0/2", "--out", Dir("x")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--factorial"));
  r = RunCli({"reproduce", "--factorial", "--sensitivity", "--out", Dir("y")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("not both"));
}

}  // namespace
}  // namespace umwelt::client::testing
