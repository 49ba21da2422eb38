// Every server limit, hit once over gRPC: RESOURCE_EXHAUSTED naming the
// limit, while a bystander session on its own connection keeps playing.
// Then keepalive and the maximum connection age (agents resume on a new
// connection). The drain on SIGTERM is in shutdown_test.cc.
#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "agents/harness/run.h"
#include "client/connection.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "tests/agents/test_support.h"
#include "tests/paths.h"
#include "tests/remote/support.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::remote_test {
namespace {

using ::testing::HasSubstr;

class LimitsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service::ServerConfig config;
    config.listen = "127.0.0.1:0";
    auto& l = config.registry.limits;
    l.max_sessions = 4;
    l.max_agents_per_session = 2;
    l.max_watchers_per_session = 1;
    l.maze.max_side = 16;
    l.maze.max_cells = 200;
    l.max_tick_limit = 1000;
    l.max_message_bytes = 4096;
    l.max_batch = 4;
    l.max_experiments_per_second = 20;
    server_ = Start(config);
    ASSERT_NE(server_, nullptr);
    channel_ = OwnChannel(server_->address());
    sessions_ = v1::SessionService::NewStub(channel_);
    agents_ = v1::AgentService::NewStub(channel_);

    // The bystander: a one-agent session played on a connection of its
    // own, one tick after each limit.
    auto own = OwnChannel(server_->address());
    bystander_sessions_ = v1::SessionService::NewStub(own);
    bystander_agents_ = v1::AgentService::NewStub(own);
    v1::CreateSessionRequest req;
    req.mutable_config()->set_tick_limit(1000);
    v1::CreateSessionResponse created;
    ASSERT_TRUE(
        bystander_sessions_->CreateSession(Ctx().get(), req, &created).ok());
    v1::JoinRequest join;
    join.set_session_id(created.session().session_id());
    ASSERT_TRUE(bystander_agents_->Join(Ctx().get(), join, &bystander_).ok());
  }

  // The bystander plays its next tick.
  void BystanderPlays() {
    v1::ExperimentRequest req;
    *req.mutable_experiment() = Step(bystander_, bystander_tick_);
    v1::ExperimentResponse resp;
    grpc::Status s = bystander_agents_->Experiment(Ctx().get(), req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(resp.result().tick(), bystander_tick_);
    ++bystander_tick_;
  }

  grpc::Status Create(const std::string& config_text,
                      v1::CreateSessionResponse* out = nullptr) {
    v1::CreateSessionRequest req;
    *req.mutable_config() = harness::testing::Config(config_text);
    v1::CreateSessionResponse resp;
    return sessions_->CreateSession(Ctx().get(), req, out ? out : &resp);
  }

  static void ExpectExhausted(const grpc::Status& s, const std::string& names) {
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
        << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(names));
  }

  std::unique_ptr<service::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
  std::unique_ptr<v1::SessionService::Stub> bystander_sessions_;
  std::unique_ptr<v1::AgentService::Stub> bystander_agents_;
  v1::JoinResponse bystander_;
  uint64_t bystander_tick_ = 0;
};

TEST_F(LimitsTest, EveryLimitIsAnsweredWithResourceExhausted) {
  // Maze size, tick limit, message size: refused at CreateSession.
  ExpectExhausted(Create("maze { generated { width: 17 height: 4 seed: 1 } }"),
                  "max_maze_side=16");
  ExpectExhausted(Create("maze { generated { width: 15 height: 15 seed: 1 } }"),
                  "more than the limit of 200");
  BystanderPlays();
  ExpectExhausted(Create("tick_limit: 1001"), "max_tick_limit=1000");
  // One rule for agents too, however the config asks for them.
  ExpectExhausted(Create("agents: 3"), "max_agents_per_session=2");
  ExpectExhausted(Create("limits { max_agents: 3 }"),
                  "max_agents_per_session=2");
  BystanderPlays();
  ExpectExhausted(Create("name: '" + std::string(150, 'n') +
                         "' maze { text: '" + std::string(5000, '.') + "' }"),
                  "larger than max");
  BystanderPlays();

  // Agents per session.
  v1::CreateSessionResponse two;
  ASSERT_TRUE(Create("agents: 2 tick_limit: 100", &two).ok());
  v1::JoinRequest join;
  join.set_session_id(two.session().session_id());
  v1::JoinResponse a, b, c;
  ASSERT_TRUE(agents_->Join(Ctx().get(), join, &a).ok());
  ASSERT_TRUE(agents_->Join(Ctx().get(), join, &b).ok());
  ExpectExhausted(agents_->Join(Ctx().get(), join, &c), "max_agents=2");
  BystanderPlays();

  // Watchers per session.
  {
    grpc::ClientContext first_ctx;
    v1::StreamTicksRequest watch;
    watch.set_session_id(two.session().session_id());
    auto first = sessions_->StreamTicks(&first_ctx, watch);
    v1::StreamTicksResponse msg;
    ASSERT_TRUE(first->Read(&msg));
    auto ctx = Ctx();
    auto second = sessions_->StreamTicks(ctx.get(), watch);
    EXPECT_FALSE(second->Read(&msg));
    ExpectExhausted(second->Finish(), "max_watchers=1");
    first_ctx.TryCancel();
    while (first->Read(&msg)) {
    }
    static_cast<void>(first->Finish());
  }
  BystanderPlays();

  // Batch size.
  {
    auto ctx = Ctx();
    auto stream = agents_->ExperimentStream(ctx.get());
    v1::ExperimentStreamRequest req;
    for (int i = 0; i < 5; ++i) *req.add_experiments() = Step(a, 0);
    ASSERT_TRUE(stream->Write(req));
    v1::ExperimentStreamResponse resp;
    ASSERT_TRUE(stream->Read(&resp));
    ASSERT_EQ(resp.outcomes_size(), 5);
    EXPECT_EQ(resp.outcomes(0).error().code(),
              static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED));
    EXPECT_THAT(resp.outcomes(0).error().message(), HasSubstr("max_batch=4"));
    stream->WritesDone();
    EXPECT_TRUE(stream->Finish().ok());
  }
  BystanderPlays();

  // Sessions.
  grpc::Status s;
  int created = 0;
  while ((s = Create("tick_limit: 10")).ok() && created < 10) ++created;
  ExpectExhausted(s, "max_sessions=4");
  BystanderPlays();
}

