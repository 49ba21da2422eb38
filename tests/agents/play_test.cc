// The agents as gRPC clients of a real server on 127.0.0.1:0: a full EL
// episode, determinism over gRPC and in process, resumption after broken
// streams and cut connections, ticks missed while away, a mixed EL + RL
// lockstep session, and the errors a user sees.
#include "agents/harness/play.h"

#include <set>
#include <thread>

#include "absl/synchronization/notification.h"
#include "agents/harness/run.h"
#include "grpcpp/server_builder.h"
#include "gtest/gtest.h"
#include "server/service/timers.h"
#include "tests/agents/in_process.h"
#include "tests/agents/test_support.h"
#include "wire/config.h"

namespace umwelt::harness::testing {
namespace {

using Fault = GrpcLinkOptions::Fault;

class PlayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = StartServer();
    ASSERT_NE(server_, nullptr);
    address_ = server_->address();
  }

  // Plays one agent in a new session of `config` over gRPC.
  struct Played {
    Report report;
    TickLog log;
    std::vector<std::string> results;
    Recorder recorder;
  };
  Played PlayGrpc(Policy& policy, const std::string& config,
                  std::function<void(AgentRunOptions&)> tweak = nullptr) {
    Played out;
    const std::string id = CreateSession(address_, Config(config));
    AgentRunOptions options = JoinOptions(address_, id);
    if (tweak) tweak(options);
    auto report = harness::Run(policy, options, &out.recorder);
    EXPECT_TRUE(report.ok()) << report.status();
    if (report.ok()) out.report = *report;
    out.log = ReadTicks(address_, id);
    out.results = out.recorder.Results();
    return out;
  }

  std::unique_ptr<service::Server> server_;
  std::string address_;
};

TEST_F(PlayTest, ElAgentPlaysAThousandTicksOverGrpc) {
  auto el = MakeEl(7);
  Played p = PlayGrpc(*el, "seed: 7");
  const Report& r = p.report;
  EXPECT_EQ(r.status, v1::EPISODE_STATUS_TRUNCATED);
  EXPECT_EQ(r.agent_id, "agent-1");
  EXPECT_EQ(r.totals.ticks, 1000u);
  EXPECT_EQ(r.reconnects, 0u);
  EXPECT_EQ(r.missed_ticks, 0u);
  ASSERT_EQ(p.recorder.records.size(), 1000u);
  double valence = 0;
  uint64_t negatives = 0;
  for (uint64_t t = 0; t < 1000; ++t) {
    const TickRecord& rec = p.recorder.records[t];
    EXPECT_EQ(rec.tick, t);
    EXPECT_EQ(rec.seq, t + 1);
    ASSERT_TRUE(rec.valence.has_value());
    EXPECT_FALSE(rec.reward.has_value()) << "an enactive body gets no reward";
    EXPECT_FALSE(rec.ate_food.has_value());
    EXPECT_EQ(rec.negative, *rec.valence < 0);
    valence += *rec.valence;
    negatives += rec.negative ? 1 : 0;
  }
  EXPECT_DOUBLE_EQ(r.totals.value, valence);
  EXPECT_EQ(r.totals.negatives, negatives);
  // The server's count of what the body did agrees with the agent's.
  EXPECT_EQ(r.score.bumps(), r.totals.bumps);
  EXPECT_EQ(r.score.steps(), r.totals.steps);
  EXPECT_EQ(r.score.idles(), 0u);
  EXPECT_GT(r.totals.steps, 0u);
  EXPECT_GT(r.policy.memory, 0u);
  // Ten windows of 100 ticks, whose counts add up to the totals; the last
  // one's food is the final score.
  ASSERT_EQ(r.windows.size(), 10u);
  uint64_t window_negatives = 0;
  for (size_t k = 0; k < r.windows.size(); ++k) {
    EXPECT_EQ(r.windows[k].first_tick, 100 * k);
    EXPECT_EQ(r.windows[k].last_tick, 100 * k + 99);
    EXPECT_EQ(r.windows[k].totals.ticks, 100u);
    window_negatives += r.windows[k].totals.negatives;
  }
  EXPECT_EQ(window_negatives, r.totals.negatives);
  EXPECT_EQ(r.windows.back().food_so_far, r.score.food());
  // The session's own record of the ticks shows the same experiments.
  ASSERT_EQ(p.log.ticks.size(), 1000u);
  for (uint64_t t = 0; t < 1000; ++t) {
    const v1::Tick& tick = p.log.ticks[t];
    ASSERT_EQ(tick.events_size(), 1);
    EXPECT_FALSE(tick.events(0).idle());
    EXPECT_EQ(tick.events(0).success(), p.recorder.records[t].success);
  }
}

