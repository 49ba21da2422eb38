// `umwelt trace`, end to end: a known short recording of an annotating EL
// agent (tests/record/trace/) drawn and written as the CSV checked in
// beside it; an old recording without annotations; a session on a server,
// running and ended; and every input it must refuse, with the exit code
// it must refuse it with.
#include <stdlib.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "server/service/session.h"
#include "tests/client/test_support.h"
#include "tests/paths.h"
#include "tests/server/test_support.h"

namespace umwelt::record {
namespace {

using client::testing::RunCli;
using client::testing::RunResult;
using client::testing::TestServer;

std::string TempDir() {
  std::string tmpl = absl::StrCat(::testing::TempDir(), "/trace_test_XXXXXX");
  EXPECT_NE(mkdtemp(tmpl.data()), nullptr);
  return tmpl;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A PNG's width and height, from its IHDR chunk; {0, 0} if it is not one.
std::pair<uint32_t, uint32_t> PngSize(const std::string& path) {
  const std::string png = ReadFile(path);
  if (png.size() < 24 || png.compare(1, 3, "PNG") != 0 ||
      png.compare(12, 4, "IHDR") != 0) {
    return {0, 0};
  }
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) {
      v = v << 8 | static_cast<unsigned char>(png[at + i]);
    }
    return v;
  };
  return {be32(16), be32(20)};
}

const char* const kKnown = "tests/record/trace/el-annotated.umwrec";

TEST(Trace, AKnownRecordingDrawsItsBracketsAndWritesTheExpectedCsv) {
  const std::string dir = TempDir();
  RunResult r = RunCli(
      {"trace", UMWELT_TEST_SOURCE(kKnown), "--out", dir + "/trace.png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 150 ticks of one agent: two bands of 100 ticks, 14 pixels a tick.
  EXPECT_EQ(
      PngSize(dir + "/trace.png"),
      (std::pair<uint32_t, uint32_t>{150 + 100 * 14 + 30, 50 + 2 * 80 + 90}));
  EXPECT_NE(r.out.find("trace.png: 1580x300, 2 bands of 100 ticks"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("trace.csv: 150 rows"), std::string::npos) << r.out;
  EXPECT_EQ(
      ReadFile(dir + "/trace.csv"),
      ReadFile(UMWELT_TEST_SOURCE("tests/record/trace/el-annotated.csv")));
  // Only the picture and the CSV are left.
  for (const char* left : {"/trace.gp", "/trace.dat", "/trace.gnuplot.log"}) {
    EXPECT_TRUE(ReadFile(dir + left).empty()) << left;
  }
  // Folded in rows of 50, and a range of it.
  r = RunCli({"trace", UMWELT_TEST_SOURCE(kKnown), "--out", dir + "/part.png",
              "--ticks-per-row", "50", "--from-tick", "20", "--to-tick",
              "119"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(
      PngSize(dir + "/part.png"),
      (std::pair<uint32_t, uint32_t>{150 + 50 * 14 + 30, 50 + 3 * 80 + 90}));
  const auto lines =
      absl::StrSplit(ReadFile(dir + "/part.csv"), '\n', absl::SkipEmpty());
  const std::vector<std::string> rows(lines.begin(), lines.end());
  ASSERT_EQ(rows.size(), 101u);
  EXPECT_EQ(rows[1].substr(0, 3), "20,");
  EXPECT_EQ(rows.back().substr(0, 4), "119,");
}

// A recording made before annotations: what the server knows, under the
// paper's valences or a file's.
TEST(Trace, AnOldRecordingWithoutAnnotationsShowsWhatTheServerKnows) {
  const std::string dir = TempDir();
  const std::string old = UMWELT_TEST_SOURCE("fuzz/corpus/two-agents.umwrec");
  RunResult r = RunCli({"trace", old, "--out", dir + "/old.png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> rows =
      absl::StrSplit(ReadFile(dir + "/old.csv"), '\n', absl::SkipEmpty());
  ASSERT_GT(rows.size(), 2u);
  EXPECT_EQ(rows[0], "tick,agent,experiment,success,valence,text");
  bool both = false;
  for (size_t i = 1; i < rows.size(); ++i) {
    const std::vector<std::string> f = absl::StrSplit(rows[i], ',');
    ASSERT_EQ(f.size(), 6u) << rows[i];
    EXPECT_TRUE(f[5].empty());
    if (f[2] == "step") {
      EXPECT_EQ(f[4], f[3] == "1" ? "10" : "-1") << rows[i];
    }
    if (f[2] == "turn_left") {
      EXPECT_EQ(f[4], "-0.3") << rows[i];
    }
    both |= f[1] == "agent-2";
  }
  EXPECT_TRUE(both);
  const std::string valences = dir + "/v.val";
  std::ofstream(valences) << "step_ok 1\nstep_fail -5\nturn_left 0\n"
                             "turn_right 0\n";
  r = RunCli({"trace", old, "--out", dir + "/mine.png", "--agent", "agent-2",
              "--valences", valences});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = absl::StrSplit(ReadFile(dir + "/mine.csv"), '\n', absl::SkipEmpty());
  for (size_t i = 1; i < rows.size(); ++i) {
    const std::vector<std::string> f = absl::StrSplit(rows[i], ',');
    EXPECT_EQ(f[1], "agent-2");
    if (f[2] == "step") {
      EXPECT_EQ(f[4], f[3] == "1" ? "1" : "-5") << rows[i];
    }
  }
}

TEST(Trace, InputsThatCannotBeTracedAreRefusedWithTheirReason) {
  const std::string dir = TempDir();
  const std::string known = UMWELT_TEST_SOURCE(kKnown);
  const std::string out = dir + "/t.png";
  const std::string text = dir + "/notes.txt";
  std::ofstream(text) << "not a recording\n";
  const std::string bad_valences = dir + "/bad.val";
  std::ofstream(bad_valences) << "step_ok 1\n";
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"trace", known, "--out", out, "--agent", "agent-9"},
       "has no agent 'agent-9' (its agents: agent-1)"},
      {{"trace", known, "--out", out, "--from-tick", "9", "--to-tick", "3"},
       "--to-tick 3 lies before --from-tick 9: the range is empty"},
      {{"trace", known, "--out", out, "--from-tick", "5000"},
       "holds ticks 0 to 149"},
      {{"trace", text, "--out", out}, "notes.txt"},
      {{"trace", dir + "/missing.umwrec", "--out", out}, "missing.umwrec"},
      {{"trace", known, "--out", dir + "/t.jpg"}, "must end in .png"},
      {{"trace", known, "--out", out, "--valences", bad_valences},
       "step_fail is missing"},
      {{"trace", known, "--out", out, "--ticks-per-row", "5"},
       "--ticks-per-row"},
  };
  for (const Case& c : cases) {
    RunResult r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args.back() << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
  }
  RunResult r = RunCli(
      {"trace", known, "--out", out, "--gnuplot", dir + "/no-such-gnuplot"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("no-such-gnuplot"), std::string::npos) << r.err;
}

// A session on the server, traced while it runs (up to the tick it had
// resolved) and after its end; its annotations come from the tick stream.
TEST(Trace, ASessionIsTracedFromItsTickStream) {
  const std::string dir = TempDir();
  TestServer server;
  v1::SessionConfig config;
  config.set_tick_limit(40);
  const std::string id = server.Create(config).session_id();
  auto session = *server.server().registry().Get(id);
  v1::JoinRequest join;
  auto agent = session->Join(join);
  ASSERT_TRUE(agent.ok());
  auto play = [&](uint64_t from, uint64_t to) {
    for (uint64_t t = from; t < to; ++t) {
      v1::Experiment e = service::Exp(*agent, t, t + 1);
      e.mutable_annotation()->set_text(absl::StrCat("note ", t));
      session->Submit(e, [](absl::StatusOr<const v1::Result*> r) {
        ASSERT_TRUE(r.ok()) << r.status();
      });
    }
  };
  play(0, 25);
  const std::string out = dir + "/live.png";
  RunResult r =
      RunCli({"--server", server.address(), "trace", id, "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> rows =
      absl::StrSplit(ReadFile(dir + "/live.csv"), '\n', absl::SkipEmpty());
  ASSERT_EQ(rows.size(), 26u);
  EXPECT_EQ(rows[25].substr(0, 16), "24,agent-1,step,") << rows[25];
  EXPECT_EQ(rows[25].substr(rows[25].size() - 8), ",note 24") << rows[25];

  play(25, 40);
  r = RunCli({"--server", server.address(), "trace", id, "--out", out,
              "--from-tick", "30"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = absl::StrSplit(ReadFile(dir + "/live.csv"), '\n', absl::SkipEmpty());
  EXPECT_EQ(rows.size(), 11u);

  r = RunCli({"--server", server.address(), "trace", "s-none", "--out", out});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << r.err;
  r = RunCli({"--server", server.address(), "trace", id, "--out", out,
              "--agent", "agent-4"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("has no agent 'agent-4'"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace umwelt::record