TEST_F(LimitsTest, ExperimentsPerSecondPerConnection) {
  // Unary: the bucket holds 20; experiments for an unknown session still
  // count, so the 21st within the second is refused before any lookup.
  v1::ExperimentRequest req;
  req.mutable_experiment()->set_session_id("s-none");
  int not_found = 0;
  grpc::Status s;
  // The bucket refills by one every 50 ms: unary calls faster than that
  // empty it, and the bound is generous for a slow machine.
  for (int i = 0; i < 400; ++i) {
    v1::ExperimentResponse resp;
    s = agents_->Experiment(Ctx().get(), req, &resp);
    if (s.error_code() != grpc::StatusCode::NOT_FOUND) break;
    ++not_found;
  }
  EXPECT_GE(not_found, 20);
  EXPECT_LT(not_found, 400);
  ExpectExhausted(s, "max_experiments_per_second=20");
  // Another connection has a bucket of its own.
  BystanderPlays();

  // Streamed experiments count against the same connection. The bucket
  // may have refilled a little while the bystander played (one token per
  // 50 ms), so send more than it can hold at once, pipelined (the test's
  // max_batch is 4): some of them are refused, however slow the machine.
  auto ctx = Ctx();
  auto stream = agents_->ExperimentStream(ctx.get());
  v1::ExperimentStreamRequest batch;
  for (int i = 0; i < 4; ++i) *batch.add_experiments() = req.experiment();
  constexpr int kBatches = 10;  // 40 experiments, twice the bucket
  for (int i = 0; i < kBatches; ++i) ASSERT_TRUE(stream->Write(batch));
  int refused = 0, passed = 0;
  for (int i = 0; i < kBatches; ++i) {
    v1::ExperimentStreamResponse resp;
    ASSERT_TRUE(stream->Read(&resp));
    for (const auto& o : resp.outcomes()) {
      if (o.error().code() ==
          static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED)) {
        EXPECT_THAT(o.error().message(),
                    HasSubstr("max_experiments_per_second=20"));
        ++refused;
      } else {
        EXPECT_EQ(o.error().code(),
                  static_cast<int>(grpc::StatusCode::NOT_FOUND));
        ++passed;
      }
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_LE(passed, 20);
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());

  // The bucket refills: a second later the connection may send again.
  absl::SleepFor(absl::Milliseconds(1100));
  v1::ExperimentResponse later;
  EXPECT_EQ(agents_->Experiment(Ctx().get(), req, &later).error_code(),
            grpc::StatusCode::NOT_FOUND);
  BystanderPlays();
  EXPECT_EQ(server_->registry().options().limits.max_experiments_per_second,
            20u);
}

TEST(ConnectionRates, TokenBucket) {
  service::ConnectionRates rates(10);
  const absl::Time t0 = absl::FromUnixSeconds(1000);
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(rates.Take("a", 1, t0)) << i;
  EXPECT_FALSE(rates.Take("a", 1, t0));
  EXPECT_TRUE(rates.Take("b", 10, t0));  // another connection
  EXPECT_TRUE(rates.Take("a", 1, t0 + absl::Milliseconds(100)));
  EXPECT_FALSE(rates.Take("a", 1, t0 + absl::Milliseconds(100)));
  // Never more than one second's worth, however long the pause.
  EXPECT_TRUE(rates.Take("a", 10, t0 + absl::Hours(1)));
  EXPECT_FALSE(rates.Take("a", 1, t0 + absl::Hours(1)));
  service::ConnectionRates unlimited(0);
  EXPECT_TRUE(unlimited.Take("a", 1 << 30, t0));
}

// With a short maximum connection age the server closes every connection
// after a while; the agent resumes on a new one and plays to the end.
TEST(ConnectionAge, AgentsResumeOnANewConnection) {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.max_connection_age = absl::Milliseconds(300);
  config.max_connection_age_grace = absl::Milliseconds(100);
  config.keepalive_time = absl::Seconds(1);
  config.keepalive_timeout = absl::Seconds(1);
  auto server = Start(config);
  ASSERT_NE(server, nullptr);
  const std::string id = harness::testing::CreateSession(
      server->address(),
      harness::testing::Config(
          "tick_limit: 400 clock { mode: CLOCK_MODE_REALTIME "
          "period_ms: 5 }"));
  ASSERT_FALSE(id.empty());
  auto el = harness::testing::MakeEl(1);
  auto report =
      harness::Run(*el, harness::testing::JoinOptions(server->address(), id));
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->status, v1::EPISODE_STATUS_TRUNCATED);
  EXPECT_GE(report->reconnects, 1u);
}

}  // namespace
}  // namespace umwelt::remote_test
