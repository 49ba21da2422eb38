// Fault injection, each fault bounded in time and stopping by itself:
//   - an agent process killed with SIGKILL mid-session and started again
//     with its token resumes, and the recording shows every tick applied
//     exactly once;
//   - a server killed with SIGKILL leaves recordings that verify up to
//     their last whole record, and a session is continued from one with
//     `umwelt fork` at its last tick by the same agent programs;
//   - a watcher that stops reading (a slow consumer) is dropped once it is
//     --watcher-buffer messages behind, and one that stops answering
//     keepalive pings (a stopped process) once the keepalive timeout
//     passes; the other watchers and the session go on.
// (A disk that fills up while recording: tests/record/reliability_test.cc.)
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "client/connection.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/record/recording.h"
#include "server/record/resimulator.h"
#include "tests/client/test_support.h"
#include "tests/paths.h"
#include "tests/server/test_support.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt {
namespace {

using client::testing::RunCli;
using client::testing::RunResult;
using client::testing::Subprocess;
using client::testing::TestServer;

std::string MakeTempDir() {
  std::string tmpl = absl::StrCat(::testing::TempDir(), "/fault_test_XXXXXX");
  char* dir = mkdtemp(tmpl.data());
  EXPECT_NE(dir, nullptr);
  return tmpl;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Waits until `done()` holds, at most `limit`; whether it did.
template <typename F>
bool WaitFor(F done, absl::Duration limit) {
  const absl::Time deadline = absl::Now() + limit;
  while (!done()) {
    if (absl::Now() > deadline) return false;
    absl::SleepFor(absl::Milliseconds(10));
  }
  return true;
}

// A recording re-simulated: the ticks checked, the events of each tick by
// agent, and why it failed ("" when every state hash matched).
struct Verified {
  std::string error;
  uint64_t start_tick = 0;
  uint64_t ticks = 0;
  bool torn = false;
  std::map<uint64_t, std::map<std::string, int>> events;  // tick → agent → n
};
Verified Verify(const std::string& path) {
  Verified v;
  auto reader = record::RecordingReader::OpenFile(path);
  if (!reader.ok()) {
    v.error = reader.status().ToString();
    return v;
  }
  v.start_tick = (*reader)->header().start_tick();
  auto sim = record::Resimulator::Create((*reader)->header());
  if (!sim.ok()) {
    v.error = sim.status().ToString();
    return v;
  }
  v1::RecordingEntry entry;
  while ((*reader)->Next(&entry)) {
    if (entry.has_tick()) {
      for (const auto& e : entry.tick().events()) {
        if (e.experiment() != v1::EXPERIMENT_TYPE_UNSPECIFIED) {
          ++v.events[entry.tick().tick()][e.agent_id()];
        }
      }
    }
    if (auto s = (*sim)->Apply(entry); !s.ok()) {
      v.error = s.ToString();
      return v;
    }
    if (const auto& d = (*sim)->divergence()) {
      v.error = absl::StrCat("diverges at tick ", d->tick, ": ", d->what);
      return v;
    }
  }
  if (!(*reader)->status().ok()) v.error = (*reader)->status().ToString();
  v.torn = (*reader)->warning().has_value();
  v.ticks = (*sim)->ticks_checked();
  return v;
}

// An umwelt-server subprocess on 127.0.0.1:0.
struct ServerProcess {
  std::unique_ptr<Subprocess> process;
  std::string address;
};
ServerProcess StartServer(std::vector<std::string> flags) {
  std::vector<std::string> args = {UMWELT_SERVER_PATH, "--listen",
                                   "127.0.0.1:0"};
  args.insert(args.end(), flags.begin(), flags.end());
  ServerProcess s;
  s.process = Subprocess::Start(args);
  WaitFor(
      [&] {
        const std::string out = s.process->OutputSoFar();
        const auto nl = out.find('\n');
        if (nl == std::string::npos) return false;
        s.address = out.substr(13, nl - 13);  // "listening on ADDRESS"
        return true;
      },
      absl::Seconds(20));
  return s;
}

v1::SessionInfo GetSession(const std::string& address, const std::string& id) {
  auto stub = v1::SessionService::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(10));
  v1::GetSessionRequest req;
  req.set_session_id(id);
  v1::GetSessionResponse resp;
  const grpc::Status s = stub->GetSession(&ctx, req, &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return resp.session();
}

std::pair<std::string, std::string> ReadIds(const std::string& id_file) {
  std::vector<std::string> parts = absl::StrSplit(
      ReadFile(id_file), absl::ByAnyChar(" \n"), absl::SkipEmpty());
  if (parts.size() != 2) return {};
  return {parts[0], parts[1]};
}

// ---------------------------------------------------------------------------

TEST(AgentKilled, ItsRestartWithTheTokenResumesAndEveryTickIsAppliedOnce) {
  const std::string dir = MakeTempDir();
  service::ServerConfig config;
  config.record.dir = dir + "/recordings";
  TestServer server(std::move(config));
  v1::SessionConfig c;
  c.set_seed(5);
  c.set_agents(2);
  constexpr uint64_t kTicks = 3000;
  c.set_tick_limit(kTicks);
  c.set_keyframe_interval(200);
  // A long deadline: no tick resolves without the dead agent.
  c.mutable_clock()->set_mode(v1::CLOCK_MODE_LOCKSTEP);
  c.mutable_clock()->set_deadline_ms(60000);
  const std::string id = server.Create(c).session_id();
  const std::string a_ids = dir + "/a.ids", b_ids = dir + "/b.ids";
  auto a =
      Subprocess::Start({UMWELT_FAULT_AGENT_PATH, "--server", server.address(),
                         "--session", id, "--id-file", a_ids});
  auto b =
      Subprocess::Start({UMWELT_FAULT_AGENT_PATH, "--server", server.address(),
                         "--session", id, "--id-file", b_ids, "--scope", "3"});
  auto session = *server.server().registry().Get(id);
  ASSERT_TRUE(WaitFor([&] { return session->Info().tick() >= 500; },
                      absl::Seconds(60)));
  auto [a_id, a_token] = ReadIds(a_ids);
  ASSERT_FALSE(a_token.empty());
  ASSERT_EQ(kill(a->pid(), SIGKILL), 0);
  a->Wait(absl::Seconds(10));
  // An experiment the agent sent just before it died may still reach the
  // server and resolve one more tick; after that the session waits for the
  // dead agent.
  const uint64_t at_kill = session->Info().tick();
  uint64_t killed_at = at_kill;
  for (absl::Time stable_since = absl::Now();
       absl::Now() - stable_since < absl::Milliseconds(500);) {
    absl::SleepFor(absl::Milliseconds(50));
    const uint64_t t = session->Info().tick();
    if (t != killed_at) {
      killed_at = t;
      stable_since = absl::Now();
    }
  }
  EXPECT_LE(killed_at, at_kill + 1);
  absl::SleepFor(absl::Milliseconds(300));
  EXPECT_EQ(session->Info().tick(), killed_at);
  EXPECT_LT(killed_at, kTicks);
  auto again = Subprocess::Start(
      {UMWELT_FAULT_AGENT_PATH, "--server", server.address(), "--session", id,
       "--id-file", a_ids, "--agent-id", a_id, "--agent-token", a_token});
  const RunResult ra = again->Wait(absl::Seconds(120));
  const RunResult rb = b->Wait(absl::Seconds(30));
  EXPECT_EQ(ra.exit_code, 0) << ra.err;
  EXPECT_EQ(rb.exit_code, 0) << rb.err;
  EXPECT_EQ(session->Info().tick(), kTicks);
  std::cout << "agent " << a_id << " killed at tick " << killed_at
            << ", resumed, the session ended at tick " << kTicks << "\n";
  ASSERT_TRUE(WaitFor(
      [&] {
        return session->Info().recording().state() ==
               v1::RecordingStatus::STATE_COMPLETE;
      },
      absl::Seconds(30)));
  const Verified v =
      Verify(dir + "/recordings/" + session->Info().recording().name());
  ASSERT_EQ(v.error, "");
  EXPECT_EQ(v.ticks, kTicks);
  // Every tick holds one experiment of each agent: none lost while the
  // agent was dead, none applied twice when it came back.
  ASSERT_EQ(v.events.size(), kTicks);
  for (const auto& [tick, agents] : v.events) {
    ASSERT_EQ(agents.size(), 2u) << "tick " << tick;
    for (const auto& [agent, n] : agents) {
      ASSERT_EQ(n, 1) << agent << " at tick " << tick;
    }
  }
}

TEST(ServerKilled,
     RecordingsVerifyAndAForkAtTheLastTickGoesOnWithTheSameAgents) {
  const std::string dir = MakeTempDir();
  ServerProcess server = StartServer({"--record-dir", dir + "/first"});
  ASSERT_FALSE(server.address.empty());
  // Two sessions at once: lockstep with the EL and RL agents, and
  // realtime with a fault agent.
  RunResult created =
      RunCli({"--server", server.address, "session", "create", "--agents", "2",
              "--ticks", "200000", "--seed", "4"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const std::string lockstep = client::testing::Lines(created.out)[0];
  const std::string realtime_cfg = client::testing::WriteTempFile(
      ".txtpb",
      "agents: 1 tick_limit: 100000 clock { mode: CLOCK_MODE_REALTIME "
      "period_ms: 5 }");
  created = RunCli({"--server", server.address, "session", "create", "--config",
                    realtime_cfg});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const std::string realtime = client::testing::Lines(created.out)[0];
  auto el = Subprocess::Start(
      {UMWELT_EL_PATH, "--server", server.address, "--session", lockstep});
  auto rl = Subprocess::Start({UMWELT_RL_PATH, "--server", server.address,
                               "--session", lockstep, "--scope", "4"});
  auto rt =
      Subprocess::Start({UMWELT_FAULT_AGENT_PATH, "--server", server.address,
                         "--session", realtime, "--id-file", dir + "/rt.ids"});
  ASSERT_TRUE(WaitFor(
      [&] {
        return GetSession(server.address, lockstep).tick() >= 1000 &&
               GetSession(server.address, realtime).tick() >= 100;
      },
      absl::Seconds(60)));
  ASSERT_EQ(kill(server.process->pid(), SIGKILL), 0);
  server.process->Wait(absl::Seconds(10));
  el->Wait(absl::Seconds(1));
  rl->Wait(absl::Seconds(1));
  rt->Wait(absl::Seconds(1));

  // Every recording verifies up to its last whole record.
  std::map<std::string, Verified> verified;
  for (const auto& id : {lockstep, realtime}) {
    const std::string path = absl::StrCat(dir, "/first/", id, ".umwrec");
    verified[id] = Verify(path);
    EXPECT_EQ(verified[id].error, "") << path;
    EXPECT_GT(verified[id].ticks, 50u) << path;
    std::cout << path << ": " << verified[id].ticks << " ticks verify"
              << (verified[id].torn ? " (a torn last record)" : "") << "\n";
  }

  // A new server continues the lockstep session from its last tick, with
  // the same agent programs taking over its bodies.
  ServerProcess second = StartServer({"--record-dir", dir + "/second"});
  ASSERT_FALSE(second.address.empty());
  const uint64_t last = verified[lockstep].ticks;
  RunResult forked = RunCli({"--server", second.address, "fork",
                             absl::StrCat(dir, "/first/", lockstep, ".umwrec"),
                             "--at-tick", absl::StrCat(last)});
  ASSERT_EQ(forked.exit_code, 0) << forked.err;
  const std::string fork_id = client::testing::Lines(forked.out)[0];
  el = Subprocess::Start(
      {UMWELT_EL_PATH, "--server", second.address, "--session", fork_id});
  rl = Subprocess::Start({UMWELT_RL_PATH, "--server", second.address,
                          "--session", fork_id, "--scope", "4"});
  ASSERT_TRUE(WaitFor(
      [&] { return GetSession(second.address, fork_id).tick() >= last + 500; },
      absl::Seconds(60)));
  RunResult closed =
      RunCli({"--server", second.address, "session", "close", fork_id});
  EXPECT_EQ(closed.exit_code, 0) << closed.err;
  el->Wait(absl::Seconds(10));
  rl->Wait(absl::Seconds(10));
  ASSERT_TRUE(WaitFor(
      [&] {
        return GetSession(second.address, fork_id).recording().state() ==
               v1::RecordingStatus::STATE_COMPLETE;
      },
      absl::Seconds(30)));
  const Verified f = Verify(absl::StrCat(dir, "/second/", fork_id, ".umwrec"));
  EXPECT_EQ(f.error, "");
  EXPECT_EQ(f.start_tick, last);
  EXPECT_GE(f.ticks, 500u);
  std::cout << "fork " << fork_id << " went on from tick " << last << " for "
            << f.ticks << " ticks\n";
  kill(second.process->pid(), SIGTERM);
  second.process->Wait(absl::Seconds(30));
}

// Plays `ticks` lockstep ticks of a two-agent session in process.
void PlayTicks(service::Session& s, const std::vector<v1::JoinResponse>& agents,
               uint64_t from, uint64_t ticks) {
  for (uint64_t t = from; t < from + ticks; ++t) {
    for (const auto& a : agents) {
      const v1::Experiment e =
          service::Exp(a, t, t + 1,
                       t % 4 == 3 ? v1::EXPERIMENT_TYPE_TURN_LEFT
                                  : v1::EXPERIMENT_TYPE_STEP);
      s.Submit(e, [](absl::StatusOr<const v1::Result*>) {});
    }
  }
}

std::vector<v1::JoinResponse> JoinTwo(service::Session& s) {
  std::vector<v1::JoinResponse> agents;
  for (int i = 0; i < 2; ++i) {
    v1::JoinRequest j;
    j.set_session_id(s.id());
    auto r = s.Join(j);
    EXPECT_TRUE(r.ok()) << r.status();
    agents.push_back(*r);
  }
  return agents;
}

TEST(SlowConsumer, AWatcherThatStopsReadingIsDroppedTheOthersGoOn) {
  service::ServerConfig config;
  config.registry.session.watcher_buffer = 64;
  TestServer server(std::move(config));
  v1::SessionConfig c;
  c.set_agents(2);
  c.set_tick_limit(2'000'000);
  const std::string id = server.Create(c).session_id();
  auto session = *server.server().registry().Get(id);
  auto agents = JoinTwo(*session);
  // Small flow-control windows on the slow watcher's connection, so that
  // the network holds little of what it does not read.
  grpc::ChannelArguments small;
  small.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  small.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 16 << 10);
  small.SetInt("umwelt.slow", 1);
  auto slow_stub = v1::SessionService::NewStub(grpc::CreateCustomChannel(
      server.address(), grpc::InsecureChannelCredentials(), small));
  grpc::ClientContext slow_ctx;
  client::SetDeadline(&slow_ctx, absl::Seconds(120));
  v1::StreamTicksRequest req;
  req.set_session_id(id);
  auto slow = slow_stub->StreamTicks(&slow_ctx, req);
  v1::StreamTicksResponse msg;
  ASSERT_TRUE(slow->Read(&msg));  // the keyframe; then it stops reading
  // A watcher that keeps up reads every tick.
  std::atomic<uint64_t> good_ticks{0};
  std::atomic<bool> good_ok{false};
  std::thread good([&] {
    auto stub = v1::SessionService::NewStub(grpc::CreateChannel(
        server.address(), grpc::InsecureChannelCredentials()));
    grpc::ClientContext ctx;
    client::SetDeadline(&ctx, absl::Seconds(120));
    auto reader = stub->StreamTicks(&ctx, req);
    v1::StreamTicksResponse m;
    while (reader->Read(&m)) {
      if (m.has_tick()) ++good_ticks;
    }
    good_ok = reader->Finish().ok();
  });
  ASSERT_TRUE(WaitFor([&] { return session->Info().watchers() == 2; },
                      absl::Seconds(10)));
  // Ticks until the slow one is dropped (bounded: 60 s, 2 000 000 ticks).
  const absl::Time start = absl::Now();
  uint64_t t = 0;
  // In steps well below the buffer, each read by the good watcher before
  // the next: it keeps up (it is not the one being tested).
  constexpr uint64_t kStep = 16;
  while (session->Info().watchers() == 2 && t < 1'900'000 &&
         absl::Now() - start < absl::Seconds(60)) {
    PlayTicks(*session, agents, t, kStep);
    t += kStep;
    WaitFor([&] { return good_ticks >= t; }, absl::Seconds(10));
  }
  const absl::Duration took = absl::Now() - start;
  EXPECT_EQ(session->Info().watchers(), 1u);
  std::cout << "the slow watcher was dropped after " << t << " ticks, " << took
            << " (--watcher-buffer 64)\n";
  // The session and the other watcher went on.
  PlayTicks(*session, agents, t, kStep);
  t += kStep;
  WaitFor([&] { return good_ticks >= t; }, absl::Seconds(10));
  session->Close("test over");
  good.join();
  EXPECT_TRUE(good_ok.load());
  EXPECT_EQ(good_ticks.load(), t);
  // The slow watcher, reading at last, finds what was buffered and the
  // reason it was dropped.
  bool too_slow = false;
  while (slow->Read(&msg)) {
    if (msg.has_end())
      too_slow = msg.end().reason() == v1::StreamEnd::REASON_TOO_SLOW;
  }
  EXPECT_TRUE(too_slow);
  EXPECT_EQ(slow->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST(KeepaliveIgnored, AStoppedPeerIsDroppedAfterTheKeepaliveTimeout) {
  service::ServerConfig config;
  config.keepalive_time = absl::Seconds(1);
  config.keepalive_timeout = absl::Seconds(1);
  TestServer server(std::move(config));
  v1::SessionConfig c;
  c.set_agents(2);
  c.set_tick_limit(1000);
  const std::string id = server.Create(c).session_id();
  auto session = *server.server().registry().Get(id);
  // A watcher in another process; once it is stopped (SIGSTOP) its kernel
  // still acknowledges TCP but nothing answers HTTP/2 pings.
  auto watcher = client::testing::StartCli(
      {"--server", server.address(), "watch", id, "--lines"});
  ASSERT_TRUE(WaitFor([&] { return session->Info().watchers() == 1; },
                      absl::Seconds(20)));
  // A watcher in this process answers its pings.
  auto stub = v1::SessionService::NewStub(grpc::CreateChannel(
      server.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(60));
  v1::StreamTicksRequest req;
  req.set_session_id(id);
  auto reader = stub->StreamTicks(&ctx, req);
  v1::StreamTicksResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(WaitFor([&] { return session->Info().watchers() == 2; },
                      absl::Seconds(10)));
  // Idle for a few keepalive periods: nobody is dropped.
  absl::SleepFor(absl::Seconds(3));
  EXPECT_EQ(session->Info().watchers(), 2u);

  ASSERT_EQ(kill(watcher->pid(), SIGSTOP), 0);
  const absl::Time stopped = absl::Now();
  // Dropped after keepalive time + timeout (2 s), give or take a ping.
  EXPECT_TRUE(WaitFor([&] { return session->Info().watchers() == 1; },
                      absl::Seconds(15)));
  const absl::Duration took = absl::Now() - stopped;
  std::cout << "the stopped watcher was dropped " << took
            << " after SIGSTOP (keepalive 1 s + timeout 1 s)\n";
  EXPECT_LT(took, absl::Seconds(8));
  // The other watcher is still there and gets the session's ticks.
  auto agents = JoinTwo(*session);
  PlayTicks(*session, agents, 0, 10);
  int ticks = 0;
  while (ticks < 10 && reader->Read(&msg)) {
    if (msg.has_tick()) ++ticks;
  }
  EXPECT_EQ(ticks, 10);
  kill(watcher->pid(), SIGKILL);
  watcher->Wait(absl::Seconds(10));
  ctx.TryCancel();
  reader->Finish();
}

}  // namespace
}  // namespace umwelt