// The same seeds give the same ticks, byte for byte: twice over gRPC, and
// in process (InProcessLink straight to a service::Session).
TEST_F(PlayTest, SameSeedsGiveSameTicksOverGrpcTwiceAndInProcess) {
  for (bool rl : {false, true}) {
    SCOPED_TRACE(rl ? "rl" : "el");
    auto make = [rl]() -> std::unique_ptr<Policy> {
      if (rl) return MakeRl(5, 4);
      return MakeEl(5);
    };
    auto first = make();
    auto second = make();
    Played a = PlayGrpc(*first, "seed: 9 tick_limit: 600");
    Played b = PlayGrpc(*second, "seed: 9 tick_limit: 600");
    ASSERT_EQ(a.log.hashes.size(), 600u);
    EXPECT_EQ(a.log.initial_hash, b.log.initial_hash);
    EXPECT_EQ(a.log.hashes, b.log.hashes);
    EXPECT_EQ(a.results, b.results);

    service::Timers timers;
    auto resolved =
        wire::Resolve(Config("seed: 9 tick_limit: 600"), wire::Limits(), 0);
    ASSERT_TRUE(resolved.ok()) << resolved.status();
    auto session = service::Session::Create("s-in-process", *resolved,
                                            service::SessionOptions(), &timers);
    ASSERT_TRUE(session.ok()) << session.status();
    InProcessLink link(*session);
    auto third = make();
    Recorder recorder;
    auto report = Play(*third, link, PlayOptions(), &recorder);
    ASSERT_TRUE(report.ok()) << report.status();
    EXPECT_EQ(report->totals.ticks, 600u);
    TickLog c = ReadTicks(**session);
    EXPECT_EQ(a.log.initial_hash, c.initial_hash);
    EXPECT_EQ(a.log.hashes, c.hashes);
    EXPECT_EQ(a.results, recorder.Results());
    EXPECT_EQ(a.report.score.food(), report->score.food());

    if (!rl) {
      // Another agent seed plays differently: the comparison can fail.
      auto other = MakeEl(6);
      Played d = PlayGrpc(*other, "seed: 9 tick_limit: 600");
      EXPECT_NE(a.log.hashes, d.log.hashes);
    }
  }
}

// Streams broken before and after the write are resumed with the same
// token, tick and seq; the run equals an uninterrupted one.
TEST_F(PlayTest, ResumesAfterBrokenStreamsWithTheSameTicks) {
  auto plain = MakeEl(3);
  Played reference = PlayGrpc(*plain, "seed: 4");

  std::set<uint64_t> done;
  const std::set<uint64_t> after = {0, 3, 250, 251, 600, 999};
  const std::set<uint64_t> before = {100, 700};
  auto broken = MakeEl(3);
  Played resumed = PlayGrpc(*broken, "seed: 4", [&](AgentRunOptions& o) {
    o.link.fault = [&](const v1::Experiment& e) {
      if (!done.insert(e.tick()).second) return Fault::kNone;  // a resend
      if (after.count(e.tick())) return Fault::kAfterWrite;
      if (before.count(e.tick())) return Fault::kBeforeWrite;
      return Fault::kNone;
    };
  });
  EXPECT_EQ(resumed.report.reconnects, after.size() + before.size());
  EXPECT_EQ(resumed.report.missed_ticks, 0u);
  EXPECT_EQ(resumed.report.totals.ticks, 1000u);
  EXPECT_EQ(resumed.report.score.idles(), 0u);
  EXPECT_EQ(resumed.report.status, v1::EPISODE_STATUS_TRUNCATED);
  ASSERT_EQ(resumed.log.hashes.size(), 1000u);
  EXPECT_EQ(resumed.log.hashes, reference.log.hashes);
  EXPECT_EQ(resumed.results, reference.results);
}

// A real network failure: every TCP connection between agent and server is
// cut while experiments are in flight; the agent reconnects and resumes.
TEST_F(PlayTest, ResumesAfterTheConnectionIsCut) {
  auto proxy = TcpProxy::Start(address_);
  ASSERT_NE(proxy, nullptr);
  auto plain = MakeRl(2, 4);
  Played reference = PlayGrpc(*plain, "seed: 12 tick_limit: 500");

  std::set<uint64_t> done;
  auto cut = MakeRl(2, 4);
  Played resumed =
      PlayGrpc(*cut, "seed: 12 tick_limit: 500", [&](AgentRunOptions& o) {
        o.link.connect.server = proxy->address();
        o.link.fault = [&](const v1::Experiment& e) {
          if ((e.tick() == 123 || e.tick() == 321) &&
              done.insert(e.tick()).second) {
            proxy->CutAll();
          }
          return Fault::kNone;
        };
      });
  EXPECT_GE(proxy->cuts(), 2);
  EXPECT_GE(resumed.report.reconnects, 2u);
  EXPECT_EQ(resumed.report.totals.ticks, 500u);
  EXPECT_EQ(resumed.log.hashes, reference.log.hashes);
  EXPECT_EQ(resumed.results, reference.results);
}

