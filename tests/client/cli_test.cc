// End to end: the `umwelt` binary, run as a subprocess, against a real
// server started in this process on 127.0.0.1:0.
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "client/render.h"
#include "client/world_view.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"
#include "umwelt/version.h"

namespace umwelt::client {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::Lines;
using testing::RunCli;
using testing::RunResult;
using ::testing::StartsWith;
using testing::TestServer;

constexpr uint32_t kNoDeadline = 3600000;  // lockstep ticks wait for agents

template <typename Message>
Message FromJson(const std::string& json) {
  Message m;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &m);
  EXPECT_TRUE(status.ok()) << status.ToString() << "\n" << json;
  return m;
}

class CliTest : public ::testing::Test {
 protected:
  CliTest() : server_(Config()) {}

  static service::ServerConfig Config() {
    service::ServerConfig config;
    config.registry.limits.max_sessions = 7;
    return config;
  }

  // `umwelt --server ADDRESS args…`
  RunResult Cli(std::vector<std::string> args) {
    args.insert(args.begin(), {"--server", server_.address()});
    return RunCli(args);
  }

  v1::SessionConfig Quiet(uint64_t tick_limit) {
    v1::SessionConfig c;
    c.set_tick_limit(tick_limit);
    c.set_seed(5);
    c.mutable_clock()->set_deadline_ms(kNoDeadline);
    return c;
  }

  TestServer server_;
};

