// The agent binaries as a user runs them, as subprocesses: --embedded, a
// session created by one agent and joined by the other, metrics files, and
// the exit codes of cli.h.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "tests/agents/test_support.h"
#include "tests/child_process.h"
#include "tests/paths.h"

namespace umwelt::harness::testing {
namespace {

const std::string kEl = UMWELT_EL_PATH;
const std::string kRl = UMWELT_RL_PATH;

struct Output {
  int exit_code = -1;
  std::string text;  // stdout and stderr
};

int ExitCode(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

Output RunCommand(const std::string& command) {
  Output out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) {
    ADD_FAILURE() << "cannot run " << command;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.text.append(buf, n);
  out.exit_code = ExitCode(pclose(pipe));
  return out;
}

// A program started with its stdout and stderr on a pipe, read line by line.
class Child {
 public:
  explicit Child(const std::vector<std::string>& argv) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return;
    pid_ = test_child::Spawn(argv, {.out = fds[1], .err = fds[1]});
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
  }
  ~Child() {
    if (pid_ > 0 && !waited_) {
      kill(pid_, SIGKILL);
      Wait();
    }
    if (out_ != nullptr) fclose(out_);
  }
  // The next line (without '\n'); false at the end of the output.
  bool ReadLine(std::string* line) {
    char buf[4096];
    if (out_ == nullptr || fgets(buf, sizeof buf, out_) == nullptr) {
      return false;
    }
    *line = buf;
    if (!line->empty() && line->back() == '\n') line->pop_back();
    text_ += *line + "\n";
    return true;
  }
  // Reads the rest of the output, then waits for the exit code.
  int Wait() {
    std::string line;
    while (ReadLine(&line)) {
    }
    int status = 0;
    waitpid(pid_, &status, 0);
    waited_ = true;
    return ExitCode(status);
  }
  void Signal(int sig) { kill(pid_, sig); }
  const std::string& text() const { return text_; }

 private:
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  bool waited_ = false;
  std::string text_;
};

// Reads `child`'s lines until one starts with "session " and returns the
// id in it ("" if none came).
std::string ReadSessionId(Child& child) {
  std::string line;
  while (child.ReadLine(&line)) {
    if (absl::StartsWith(line, "session ")) {
      std::vector<std::string> words = absl::StrSplit(line, ' ');
      return words[1];
    }
  }
  return "";
}

std::string ReadWhole(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TempPath(const std::string& name) {
  return absl::StrCat("/tmp/umwelt_agents_cli_", getpid(), "_", name);
}

TEST(CliTest, EmbeddedElPrintsWindowsTotalsAndTheMaze) {
  Output out = RunCommand(kEl + " --embedded --ticks 200");
  ASSERT_EQ(out.exit_code, 0) << out.text;
  for (const char* expected :
       {"an in-process umwelt-server", "maze paper-8x10, 10x8, world seed 1",
        "200 ticks", "enactive body",
        "negative = enactions of negative "
        "valence",
        "       0-99 ", "    100-199 ", "played 200 ticks (0-199)", "TRUNCATED",
        "negative-valence enactions", "food eaten", "learned composites",
        "the maze after 200 ticks:", "# wall"}) {
    EXPECT_TRUE(absl::StrContains(out.text, expected))
        << "missing '" << expected << "' in\n"
        << out.text;
  }
  // Ten rows of ten cells follow, the maze's, with its walls and one body.
  const size_t at = out.text.find("the maze after 200 ticks:\n");
  ASSERT_NE(at, std::string::npos);
  std::vector<std::string> rows =
      absl::StrSplit(out.text.substr(at + 26), '\n');
  ASSERT_GE(rows.size(), 8u);
  int bodies = 0;
  for (int y = 0; y < 8; ++y) {
    EXPECT_EQ(rows[static_cast<size_t>(y)].size(), 10u) << rows[y];
    for (char c : rows[static_cast<size_t>(y)]) {
      EXPECT_TRUE(absl::StrContains("#.*^>v<", std::string(1, c))) << c;
      bodies += absl::StrContains("^>v<", std::string(1, c)) ? 1 : 0;
    }
  }
  EXPECT_EQ(bodies, 1);
  // Same seeds, same run: the output is reproducible but for the port and
  // the session id.
  Output again = RunCommand(kEl + " --embedded --ticks 200");
  auto tail = [](const std::string& s) {
    std::string t = s.substr(s.find("\nper 100-tick window"));
    const size_t id = t.find("of session ");
    return t.erase(id, t.find(';', id) - id);
  };
  EXPECT_EQ(tail(out.text), tail(again.text));
}

TEST(CliTest, EmbeddedRlWritesMetrics) {
  const std::string csv = TempPath("rl.csv");
  Output out = RunCommand(kRl +
                          " --embedded --ticks 150 --scope 12 "
                          "--metrics-out " +
                          csv);
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_TRUE(absl::StrContains(out.text, "scoped body, scope 12"));
  EXPECT_TRUE(absl::StrContains(out.text, "total reward")) << out.text;
  std::vector<std::string> lines =
      absl::StrSplit(ReadWhole(csv), '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 1u + 150u + 1u);
  EXPECT_EQ(lines[0],
            "kind,tick,seq,experiment,success,valence,reward,negative,bump,"
            "step,food,memory,intention_length,idle");
  EXPECT_TRUE(absl::StartsWith(lines[1], "tick,0,1,")) << lines[1];
  EXPECT_TRUE(absl::StartsWith(lines.back(), "summary,150,150,,"))
      << lines.back();
  // The summary's food is the server's count, which the rows add up to for
  // a scoped body.
  int food_rows = 0;
  for (size_t i = 1; i + 1 < lines.size(); ++i) {
    std::vector<std::string> f = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(f.size(), 14u) << lines[i];
    food_rows += f[10] == "1" ? 1 : 0;
  }
  std::vector<std::string> summary = absl::StrSplit(lines.back(), ',');
  ASSERT_EQ(summary.size(), 14u);
  EXPECT_EQ(summary[10], absl::StrCat(food_rows));
  EXPECT_TRUE(absl::StrContains(
      out.text, absl::StrCat("food eaten                   ", food_rows)))
      << out.text;
  std::remove(csv.c_str());
}

// `umwelt-el --create --agents 2` prints the session id and waits;
// `umwelt-rl --session ID` joins it and both play in lockstep.
TEST(CliTest, OneAgentCreatesTheSessionAndTheOtherJoins) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  const std::string csv = TempPath("el.csv");
  Child el({kEl, "--server", server->address(), "--create", "--agents", "2",
            "--ticks", "300", "--world-seed", "5", "--seed", "2", "--name",
            "first", "--metrics-out", csv});
  const std::string session_id = ReadSessionId(el);
  ASSERT_FALSE(session_id.empty()) << el.text();
  Output rl = RunCommand(absl::StrCat(kRl, " --server ", server->address(),
                                      " --session ", session_id,
                                      " --scope 4 --name second"));
  const int el_code = el.Wait();
  const std::string& el_text = el.text();
  EXPECT_EQ(el_code, 0) << el_text;
  EXPECT_EQ(rl.exit_code, 0) << rl.text;
  EXPECT_TRUE(absl::StrContains(el_text, "agent agent-1 \"first\"")) << el_text;
  EXPECT_TRUE(absl::StrContains(el_text, "waiting for the session's other"))
      << el_text;
  EXPECT_TRUE(absl::StrContains(rl.text, "agent agent-2 \"second\""))
      << rl.text;
  EXPECT_TRUE(absl::StrContains(rl.text, "2 agents to start")) << rl.text;
  EXPECT_TRUE(absl::StrContains(el_text, "played 300 ticks (0-299)"))
      << el_text;
  EXPECT_TRUE(absl::StrContains(rl.text, "played 300 ticks (0-299)"))
      << rl.text;
  std::vector<std::string> lines =
      absl::StrSplit(ReadWhole(csv), '\n', absl::SkipEmpty());
  EXPECT_EQ(lines.size(), 302u);
  std::remove(csv.c_str());
}

// Interrupted while its session waits for another agent, an agent leaves
// the session and exits with 1.
TEST(CliTest, InterruptedAgentLeavesItsSession) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  Child el({kEl, "--server", server->address(), "--create", "--agents", "2"});
  const std::string session_id = ReadSessionId(el);
  ASSERT_FALSE(session_id.empty()) << el.text();
  std::string line;
  ASSERT_TRUE(el.ReadLine(&line));  // the agent line: it has joined
  el.Signal(SIGTERM);
  EXPECT_EQ(el.Wait(), 1) << el.text();
  EXPECT_TRUE(absl::StrContains(el.text(), "interrupted")) << el.text();
  auto session = server->registry().Get(session_id);
  ASSERT_TRUE(session.ok());
  const v1::SessionInfo info = (*session)->Info();
  ASSERT_EQ(info.agents_size(), 1);
  EXPECT_FALSE(info.agents(0).active()) << "it left the session";
}

// Told to stop while it waits to reconnect to a server that has gone, an
// agent stops within a second, with exit code 1.
TEST(CliTest, StopsAtOnceWhileReconnecting) {
  for (const std::string& program : {kEl, kRl}) {
    auto server = StartServer();
    ASSERT_NE(server, nullptr);
    Child agent({program, "--server", server->address(), "--create", "--ticks",
                 "1000000", "--max-retries", "8"});
    ASSERT_FALSE(ReadSessionId(agent).empty()) << agent.text();
    std::string line;
    while (agent.ReadLine(&line) && !absl::StrContains(line, "0-99")) {
    }
    ASSERT_TRUE(absl::StrContains(line, "0-99")) << agent.text();
    server->Shutdown();  // the agent is told UNAVAILABLE, and reconnects
    // Attempt 5 waits 1.6 s, well past any answer from the server.
    while (agent.ReadLine(&line) &&
           !absl::StrContains(line, "(attempt 5 of 8)")) {
    }
    ASSERT_TRUE(absl::StrContains(line, "(attempt 5 of 8)")) << agent.text();
    absl::SleepFor(absl::Milliseconds(300));
    const absl::Time signalled = absl::Now();
    agent.Signal(SIGTERM);
    EXPECT_EQ(agent.Wait(), 1) << agent.text();
    EXPECT_LT(absl::Now() - signalled, absl::Seconds(1)) << agent.text();
    EXPECT_TRUE(absl::StrContains(agent.text(), "interrupted")) << agent.text();
  }
}

TEST(CliTest, ExitCodes) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  const std::string bad_config = TempPath("bad.txtpb");
  std::ofstream(bad_config) << "tick_limt: 5\n";
  const std::string refused_config = TempPath("refused.txtpb");
  std::ofstream(refused_config) << "food { period: 0 }\n";
  const std::string bad_valences = TempPath("bad.val");
  std::ofstream(bad_valences) << "step_ok 10\n";
  const std::string at = " --server " + server->address();
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  for (const Case& c : std::vector<Case>{
           {"--help", 0, "Exit codes"},
           {"", 2, "give exactly one of --session ID"},
           {"--create --embedded", 2, "give exactly one of"},
           {"--embedded --no-such-flag", 2, "no-such-flag"},
           {"--session s-1 --ticks 5", 2, "--ticks describes a new session"},
           {"--embedded --alpha 2", 2, "--alpha"},
           {"--embedded --depth 0", 2, "depth must be at least 1"},
           {"--embedded --depth 1 --depth-counts learned-steps", 2,
            "depth must be at least 2 when it counts learned steps"},
           {"--embedded --proclivity best", 2, "--proclivity"},
           {"--embedded --config " + bad_config, 2, "tick_limt"},
           {"--embedded --valences " + bad_valences, 2, "step_fail is missing"},
           {"--embedded --metrics-out /nonexistent-dir/x.csv", 2,
            "/nonexistent-dir/x.csv"},
           {"--create --config " + refused_config + at, 2, "period"},
           {"--session s-0000-nothere" + at, 2, "s-0000-nothere"},
           {"--create --server 127.0.0.1:1 --rpc-timeout 2", 1,
            "cannot reach the umwelt server at 127.0.0.1:1"},
       }) {
    Output out = RunCommand(kEl + " " + c.args);
    EXPECT_EQ(out.exit_code, c.code) << c.args << "\n" << out.text;
    EXPECT_TRUE(absl::StrContains(out.text, c.message))
        << c.args << ": expected '" << c.message << "' in\n"
        << out.text;
  }
  for (const Case& c : std::vector<Case>{
           {"--embedded --algo sarsa", 2, "--algo"},
           {"--embedded --gamma 1", 2, "gamma must be in [0, 1)"},
           {"--embedded --scope 0", 2, "scope must be in (0, 1e6]"},
           {"--embedded --ties none", 2, "--ties"},
           {"--embedded --scope-mode fixed", 2, "--scope-mode"},
           {"--embedded --frontier-value x", 2,
            "--frontier-value: 'x' is not a number"},
           {"--embedded --frontier-value inf", 2, "frontier"},
       }) {
    Output out = RunCommand(kRl + " " + c.args);
    EXPECT_EQ(out.exit_code, c.code) << c.args << "\n" << out.text;
    EXPECT_TRUE(absl::StrContains(out.text, c.message))
        << c.args << ": expected '" << c.message << "' in\n"
        << out.text;
  }
  std::remove(bad_config.c_str());
  std::remove(refused_config.c_str());
  std::remove(bad_valences.c_str());
}

}  // namespace
}  // namespace umwelt::harness::testing