// Away longer than the lockstep deadline: the session idles the body; the
// agent's decision is sent for the open tick instead, and the policy sees
// one result after the other.
TEST_F(PlayTest, TicksMissedWhileAwayAreCountedAndTheDecisionResent) {
  std::set<uint64_t> done;
  v1::ExperimentType decided = v1::EXPERIMENT_TYPE_UNSPECIFIED;
  auto el = MakeEl(1);
  // Away for a second, while the session resolves a tick every 250 ms.
  Played p = PlayGrpc(*el, "seed: 2 tick_limit: 300 clock { deadline_ms: 250 }",
                      [&](AgentRunOptions& o) {
                        o.link.resume.initial_backoff = absl::Seconds(1);
                        o.link.resume.max_backoff = absl::Seconds(1);
                        o.link.fault = [&](const v1::Experiment& e) {
                          if (e.tick() != 50 || !done.insert(e.tick()).second) {
                            return Fault::kNone;
                          }
                          decided = e.experiment();
                          return Fault::kBeforeWrite;
                        };
                      });
  const Report& r = p.report;
  EXPECT_EQ(r.status, v1::EPISODE_STATUS_TRUNCATED);
  EXPECT_GE(r.missed_ticks, 2u);
  EXPECT_EQ(r.score.idles(), r.missed_ticks);
  EXPECT_EQ(r.totals.ticks + r.missed_ticks, 300u);
  uint64_t idle_events = 0;
  for (const auto& t : p.log.ticks) idle_events += t.events(0).idle() ? 1 : 0;
  EXPECT_EQ(idle_events, r.missed_ticks);
  // The ticks of the gap idled, and the one after it carries the experiment
  // decided for tick 50, with a new seq.
  const auto& records = p.recorder.records;
  ASSERT_GT(records.size(), 51u);
  EXPECT_EQ(records[49].tick, 49u);
  ASSERT_GT(records[50].tick, 50u);
  for (uint64_t t = 50; t < records[50].tick; ++t) {
    EXPECT_TRUE(p.log.ticks[t].events(0).idle()) << "tick " << t;
  }
  EXPECT_EQ(records[50].result.experiment(), decided);
  EXPECT_GT(records[50].seq, records[49].seq + 1);
}

// Tells another thread that the agent has joined (and that its session was
// still waiting for the others).
struct JoinSignal final : PlayObserver {
  void OnJoined(const v1::JoinResponse& join, const v1::SessionInfo&) override {
    EXPECT_EQ(join.status(), v1::EPISODE_STATUS_WAITING);
    joined.Notify();
  }
  absl::Notification joined;
};