TEST_F(CliTest, ServerInfo) {
  RunResult r = Cli({"server-info"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr(absl::StrCat("umwelt-server 0.1.0 at ",
                                            server_.address())));
  EXPECT_THAT(
      r.out, HasSubstr(absl::StrCat("umwelt.v1 revision ", kProtocolRevision)));
  EXPECT_THAT(r.out, HasSubstr("lockstep, realtime"));
  EXPECT_THAT(r.out, HasSubstr("paper-8x10, open-8x10"));
  EXPECT_THAT(r.out, HasSubstr("7 sessions, 16 agents and 32 watchers"));
}

TEST_F(CliTest, ServerInfoJson) {
  RunResult r = Cli({"server-info", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto info = FromJson<v1::GetServerInfoResponse>(r.out);
  EXPECT_EQ(info.protocol(), "umwelt.v1");
  EXPECT_EQ(info.protocol_revision(), kProtocolRevision);
  EXPECT_EQ(info.limits().max_sessions(), 7u);
  ASSERT_GE(info.builtin_mazes_size(), 1);
  EXPECT_EQ(info.builtin_mazes(0), "paper-8x10");
}

TEST_F(CliTest, CreateWithFlagsPrintsTheIdFirst) {
  RunResult r = Cli({"session", "create", "--ticks", "5", "--seed", "7",
                     "--name", "cli test", "--agents", "2", "--clock",
                     "realtime", "--period-ms", "40", "--maze", "open-8x10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_GE(lines.size(), 2u);
  const std::string id = lines[0];
  const v1::SessionInfo info = server_.Get(id);
  EXPECT_EQ(info.session_id(), id);
  EXPECT_EQ(info.config().tick_limit(), 5u);
  EXPECT_EQ(info.config().seed(), 7u);
  EXPECT_EQ(info.config().name(), "cli test");
  EXPECT_EQ(info.config().agents(), 2u);
  EXPECT_EQ(info.config().clock().mode(), v1::CLOCK_MODE_REALTIME);
  EXPECT_EQ(info.config().clock().period_ms(), 40u);
  EXPECT_EQ(info.config().maze().builtin(), "open-8x10");
  EXPECT_THAT(r.out, HasSubstr(absl::StrCat(id, " \"cli test\"")));
  EXPECT_THAT(r.out, HasSubstr("WAITING at tick 0/5"));
  EXPECT_THAT(r.out, HasSubstr("builtin open-8x10 (10x8), seed 7"));
  EXPECT_THAT(r.out, HasSubstr("realtime, a tick every 40 ms"));
}

TEST_F(CliTest, FlagsOverrideTheConfigFile) {
  const std::string text = testing::WriteTempFile(
      ".txtpb",
      "name: \"from file\"\ntick_limit: 9\nseed: 1\n"
      "clock { mode: CLOCK_MODE_LOCKSTEP deadline_ms: 1234 }\n"
      "food { initial: 4 }\n");
  RunResult r = Cli({"session", "create", "--config", text, "--seed", "5",
                     "--deadline-ms", "777"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  v1::SessionInfo info = server_.Get(Lines(r.out)[0]);
  EXPECT_EQ(info.config().name(), "from file");
  EXPECT_EQ(info.config().tick_limit(), 9u);
  EXPECT_EQ(info.config().seed(), 5u);
  EXPECT_EQ(info.config().clock().deadline_ms(), 777u);
  EXPECT_EQ(info.config().food().initial(), 4u);

  const std::string json = testing::WriteTempFile(
      ".json", "{\"tickLimit\": 11, \"maze\": {\"builtin\": \"open-8x10\"}}");
  r = Cli({"session", "create", "--config", json, "--maze", "paper-8x10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  info = server_.Get(Lines(r.out)[0]);
  EXPECT_EQ(info.config().tick_limit(), 11u);
  EXPECT_EQ(info.config().maze().builtin(), "paper-8x10");
}

TEST_F(CliTest, CreateJsonIsTheWholeSessionInfo) {
  RunResult r = Cli({"session", "create", "--json", "--ticks", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto info = FromJson<v1::SessionInfo>(r.out);
  ASSERT_FALSE(info.session_id().empty());
  EXPECT_EQ(info.config().tick_limit(), 3u);
  EXPECT_EQ(info.width(), 10u);
  EXPECT_EQ(server_.Get(info.session_id()).session_id(), info.session_id());
}

TEST_F(CliTest, CreateWithAMazeFile) {
  const std::string maze = testing::WriteTempFile(
      ".maze", "S....\n.#.f.\n.....\n..#..\n.....\n.....\n");
  RunResult r = Cli({"session", "create", "--maze-file", maze});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const v1::SessionInfo info = server_.Get(Lines(r.out)[0]);
  EXPECT_EQ(info.width(), 5u);
  EXPECT_EQ(info.height(), 6u);
  EXPECT_THAT(r.out, HasSubstr("from text (5x6)"));

  const std::string bad = testing::WriteTempFile(".maze", "S..\n.x.\n");
  r = Cli({"session", "create", "--maze-file", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(absl::StrCat("umwelt: ", bad,
                                            ": maze line 2, column 2")));
  EXPECT_EQ(r.out, "");
}

TEST_F(CliTest, BadConfigFilesAreUsageErrorsNamingTheSpot) {
  const std::string unknown =
      testing::WriteTempFile(".txtpb", "seed: 1\n  tick_limt: 5\n");
  RunResult r = Cli({"session", "create", "--config", unknown});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, absl::StrCat("umwelt: ", unknown,
                                ":2:3: Message type \"umwelt.v1.SessionConfig\""
                                " has no field named \"tick_limt\".\n"));
  EXPECT_EQ(r.out, "");

  const std::string json =
      testing::WriteTempFile(".json", "{\n  \"seed\": 1\n  \"agents\": 2\n}\n");
  r = Cli({"session", "create", "--config", json});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(absl::StrCat(json, ":3:3: Expected , or }")));

  r = Cli({"session", "create", "--config", "/nonexistent/s.txtpb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent/s.txtpb"));

  // Nothing was created.
  r = Cli({"session", "list"});
  EXPECT_EQ(r.out, "no sessions\n");
}

TEST_F(CliTest, ConfigTheServerRefusesIsAnRpcError) {
  RunResult r = Cli({"session", "create", "--agents", "99"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, StartsWith("umwelt: RESOURCE_EXHAUSTED: config.agents"));
}

TEST_F(CliTest, ListSessions) {
  RunResult r = Cli({"session", "list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "no sessions\n");

  v1::SessionConfig named = Quiet(20);
  named.set_name("first");
  const std::string a = server_.Create(named).session_id();
  const std::string b = server_.Create(Quiet(30)).session_id();
  server_.Join(b);
  r = Cli({"session", "list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_THAT(lines[0], StartsWith("ID "));
  EXPECT_THAT(std::vector<std::string>(
                  absl::StrSplit(lines[1], ' ', absl::SkipEmpty())),
              ElementsAre(a, "WAITING", "0/20", "0/1", "0", "10x8", "first"));
  EXPECT_THAT(std::vector<std::string>(
                  absl::StrSplit(lines[2], ' ', absl::SkipEmpty())),
              ElementsAre(b, "RUNNING", "0/30", "1/1", "0", "10x8"));

  r = Cli({"session", "list", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto list = FromJson<v1::ListSessionsResponse>(r.out);
  ASSERT_EQ(list.sessions_size(), 2);
  EXPECT_EQ(list.sessions(0).session_id(), a);
  EXPECT_EQ(list.sessions(1).agents_size(), 1);
}

TEST_F(CliTest, ShowSessionWithScoresAndLagging) {
  // Two agents, one tick: agent-1 steps, agent-2 sends nothing and idles
  // when the deadline passes, and the session ends there.
  v1::SessionConfig config;
  config.set_tick_limit(1);
  config.set_agents(2);
  config.set_name("lag");
  config.mutable_clock()->set_deadline_ms(50);
  const std::string id = server_.Create(config).session_id();
  const v1::JoinResponse a = server_.Join(id, "stepper");
  server_.Join(id, "sleeper");
  uint64_t tick = a.next_tick(), seq = 0;
  auto result = server_.Experiment(a, &tick, &seq, v1::EXPERIMENT_TYPE_STEP);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->status(), v1::EPISODE_STATUS_TRUNCATED);

  RunResult r = Cli({"session", "show", id});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("TRUNCATED at tick 1/1"));
  EXPECT_THAT(r.out, HasSubstr("lockstep, deadline 50 ms per tick"));
  EXPECT_THAT(r.out, HasSubstr("builtin paper-8x10 (10x8)"));
  EXPECT_THAT(r.out, HasSubstr("2 active, 2 joined, 2 needed to start"));
  EXPECT_THAT(r.out, HasSubstr("watchers   0"));
  std::vector<std::string> agent1, agent2;
  for (const auto& line : Lines(r.out)) {
    std::vector<std::string> cells =
        absl::StrSplit(line, ' ', absl::SkipEmpty());
    if (!cells.empty() && cells[0] == "agent-1") agent1 = cells;
    if (!cells.empty() && cells[0] == "agent-2") agent2 = cells;
  }
  // The server's scores; enactive bodies receive no reward: "-".
  const v1::AgentScore s1 = server_.Get(id).agents(0).score();
  EXPECT_EQ(s1.steps() + s1.bumps(), 1u);
  EXPECT_EQ(s1.steps(), result->success() ? 1u : 0u);
  EXPECT_THAT(agent1,
              ElementsAre("agent-1", "stepper", "enactive", "active",
                          absl::StrCat(s1.food()), absl::StrCat(s1.bumps()),
                          absl::StrCat(s1.steps()), "0", "-"));
  EXPECT_THAT(agent2, ElementsAre("agent-2", "sleeper", "enactive", "lagging",
                                  "0", "0", "0", "1", "-"));

  r = Cli({"session", "show", id, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto info = FromJson<v1::SessionInfo>(r.out);
  ASSERT_EQ(info.agents_size(), 2);
  EXPECT_FALSE(info.agents(0).lagging());
  EXPECT_TRUE(info.agents(1).lagging());
  EXPECT_EQ(info.agents(1).score().idles(), 1u);
}

TEST_F(CliTest, CloseSession) {
  const std::string id = server_.Create(Quiet(10)).session_id();
  RunResult r = Cli({"session", "close", id});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, absl::StrCat("session ", id, " closed at tick 0\n"));
  EXPECT_EQ(server_.Get(id).status(), v1::EPISODE_STATUS_CLOSED);
  r = Cli({"session", "close", id});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, absl::StrCat("session ", id,
                                " had already ended (CLOSED at tick 0)\n"));
}

TEST_F(CliTest, UnknownSessionIsNotFound) {
  for (const char* command : {"show", "close"}) {
    RunResult r = Cli({"session", command, "s-nope"});
    EXPECT_EQ(r.exit_code, 1) << command;
    EXPECT_THAT(r.err, StartsWith("umwelt: NOT_FOUND: no session 's-nope'"))
        << command;
    EXPECT_EQ(r.out, "") << command;
  }
  RunResult r = Cli({"watch", "s-nope"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, StartsWith("umwelt: NOT_FOUND: no session 's-nope'"));
  r = Cli({"watch", "s-nope", "--once"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, StartsWith("umwelt: NOT_FOUND: no session 's-nope'"));
}

TEST(Cli, UnreachableServerFailsClearlyAndQuickly) {
  const std::string address = absl::StrCat("127.0.0.1:", testing::UnusedPort());
  for (const std::vector<std::string>& command :
       {std::vector<std::string>{"server-info"},
        std::vector<std::string>{"session", "list"},
        std::vector<std::string>{"watch", "s-1"}}) {
    std::vector<std::string> args = {"--server", address, "--timeout", "3"};
    args.insert(args.end(), command.begin(), command.end());
    RunResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 1) << command[0];
    EXPECT_THAT(r.err, StartsWith(absl::StrCat(
                           "umwelt: UNAVAILABLE: cannot reach the umwelt "
                           "server at ",
                           address, ": ")))
        << command[0];
    EXPECT_LT(r.elapsed, absl::Seconds(3)) << command[0];
  }
}

TEST(Cli, UsageErrorsExit2) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{}, std::vector<std::string>{"session"},
        std::vector<std::string>{"session", "show"},
        std::vector<std::string>{"watch"},
        std::vector<std::string>{"frobnicate"},
        std::vector<std::string>{"session", "create", "--maze", "a",
                                 "--maze-file", "/etc/hostname"},
        std::vector<std::string>{"session", "create", "--clock", "sometimes"},
        std::vector<std::string>{"session", "create", "--ticks", "0"},
        std::vector<std::string>{"session", "create", "--seed", "-1"},
        std::vector<std::string>{"--timeout", "0", "server-info"}}) {
    RunResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << absl::StrJoin(args, " ") << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << absl::StrJoin(args, " ");
  }
  RunResult help = RunCli({"--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr("watch"));
  RunResult version = RunCli({"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.out, HasSubstr("umwelt 0.1.0 (protocol umwelt.v1"));
}

// Drives agent `a` through `experiments`, one tick each.
std::vector<v1::Result> Drive(
    TestServer& server, const v1::JoinResponse& a,
    const std::vector<v1::ExperimentType>& experiments) {
  std::vector<v1::Result> results;
  uint64_t tick = a.next_tick(), seq = 0;
  for (v1::ExperimentType e : experiments) {
    auto r = server.Experiment(a, &tick, &seq, e);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) break;
    results.push_back(*r);
  }
  return results;
}

TEST_F(CliTest, WatchOncePrintsTheCurrentFrame) {
  const std::string id = server_.Create(Quiet(100)).session_id();
  const v1::JoinResponse a = server_.Join(id);
  // paper-8x10 starts at (0,0) facing east: step to (1,0), turn right to
  // face south, bump into the wall at (1,1), turn left: east again.
  const auto results =
      Drive(server_, a,
            {v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_TURN_RIGHT,
             v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_TURN_LEFT});
  ASSERT_EQ(results.size(), 4u);
  EXPECT_TRUE(results[0].success());
  EXPECT_FALSE(results[2].success());

  RunResult r = Cli({"watch", id, "--once"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  // The frame of the state the server streams now.
  WorldView view;
  ASSERT_TRUE(view.Reset(server_.CurrentKeyframe(id)).ok());
  RenderOptions options;
  options.tick_limit = 100;
  EXPECT_EQ(r.out, RenderFrame(view, options));
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 13u);  // status, 10 maze rows, agent, legend
  EXPECT_EQ(lines[0].substr(0, lines[0].find("  food")),
            absl::StrCat("session ", id, "  tick 4/100  RUNNING"));
  EXPECT_EQ(lines[2][2], '>');  // row 0, column 1
  EXPECT_THAT(lines[11], StartsWith("> agent-1  (1,0) E  food 0  bumps 1  "
                                    "steps 1  idles 0"));

  // The state at an earlier tick: after the turn to the south.
  r = Cli({"watch", id, "--once", "--from-tick", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto earlier = Lines(r.out);
  ASSERT_EQ(earlier.size(), 13u);
  EXPECT_THAT(earlier[0], HasSubstr("tick 2/100  RUNNING"));
  EXPECT_EQ(earlier[2][2], 'v');
  EXPECT_THAT(earlier[11], HasSubstr("turn_right ok"));

  // A tick that has not happened yet.
  r = Cli({"watch", id, "--once", "--from-tick", "50"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("FAILED_PRECONDITION: from_tick 50 lies in the "
                               "future"));
}

// Waits until the session has `n` watchers.
void AwaitWatchers(TestServer& server, const std::string& id, uint32_t n) {
  const absl::Time deadline = absl::Now() + absl::Seconds(15);
  while (server.Get(id).watchers() < n && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  ASSERT_GE(server.Get(id).watchers(), n) << "the watcher did not connect";
}

TEST_F(CliTest, WatchFollowsASessionToItsEnd) {
  const std::string id = server_.Create(Quiet(6)).session_id();
  const v1::JoinResponse a = server_.Join(id);
  auto watcher =
      testing::StartCli({"--server", server_.address(), "watch", id});
  AwaitWatchers(server_, id, 1);
  const std::vector<v1::ExperimentType> plan = {
      v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_TURN_RIGHT,
      v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_TURN_LEFT,
      v1::EXPERIMENT_TYPE_STEP, v1::EXPERIMENT_TYPE_STEP};
  const auto results = Drive(server_, a, plan);
  ASSERT_EQ(results.size(), plan.size());
  RunResult r = watcher->Wait(absl::Seconds(20));
  ASSERT_FALSE(r.timed_out) << r.out;
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");

  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), plan.size() + 2) << r.out;
  EXPECT_EQ(lines.front(), "keyframe 0 RUNNING 10x8 food=18 agents=1");
  for (size_t t = 0; t < plan.size(); ++t) {
    EXPECT_THAT(lines[t + 1],
                StartsWith(absl::StrCat(
                    "tick ", t, " agent-1 ", ExperimentName(plan[t]),
                    results[t].success() ? " ok " : " fail ")))
        << lines[t + 1];
  }
  EXPECT_THAT(lines[1], HasSubstr(" (1,0) E "));
  EXPECT_THAT(lines[3], HasSubstr("step fail (1,0) S "));
  EXPECT_THAT(lines[plan.size()], HasSubstr(" TRUNCATED"));
  EXPECT_EQ(lines.back(),
            absl::StrCat("session ", id,
                         " ended (TRUNCATED at tick 6): tick limit 6 reached"));
  // The last tick's totals are the session's.
  const v1::AgentScore score = server_.Get(id).agents(0).score();
  EXPECT_THAT(
      lines[plan.size()],
      HasSubstr(absl::StrCat("food=", score.food(), " bumps=", score.bumps(),
                             " steps=", score.steps(), " idles=0")));

  // Watching the ended session from tick 0 replays the very same lines.
  RunResult replay = Cli({"watch", id, "--from-tick", "0"});
  EXPECT_EQ(replay.exit_code, 0) << replay.err;
  EXPECT_EQ(replay.out, r.out);
}

TEST_F(CliTest, WatchEndsWhenTheSessionIsClosed) {
  const std::string id = server_.Create(Quiet(50)).session_id();
  auto watcher =
      testing::StartCli({"--server", server_.address(), "watch", id});
  AwaitWatchers(server_, id, 1);
  RunResult close = Cli({"session", "close", id});
  ASSERT_EQ(close.exit_code, 0) << close.err;
  RunResult r = watcher->Wait(absl::Seconds(20));
  ASSERT_FALSE(r.timed_out);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(Lines(r.out),
              ElementsAre("keyframe 0 WAITING 10x8 food=18 agents=0",
                          absl::StrCat("session ", id,
                                       " ended (CLOSED at tick 0): closed by "
                                       "CloseSession")));
}

// An umwelt server whose tick stream is a script, for what a real session
// does not do on demand: drop a slow watcher, skip ticks.
class ScriptedServer final : public v1::ServerService::Service,
                             public v1::SessionService::Service {
 public:
  ScriptedServer(std::vector<v1::StreamTicksResponse> script,
                 grpc::Status finish)
      : script_(std::move(script)), finish_(std::move(finish)) {}

  grpc::Status GetServerInfo(grpc::ServerContext*,
                             const v1::GetServerInfoRequest*,
                             v1::GetServerInfoResponse* resp) override {
    resp->set_protocol("umwelt.v1");
    resp->set_protocol_revision(kProtocolRevision);
    return grpc::Status::OK;
  }
  grpc::Status GetSession(grpc::ServerContext*, const v1::GetSessionRequest*,
                          v1::GetSessionResponse* resp) override {
    resp->mutable_session()->set_session_id("s-test");
    resp->mutable_session()->mutable_config()->set_tick_limit(10);
    return grpc::Status::OK;
  }
  grpc::Status StreamTicks(
      grpc::ServerContext*, const v1::StreamTicksRequest*,
      grpc::ServerWriter<v1::StreamTicksResponse>* writer) override {
    for (const auto& m : script_) writer->Write(m);
    return finish_;
  }

 private:
  const std::vector<v1::StreamTicksResponse> script_;
  const grpc::Status finish_;
};

std::vector<v1::StreamTicksResponse> Script(const std::vector<int>& ticks,
                                            v1::StreamEnd::Reason reason,
                                            const std::string& message) {
  std::vector<v1::StreamTicksResponse> script(1);
  *script[0].mutable_keyframe() = testing::MakeKeyframe("S....\n", 0, {});
  testing::AddBody(script[0].mutable_keyframe(), "agent-1", 0, 0,
                   v1::HEADING_EAST);
  for (int t : ticks) {
    testing::AddEvent(script.emplace_back().mutable_tick(), "agent-1",
                      v1::EXPERIMENT_TYPE_TURN_LEFT, true, 0, 0,
                      v1::HEADING_NORTH);
    script.back().mutable_tick()->set_tick(static_cast<uint64_t>(t));
    script.back().mutable_tick()->set_session_id("s-test");
    script.back().mutable_tick()->set_status(v1::EPISODE_STATUS_RUNNING);
  }
  v1::StreamEnd* end = script.emplace_back().mutable_end();
  end->set_reason(reason);
  end->set_message(message);
  return script;
}

TEST(Cli, WatchSaysWhenTicksAreMissing) {
  ScriptedServer scripted(
      Script({0, 1, 3}, v1::StreamEnd::REASON_SESSION_ENDED,
             "session s-test ended (CLOSED at tick 4): closed"),
      grpc::Status::OK);
  testing::GrpcServer server(
      {static_cast<v1::ServerService::Service*>(&scripted),
       static_cast<v1::SessionService::Service*>(&scripted)});
  RunResult r = RunCli({"--server", server.address(), "watch", "s-test"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err,
            "umwelt: warning: tick 3 arrived when tick 2 was expected: 1 "
            "tick(s) missing; food may be wrong until the next keyframe\n");
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 5u) << r.out;
  EXPECT_THAT(lines[3], StartsWith("tick 3 agent-1 turn_left ok (0,0) N"));
  EXPECT_EQ(lines[4], "session s-test ended (CLOSED at tick 4): closed");
}

TEST(Cli, WatchDroppedAsTooSlowExits1) {
  const std::string why =
      "this watcher fell 4 messages behind and was dropped; reconnect with "
      "from_tick to catch up";
  ScriptedServer scripted(
      Script({0, 1}, v1::StreamEnd::REASON_TOO_SLOW, why),
      grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, why));
  testing::GrpcServer server(
      {static_cast<v1::ServerService::Service*>(&scripted),
       static_cast<v1::SessionService::Service*>(&scripted)});
  RunResult r = RunCli({"--server", server.address(), "watch", "s-test"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, absl::StrCat("umwelt: RESOURCE_EXHAUSTED: dropped by the "
                                "server: ",
                                why, " (e.g. --from-tick 2)\n"));
  EXPECT_EQ(Lines(r.out).size(), 3u);  // the keyframe and two ticks
}

TEST(Cli, WatchOfAStoppingServerExits1) {
  ScriptedServer scripted(Script({0}, v1::StreamEnd::REASON_SERVER_STOPPING,
                                 "the server is shutting down"),
                          grpc::Status::OK);
  testing::GrpcServer server(
      {static_cast<v1::ServerService::Service*>(&scripted),
       static_cast<v1::SessionService::Service*>(&scripted)});
  RunResult r = RunCli({"--server", server.address(), "watch", "s-test"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err,
            "umwelt: UNAVAILABLE: the server is stopping: the server is "
            "shutting down\n");
}

}  // namespace
}  // namespace umwelt::client