// One EL and one RL agent, both remote clients, in one lockstep session
// that starts when both have joined. The ticks are the same every time and
// in process: the seeded resolution order does not depend on which client's
// experiment arrives first.
TEST_F(PlayTest, MixedSessionOfElAndRlInLockstep) {
  const std::string config = "seed: 11 agents: 2 tick_limit: 1000";
  auto play_mixed = [&]() {
    const std::string id = CreateSession(address_, Config(config));
    auto el = MakeEl(21);
    auto rl = MakeRl(22, 4);
    JoinSignal signal;
    absl::StatusOr<Report> el_report, rl_report;
    std::thread el_thread([&] {
      el_report = harness::Run(*el, JoinOptions(address_, id), &signal);
    });
    // Joins in a fixed order, so that agent ids and start cells match.
    EXPECT_TRUE(
        signal.joined.WaitForNotificationWithTimeout(absl::Seconds(30)));
    std::thread rl_thread(
        [&] { rl_report = harness::Run(*rl, JoinOptions(address_, id)); });
    el_thread.join();
    rl_thread.join();
    EXPECT_TRUE(el_report.ok()) << el_report.status();
    EXPECT_TRUE(rl_report.ok()) << rl_report.status();
    if (el_report.ok() && rl_report.ok()) {
      EXPECT_EQ(el_report->agent_id, "agent-1");
      EXPECT_EQ(rl_report->agent_id, "agent-2");
      EXPECT_EQ(el_report->totals.ticks, 1000u);
      EXPECT_EQ(rl_report->totals.ticks, 1000u);
      EXPECT_EQ(el_report->score.idles() + rl_report->score.idles(), 0u);
    }
    return ReadTicks(address_, id);
  };
  TickLog a = play_mixed();
  ASSERT_EQ(a.ticks.size(), 1000u);
  for (const auto& t : a.ticks) {
    ASSERT_EQ(t.events_size(), 2);
    EXPECT_FALSE(t.events(0).idle());
    EXPECT_FALSE(t.events(1).idle());
  }
  TickLog b = play_mixed();
  EXPECT_EQ(a.hashes, b.hashes);

  // In process, each agent on its own thread.
  service::Timers timers;
  auto resolved = wire::Resolve(Config(config), wire::Limits(), 0);
  ASSERT_TRUE(resolved.ok());
  auto session = service::Session::Create("s-mixed", *resolved,
                                          service::SessionOptions(), &timers);
  ASSERT_TRUE(session.ok());
  InProcessLink el_link(*session), rl_link(*session);
  auto el = MakeEl(21);
  auto rl = MakeRl(22, 4);
  JoinSignal signal;
  absl::StatusOr<Report> el_report, rl_report;
  std::thread el_thread(
      [&] { el_report = Play(*el, el_link, PlayOptions(), &signal); });
  signal.joined.WaitForNotification();
  std::thread rl_thread([&] { rl_report = Play(*rl, rl_link, PlayOptions()); });
  el_thread.join();
  rl_thread.join();
  ASSERT_TRUE(el_report.ok()) << el_report.status();
  ASSERT_TRUE(rl_report.ok()) << rl_report.status();
  TickLog c = ReadTicks(**session);
  EXPECT_EQ(a.hashes, c.hashes);
}

// A fake ServerService stands in for servers this client cannot use.
class FakeServerInfo final : public v1::ServerService::CallbackService {
 public:
  FakeServerInfo(std::string protocol, uint32_t revision)
      : protocol_(std::move(protocol)), revision_(revision) {}
  grpc::ServerUnaryReactor* GetServerInfo(
      grpc::CallbackServerContext* ctx, const v1::GetServerInfoRequest*,
      v1::GetServerInfoResponse* resp) override {
    resp->set_server_version("9.9.9");
    resp->set_protocol(protocol_);
    resp->set_protocol_revision(revision_);
    auto* reactor = ctx->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }

 private:
  std::string protocol_;
  uint32_t revision_;
};

TEST(IncompatibleServerTest, IsRefusedWithAClearMessage) {
  for (auto [protocol, revision, expected] :
       {std::tuple{"umwelt.v2", 1u, "speaks protocol 'umwelt.v2'"},
        std::tuple{"umwelt.v1", 0u, "has protocol revision 0 of umwelt.v1"}}) {
    FakeServerInfo service(protocol, revision);
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                             &port);
    builder.RegisterService(&service);
    auto server = builder.BuildAndStart();
    ASSERT_NE(server, nullptr);
    auto el = MakeEl(1);
    AgentRunOptions options;
    options.link.connect.server = absl::StrCat("127.0.0.1:", port);
    options.create = v1::SessionConfig();
    auto report = harness::Run(*el, options);
    ASSERT_FALSE(report.ok());
    EXPECT_EQ(report.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(report.status().message().find(expected), std::string::npos)
        << report.status();
    EXPECT_FALSE(IsUsageError(report.status()));
    server->Shutdown(std::chrono::system_clock::now());
  }
}

TEST_F(PlayTest, UserErrorsAreUsageErrorsAndOthersAreNot) {
  auto el = MakeEl(1);
  auto unknown = harness::Run(*el, JoinOptions(address_, "s-does-not-exist"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(IsUsageError(unknown.status())) << unknown.status();

  AgentRunOptions create = JoinOptions(address_, "");
  create.session_id.reset();
  create.create = Config("tick_limit: 0");
  auto refused = harness::Run(*el, create);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(IsUsageError(refused.status()));
  EXPECT_NE(refused.status().message().find("tick_limit"), std::string::npos)
      << refused.status();

  // Nothing listens on port 1.
  AgentRunOptions nowhere = JoinOptions("127.0.0.1:1", "s-x");
  nowhere.link.connect.timeout = absl::Seconds(2);
  auto unreachable = harness::Run(*el, nowhere);
  ASSERT_FALSE(unreachable.ok());
  EXPECT_EQ(unreachable.status().code(), absl::StatusCode::kUnavailable)
      << unreachable.status();
  EXPECT_NE(unreachable.status().message().find("127.0.0.1:1"),
            std::string::npos);
  EXPECT_FALSE(IsUsageError(unreachable.status()));
}

}  // namespace
}  // namespace umwelt::harness::testing
