// Integration tests against a real umwelt-server on 127.0.0.1:0, through
// real gRPC clients.
#include "server/service/server.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/json_util.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "tests/child_process.h"
#include "tests/paths.h"
#include "tests/server/test_support.h"
#include "umwelt/v1/umwelt.grpc.pb.h"
#include "umwelt/version.h"

namespace umwelt::service {
namespace {

std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 10) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(seconds));
  return ctx;
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.registry.limits.max_message_bytes = 64 << 10;
    config.registry.limits.max_sessions = 80;
    config.registry.limits.max_batch = 64;
    auto s = Server::Start(config);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = *std::move(s);
    channel_ = grpc::CreateChannel(server_->address(),
                                   grpc::InsecureChannelCredentials());
    sessions_ = v1::SessionService::NewStub(channel_);
    agents_ = v1::AgentService::NewStub(channel_);
    info_ = v1::ServerService::NewStub(channel_);
  }

  v1::SessionInfo Create(const std::string& text) {
    v1::CreateSessionRequest req;
    EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(
        text, req.mutable_config()));
    v1::CreateSessionResponse resp;
    auto st = sessions_->CreateSession(Ctx().get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp.session();
  }

  v1::JoinResponse Join(const std::string& session, double scope = 0) {
    v1::JoinRequest req;
    req.set_session_id(session);
    if (scope > 0) req.mutable_body()->mutable_scoped()->set_scope(scope);
    v1::JoinResponse resp;
    auto st = agents_->Join(Ctx().get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp;
  }

  grpc::Status Unary(const v1::Experiment& e, v1::Result* out = nullptr,
                     int seconds = 10) {
    v1::ExperimentRequest req;
    *req.mutable_experiment() = e;
    v1::ExperimentResponse resp;
    auto st = agents_->Experiment(Ctx(seconds).get(), req, &resp);
    if (out) *out = resp.result();
    return st;
  }

  // Plays `ticks` ticks for one agent over its own ExperimentStream.
  std::vector<v1::Result> PlayStream(const v1::JoinResponse& j,
                                     uint64_t ticks) {
    auto ctx = Ctx(30);
    auto stream = agents_->ExperimentStream(ctx.get());
    std::vector<v1::Result> results;
    for (uint64_t t = 0; t < ticks; ++t) {
      v1::ExperimentStreamRequest req;
      *req.add_experiments() = Exp(j, t, t + 1,
                                   t % 4 == 3 ? v1::EXPERIMENT_TYPE_TURN_RIGHT
                                              : v1::EXPERIMENT_TYPE_STEP);
      if (!stream->Write(req)) break;
      v1::ExperimentStreamResponse resp;
      if (!stream->Read(&resp)) break;
      EXPECT_EQ(resp.outcomes_size(), 1);
      if (resp.outcomes(0).has_error()) {
        ADD_FAILURE() << resp.outcomes(0).error().message();
        break;
      }
      results.push_back(resp.outcomes(0).result());
    }
    stream->WritesDone();
    EXPECT_TRUE(stream->Finish().ok());
    return results;
  }

  // Waits (up to a generous bound) until `n` experiments of the session
  // wait for its open tick: what the test sent has arrived.
  void WaitForPending(const std::string& session_id, size_t n) {
    auto s = server_->registry().Get(session_id);
    ASSERT_TRUE(s.ok()) << s.status();
    const absl::Time until = absl::Now() + absl::Seconds(30);
    while ((*s)->PendingExperiments() < n && absl::Now() < until) {
      absl::SleepFor(absl::Milliseconds(1));
    }
    ASSERT_EQ((*s)->PendingExperiments(), n);
  }

  std::unique_ptr<Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
  std::unique_ptr<v1::ServerService::Stub> info_;
};

TEST_F(ServerTest, ServerInfoNamesProtocolAndCapabilities) {
  v1::GetServerInfoResponse resp;
  ASSERT_TRUE(info_->GetServerInfo(Ctx().get(), {}, &resp).ok());
  EXPECT_EQ(resp.protocol(), "umwelt.v1");
  EXPECT_EQ(resp.server_version(), umwelt::kVersion);
  EXPECT_GE(resp.protocol_revision(), 1u);
  EXPECT_EQ(resp.builtin_mazes(0), "paper-8x10");
  EXPECT_EQ(resp.limits().max_message_bytes(), 64u << 10);
  std::set<std::string> caps(resp.capabilities().begin(),
                             resp.capabilities().end());
  EXPECT_TRUE(caps.count("lockstep") && caps.count("batching"));
}

TEST_F(ServerTest, HealthIsServing) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  ASSERT_TRUE(health->Check(Ctx().get(), req, &resp).ok());
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(ServerTest, TwoAgentsInLockstep) {
  auto s = Create("agents: 2 tick_limit: 60");
  auto a = Join(s.session_id()), b = Join(s.session_id(), 3);
  std::vector<v1::Result> ra, rb;
  std::thread ta([&] { ra = PlayStream(a, 60); });
  std::thread tb([&] { rb = PlayStream(b, 60); });
  ta.join();
  tb.join();
  ASSERT_EQ(ra.size(), 60u);
  ASSERT_EQ(rb.size(), 60u);
  for (uint64_t t = 0; t < 60; ++t) {
    EXPECT_EQ(ra[t].tick(), t);
    EXPECT_EQ(rb[t].tick(), t);
    EXPECT_TRUE(rb[t].has_reward());
    EXPECT_FALSE(ra[t].has_reward());
  }
  EXPECT_EQ(ra.back().status(), v1::EPISODE_STATUS_TRUNCATED);
  v1::GetSessionRequest req;
  req.set_session_id(s.session_id());
  v1::GetSessionResponse info;
  ASSERT_TRUE(sessions_->GetSession(Ctx().get(), req, &info).ok());
  EXPECT_EQ(info.session().tick(), 60u);
  EXPECT_EQ(info.session().status(), v1::EPISODE_STATUS_TRUNCATED);
  EXPECT_EQ(info.session().agents(0).score().idles(), 0u);
}

TEST_F(ServerTest, OneStreamBatchesManySessionsWithPipelining) {
  constexpr int kSessions = 16;
  constexpr uint64_t kTicks = 40;
  std::vector<v1::JoinResponse> joined;
  for (int i = 0; i < kSessions; ++i) {
    joined.push_back(Join(Create("tick_limit: 40").session_id()));
  }
  auto ctx = Ctx(30);
  auto stream = agents_->ExperimentStream(ctx.get());
  // Pipelined: the first two batches go out before any answer is read.
  auto batch = [&](uint64_t t) {
    v1::ExperimentStreamRequest req;
    for (const auto& j : joined) *req.add_experiments() = Exp(j, t, t + 1);
    return req;
  };
  // Pipelined: every tick's batch goes out before any answer is read. With
  // one agent per session each batch resolves as it is read, in order.
  for (uint64_t t = 0; t < kTicks; ++t) ASSERT_TRUE(stream->Write(batch(t)));
  for (uint64_t t = 0; t < kTicks; ++t) {
    v1::ExperimentStreamResponse resp;
    ASSERT_TRUE(stream->Read(&resp));
    ASSERT_EQ(resp.outcomes_size(), kSessions);
    for (int i = 0; i < kSessions; ++i) {
      ASSERT_TRUE(resp.outcomes(i).has_result())
          << resp.outcomes(i).error().message();
      EXPECT_EQ(resp.outcomes(i).result().session_id(), joined[i].session_id());
      EXPECT_EQ(resp.outcomes(i).result().tick(), t);
      EXPECT_EQ(resp.outcomes(i).result().status(),
                t + 1 == kTicks ? v1::EPISODE_STATUS_TRUNCATED
                                : v1::EPISODE_STATUS_RUNNING);
    }
  }
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
}

// The batched path gives the same world as the others: one seeded
// session played with the same experiments in process (Session::Submit),
// by unary calls, and over one ExperimentStream whose every request
// carries the experiments of both agents of the session, has the same
// state hash after every tick.
TEST_F(ServerTest, BatchedUnaryAndInProcessPlayGiveTheSameHashes) {
  constexpr uint64_t kTicks = 60;
  const std::string config =
      "agents: 2 seed: 42 tick_limit: 60 food { period: 15 batch: 3 }";
  auto type = [](uint64_t t, int agent) {
    const uint64_t k = (t * 7 + static_cast<uint64_t>(agent) * 3) % 5;
    return k < 3 ? v1::EXPERIMENT_TYPE_STEP
                 : (k == 3 ? v1::EXPERIMENT_TYPE_TURN_LEFT
                           : v1::EXPERIMENT_TYPE_TURN_RIGHT);
  };
  auto hashes = [&](const std::string& session_id) {
    v1::StreamTicksRequest req;
    req.set_session_id(session_id);
    req.set_from_tick(0);
    auto ctx = Ctx(30);
    auto reader = sessions_->StreamTicks(ctx.get(), req);
    std::vector<uint64_t> out;
    v1::StreamTicksResponse msg;
    while (reader->Read(&msg)) {
      if (msg.has_tick()) out.push_back(msg.tick().state_hash());
    }
    EXPECT_TRUE(reader->Finish().ok());
    return out;
  };

  // In process.
  auto in_process = Create(config);
  auto session = *server_->registry().Get(in_process.session_id());
  v1::JoinRequest jr;
  jr.set_session_id(in_process.session_id());
  auto a0 = session->Join(jr);
  jr.mutable_body()->mutable_scoped()->set_scope(3);
  auto b0 = session->Join(jr);
  ASSERT_TRUE(a0.ok() && b0.ok());
  for (uint64_t t = 0; t < kTicks; ++t) {
    int answered = 0;
    for (const auto* j : {&*a0, &*b0}) {
      const int i = j == &*a0 ? 0 : 1;
      session->Submit(Exp(*j, t, t + 1, type(t, i)),
                      [&](absl::StatusOr<const v1::Result*> r) {
                        EXPECT_TRUE(r.ok()) << r.status();
                        ++answered;
                      });
    }
    ASSERT_EQ(answered, 2) << "tick " << t;
  }
  const std::vector<uint64_t> expected = hashes(in_process.session_id());
  ASSERT_EQ(expected.size(), kTicks);

  // Unary, each agent on its own thread.
  auto unary = Create(config);
  auto a1 = Join(unary.session_id()), b1 = Join(unary.session_id(), 3);
  auto play = [&](const v1::JoinResponse& j, int i) {
    for (uint64_t t = 0; t < kTicks; ++t) {
      grpc::Status st = Unary(Exp(j, t, t + 1, type(t, i)));
      ASSERT_TRUE(st.ok()) << st.error_message();
    }
  };
  std::thread ta([&] { play(a1, 0); });
  play(b1, 1);
  ta.join();
  EXPECT_EQ(hashes(unary.session_id()), expected);

  // Batched: both agents of the session in every request.
  auto batched = Create(config);
  auto a2 = Join(batched.session_id()), b2 = Join(batched.session_id(), 3);
  {
    auto ctx = Ctx(30);
    auto stream = agents_->ExperimentStream(ctx.get());
    for (uint64_t t = 0; t < kTicks; ++t) {
      v1::ExperimentStreamRequest req;
      *req.add_experiments() = Exp(a2, t, t + 1, type(t, 0));
      *req.add_experiments() = Exp(b2, t, t + 1, type(t, 1));
      ASSERT_TRUE(stream->Write(req));
      v1::ExperimentStreamResponse resp;
      ASSERT_TRUE(stream->Read(&resp));
      ASSERT_EQ(resp.outcomes_size(), 2);
      for (const auto& o : resp.outcomes()) {
        ASSERT_TRUE(o.has_result()) << o.error().message();
        EXPECT_EQ(o.result().tick(), t);
      }
    }
    stream->WritesDone();
    EXPECT_TRUE(stream->Finish().ok());
  }
  EXPECT_EQ(hashes(batched.session_id()), expected);
}

TEST_F(ServerTest, ErrorsInABatchLeaveTheStreamAndTheOthersAlone) {
  auto good = Join(Create("").session_id());
  auto ctx = Ctx();
  auto stream = agents_->ExperimentStream(ctx.get());
  v1::ExperimentStreamRequest req;
  *req.add_experiments() = Exp(good, 0, 1);
  auto bad = Exp(good, 0, 1);
  bad.set_session_id("s-nope");
  *req.add_experiments() = bad;
  auto bad_token = Exp(good, 0, 1);
  bad_token.set_agent_token("ffff");
  *req.add_experiments() = bad_token;
  ASSERT_TRUE(stream->Write(req));
  v1::ExperimentStreamResponse resp;
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_EQ(resp.outcomes_size(), 3);
  EXPECT_TRUE(resp.outcomes(0).has_result());
  EXPECT_EQ(resp.outcomes(1).error().code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(resp.outcomes(1).error().session_id(), "s-nope");
  EXPECT_EQ(resp.outcomes(2).error().code(), grpc::StatusCode::UNAUTHENTICATED);
  // An empty request and an oversized batch are answered, not fatal.
  ASSERT_TRUE(stream->Write(v1::ExperimentStreamRequest()));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_EQ(resp.outcomes_size(), 1);
  EXPECT_EQ(resp.outcomes(0).error().code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::ExperimentStreamRequest big;
  for (int i = 0; i < 65; ++i) *big.add_experiments() = Exp(good, 1, 2 + i);
  ASSERT_TRUE(stream->Write(big));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_EQ(resp.outcomes_size(), 65);
  EXPECT_EQ(resp.outcomes(0).error().code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(resp.outcomes(0).error().message().find("max_batch=64"),
            std::string::npos);
  // Still usable.
  v1::ExperimentStreamRequest next;
  *next.add_experiments() = Exp(good, 1, 2);
  ASSERT_TRUE(stream->Write(next));
  ASSERT_TRUE(stream->Read(&resp));
  EXPECT_TRUE(resp.outcomes(0).has_result());
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(ServerTest, LateWatcherSeesKeyframeThenTicksToTheEnd) {
  auto s = Create("tick_limit: 30 keyframe_interval: 10");
  auto a = Join(s.session_id());
  v1::Result r;
  for (uint64_t t = 0; t < 15; ++t)
    ASSERT_TRUE(Unary(Exp(a, t, t + 1), &r).ok());
  v1::StreamTicksRequest req;
  req.set_session_id(s.session_id());
  req.set_from_tick(12);
  auto ctx = Ctx();
  auto reader = sessions_->StreamTicks(ctx.get(), req);
  v1::StreamTicksResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_keyframe());
  EXPECT_EQ(msg.keyframe().tick(), 10u);
  EXPECT_EQ(msg.keyframe().width(), 10u);
  EXPECT_FALSE(msg.keyframe().maze_text().empty());
  std::thread player([&] {
    for (uint64_t t = 15; t < 30; ++t)
      ASSERT_TRUE(Unary(Exp(a, t, t + 1)).ok());
  });
  uint64_t expect = 10;
  bool ended = false;
  while (reader->Read(&msg)) {
    if (msg.has_tick()) {
      EXPECT_EQ(msg.tick().tick(), expect++);
    } else if (msg.has_end()) {
      EXPECT_EQ(msg.end().reason(), v1::StreamEnd::REASON_SESSION_ENDED);
      ended = true;
    }
  }
  player.join();
  EXPECT_TRUE(ended);
  EXPECT_EQ(expect, 30u);
  EXPECT_TRUE(reader->Finish().ok());
}

TEST_F(ServerTest, AgentThatStopsAnsweringIdlesAtTheDeadline) {
  // The deadline is long enough for the catching up below to arrive
  // within it on a loaded machine; the lower bound holds however slow.
  auto s = Create("agents: 2 clock { deadline_ms: 500 }");
  auto a = Join(s.session_id());
  // The first tick opens, and its deadline starts, when b joins.
  const absl::Time start = absl::Now();
  auto b = Join(s.session_id());
  v1::Result r;
  ASSERT_TRUE(Unary(Exp(a, 0, 1), &r).ok());
  ASSERT_TRUE(Unary(Exp(a, 1, 2), &r).ok());
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(1000));
  v1::GetSessionRequest req;
  req.set_session_id(s.session_id());
  v1::GetSessionResponse info;
  ASSERT_TRUE(sessions_->GetSession(Ctx().get(), req, &info).ok());
  EXPECT_EQ(info.session().tick(), 2u);
  EXPECT_TRUE(info.session().agents(1).lagging());
  EXPECT_EQ(info.session().agents(1).score().idles(), 2u);
  // The lagging agent catches up at the open tick: its experiment is
  // held until a's arrives, and both are answered by the same tick.
  grpc::Status caught_up;
  v1::Result rb;
  std::thread tb([&] { caught_up = Unary(Exp(b, 2, 1), &rb); });
  WaitForPending(s.session_id(), 1);
  EXPECT_TRUE(Unary(Exp(a, 2, 3), &r).ok());
  tb.join();
  EXPECT_TRUE(caught_up.ok()) << caught_up.error_message();
  EXPECT_EQ(rb.tick(), 2u);
  EXPECT_EQ(r.tick(), 2u);
}

// Streams cancelled right after their request was written: whether the
// server reads that request before the cancellation, after it, or even
// after the stream has finished, no answer is left for a stream that is
// gone. Here 600 of them, from 4 clients at once, leave agent A's experiment
// for tick 0 waiting (or not), and then the tick resolves. (A request read
// after Finish used to reach the session, which later answered the deleted
// stream: found by ASan under the soak test.)
TEST_F(ServerTest, CancelledStreamsLeaveNoAnswerBehind) {
  auto s = Create("agents: 2 clock { deadline_ms: 60000 }");
  auto a = Join(s.session_id());
  auto b = Join(s.session_id());
  std::vector<std::thread> clients;
  for (int c = 0; c < 4; ++c) {
    clients.emplace_back([&, c] {
      auto channel = grpc::CreateChannel(server_->address(),
                                         grpc::InsecureChannelCredentials());
      auto stub = v1::AgentService::NewStub(channel);
      for (int i = 0; i < 150; ++i) {
        auto ctx = Ctx();
        auto stream = stub->ExperimentStream(ctx.get());
        v1::ExperimentStreamRequest req;
        *req.add_experiments() = Exp(a, 0, 1);
        for (int k = 0; k <= (i + c) % 3; ++k) stream->Write(req);
        if (i % 2 == 0) stream->WritesDone();
        ctx->TryCancel();
        stream->Finish();
      }
    });
  }
  for (auto& t : clients) t.join();
  // A's experiment once more on a stream that stays, then B's: the tick
  // resolves and answers every waiter still there.
  auto ctx = Ctx(30);
  auto stream = agents_->ExperimentStream(ctx.get());
  v1::ExperimentStreamRequest req;
  *req.add_experiments() = Exp(a, 0, 1);
  ASSERT_TRUE(stream->Write(req));
  v1::Result b_result;
  ASSERT_TRUE(Unary(Exp(b, 0, 1), &b_result, 30).ok());
  EXPECT_EQ(b_result.tick(), 0u);
  v1::ExperimentStreamResponse resp;
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_EQ(resp.outcomes_size(), 1);
  ASSERT_TRUE(resp.outcomes(0).has_result())
      << resp.outcomes(0).error().message();
  EXPECT_EQ(resp.outcomes(0).result().tick(), 0u);
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  auto session = server_->registry().Get(s.session_id());
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_EQ((*session)->Info().tick(), 1u);
}

TEST_F(ServerTest, ReconnectWithTokenResumes) {
  auto s = Create("");
  auto a = Join(s.session_id());
  v1::Result first;
  ASSERT_TRUE(Unary(Exp(a, 0, 1), &first).ok());
  // A new connection, the same credentials: the repeat is answered, not
  // applied again, and the agent goes on where it was.
  auto channel = grpc::CreateChannel(server_->address(),
                                     grpc::InsecureChannelCredentials());
  auto stub = v1::AgentService::NewStub(channel);
  v1::ExperimentRequest req;
  *req.mutable_experiment() = Exp(a, 0, 1);
  v1::ExperimentResponse again;
  ASSERT_TRUE(stub->Experiment(Ctx().get(), req, &again).ok());
  EXPECT_EQ(again.result().SerializeAsString(), first.SerializeAsString());
  *req.mutable_experiment() = Exp(a, 1, 2);
  ASSERT_TRUE(stub->Experiment(Ctx().get(), req, &again).ok());
  EXPECT_EQ(again.result().tick(), 1u);
}

TEST_F(ServerTest, EachErrorHasItsCodeAndTheServerStillServes) {
  auto s = Create("tick_limit: 2");
  auto a = Join(s.session_id());
  auto code = [](const grpc::Status& st) { return st.error_code(); };

  auto unknown = Exp(a, 0, 1);
  unknown.set_session_id("s-9999-000000");
  EXPECT_EQ(code(Unary(unknown)), grpc::StatusCode::NOT_FOUND);
  auto empty = Exp(a, 0, 1);
  empty.set_session_id("");
  EXPECT_EQ(code(Unary(empty)), grpc::StatusCode::INVALID_ARGUMENT);
  auto wrong = Exp(a, 0, 1);
  wrong.set_agent_token(std::string(32, '0'));
  EXPECT_EQ(code(Unary(wrong)), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(code(Unary(Exp(a, 0, 1, v1::EXPERIMENT_TYPE_UNSPECIFIED))),
            grpc::StatusCode::INVALID_ARGUMENT);
  ASSERT_TRUE(Unary(Exp(a, 0, 1)).ok());
  ASSERT_TRUE(Unary(Exp(a, 1, 2)).ok());
  auto after = Unary(Exp(a, 2, 3));
  EXPECT_EQ(code(after), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(after.error_message().find("has ended"), std::string::npos);

  // Oversize message: refused by the transport's limit.
  v1::CreateSessionRequest big;
  big.mutable_config()->mutable_maze()->set_text(std::string(100 << 10, '.'));
  v1::CreateSessionResponse resp;
  EXPECT_EQ(code(sessions_->CreateSession(Ctx().get(), big, &resp)),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  // Bad config.
  v1::CreateSessionRequest bad;
  bad.mutable_config()->mutable_maze()->set_text("..\n.x.\n");
  auto st = sessions_->CreateSession(Ctx().get(), bad, &resp);
  EXPECT_EQ(code(st), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("line 2"), std::string::npos);
  // Join unknown session, Leave with a wrong token, close unknown.
  v1::JoinRequest jr;
  jr.set_session_id("s-nope");
  v1::JoinResponse jresp;
  EXPECT_EQ(code(agents_->Join(Ctx().get(), jr, &jresp)),
            grpc::StatusCode::NOT_FOUND);
  v1::LeaveRequest lr;
  lr.set_session_id(s.session_id());
  lr.set_agent_id(a.agent_id());
  lr.set_agent_token("x");
  v1::LeaveResponse lresp;
  EXPECT_EQ(code(agents_->Leave(Ctx().get(), lr, &lresp)),
            grpc::StatusCode::UNAUTHENTICATED);
  v1::CloseSessionRequest cr;
  cr.set_session_id("s-nope");
  v1::CloseSessionResponse cresp;
  EXPECT_EQ(code(sessions_->CloseSession(Ctx().get(), cr, &cresp)),
            grpc::StatusCode::NOT_FOUND);
  // Too many sessions.
  std::vector<std::string> ids;
  grpc::Status last;
  for (int i = 0; i < 90 && last.ok(); ++i) {
    v1::CreateSessionRequest req;
    last = sessions_->CreateSession(Ctx().get(), req, &resp);
    if (last.ok()) ids.push_back(resp.session().session_id());
  }
  EXPECT_EQ(code(last), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(last.error_message().find("max_sessions=80"), std::string::npos);
  for (const auto& id : ids) {
    cr.set_session_id(id);
    ASSERT_TRUE(sessions_->CloseSession(Ctx().get(), cr, &cresp).ok());
  }

  // And the server still serves a fresh session.
  auto s2 = Create("tick_limit: 5");
  auto a2 = Join(s2.session_id());
  EXPECT_EQ(PlayStream(a2, 5).size(), 5u);
}

TEST_F(ServerTest, CloseSessionEndsItsStreams) {
  auto s = Create("agents: 2");
  auto a = Join(s.session_id());
  Join(s.session_id());
  grpc::Status pending;
  std::thread t([&] { pending = Unary(Exp(a, 0, 1)); });
  WaitForPending(s.session_id(), 1);  // it is held for the tick
  v1::CloseSessionRequest cr;
  cr.set_session_id(s.session_id());
  v1::CloseSessionResponse cresp;
  ASSERT_TRUE(sessions_->CloseSession(Ctx().get(), cr, &cresp).ok());
  t.join();
  EXPECT_EQ(pending.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(cresp.session().status(), v1::EPISODE_STATUS_CLOSED);
  // What comes after is told the session has ended.
  grpc::Status after = Unary(Exp(a, 0, 2));
  EXPECT_EQ(after.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(after.error_message().find("has ended (CLOSED"), std::string::npos)
      << after.error_message();
}

TEST_F(ServerTest, ShutdownEndsPendingCallsPromptly) {
  auto s = Create("agents: 2");
  auto a = Join(s.session_id());
  Join(s.session_id());
  grpc::Status pending;
  std::thread t([&] { pending = Unary(Exp(a, 0, 1), nullptr, 30); });
  WaitForPending(s.session_id(), 1);  // it is held for the tick
  const absl::Time start = absl::Now();
  server_->Shutdown(absl::Seconds(2));
  t.join();
  EXPECT_LT(absl::Now() - start, absl::Seconds(3));
  EXPECT_EQ(pending.error_code(), grpc::StatusCode::UNAVAILABLE);
}

// An agent sending back to back when the server shuts down: whatever it
// sends is answered UNAVAILABLE (the code on which agents reconnect),
// never CANCELLED or FAILED_PRECONDITION, and so is its stream. In
// process, the session is closed by Shutdown with experiments before,
// during and after it; a few rounds vary where the shutdown lands.
TEST(ServerShutdown, ABusyAgentIsAnsweredUnavailable) {
  for (int round = 0; round < 5; ++round) {
    ServerConfig config;
    config.listen = "127.0.0.1:0";
    auto server = Server::Start(config);
    ASSERT_TRUE(server.ok()) << server.status();
    auto channel = grpc::CreateChannel((*server)->address(),
                                       grpc::InsecureChannelCredentials());
    auto agents = v1::AgentService::NewStub(channel);
    v1::SessionConfig c;
    c.set_tick_limit(10'000'000);
    auto session = (*server)->registry().Create(c);
    ASSERT_TRUE(session.ok()) << session.status();
    v1::JoinRequest jr;
    jr.set_session_id((*session)->id());
    v1::JoinResponse j;
    ASSERT_TRUE(agents->Join(Ctx().get(), jr, &j).ok());

    std::atomic<uint64_t> played{0};
    std::vector<grpc::StatusCode> errors;
    std::thread agent([&] {
      auto ctx = Ctx(30);
      auto stream = agents->ExperimentStream(ctx.get());
      for (uint64_t t = 0;; ++t) {
        v1::ExperimentStreamRequest req;
        *req.add_experiments() =
            Exp(j, t, t + 1, v1::EXPERIMENT_TYPE_TURN_LEFT);
        v1::ExperimentStreamResponse resp;
        if (!stream->Write(req) || !stream->Read(&resp)) break;
        if (resp.outcomes(0).has_error()) {
          errors.push_back(
              static_cast<grpc::StatusCode>(resp.outcomes(0).error().code()));
        } else {
          played = t + 1;
        }
      }
      errors.push_back(stream->Finish().error_code());
    });
    const absl::Time until = absl::Now() + absl::Seconds(30);
    while (played < 10u * (round + 1) && absl::Now() < until) {
      absl::SleepFor(absl::Milliseconds(1));
    }
    const uint64_t before = played;
    (*server)->Shutdown(absl::Seconds(5));
    agent.join();
    ASSERT_GE(before, 10u * (round + 1));
    ASSERT_FALSE(errors.empty());
    for (grpc::StatusCode code : errors) {
      EXPECT_EQ(code, grpc::StatusCode::UNAVAILABLE)
          << "round " << round << ", after " << played << " ticks";
    }
    // The session closed by the shutdown answers UNAVAILABLE, in process
    // too.
    std::optional<absl::Status> late;
    (*session)->Submit(
        Exp(j, played, played + 1),
        [&](absl::StatusOr<const v1::Result*> r) { late = r.status(); });
    ASSERT_TRUE(late.has_value());
    EXPECT_EQ(late->code(), absl::StatusCode::kUnavailable) << *late;
    v1::JoinRequest again;
    again.set_session_id((*session)->id());
    EXPECT_EQ((*session)->Join(again).status().code(),
              absl::StatusCode::kUnavailable);
  }
}

TEST(ServerStart, BadListenAddressesAreRefused) {
  ServerConfig c;
  c.listen = "127.0.0.1";
  EXPECT_EQ(Server::Start(c).status().code(),
            absl::StatusCode::kInvalidArgument);
  c.listen = "127.0.0.1:99999";
  EXPECT_EQ(Server::Start(c).status().code(),
            absl::StatusCode::kInvalidArgument);
  c.listen = "127.0.0.1:0";
  auto first = Server::Start(c);
  ASSERT_TRUE(first.ok());
  c.listen = (*first)->address();  // taken
  auto second = Server::Start(c);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
}

// A third party computes a keyframe's state hash from the table in
// docs/determinism.md (tests/server/keyframe_hash.py, from the keyframe as
// protobuf JSON) and gets the server's, for an enactive body whose
// score.reward is 0 while the hash covers its reward_sum.
TEST_F(ServerTest, AKeyframesHashFollowsTheDocsForBothKindsOfBody) {
  const v1::SessionInfo info = Create("agents: 2 tick_limit: 1000");
  const v1::JoinResponse enactive = Join(info.session_id());
  const v1::JoinResponse scoped = Join(info.session_id(), 3);
  auto ctx = Ctx(30);
  auto stream = agents_->ExperimentStream(ctx.get());
  for (uint64_t t = 0; t < 60; ++t) {
    const auto type =
        t % 5 == 4 ? v1::EXPERIMENT_TYPE_TURN_LEFT : v1::EXPERIMENT_TYPE_STEP;
    v1::ExperimentStreamRequest req;
    *req.add_experiments() = Exp(enactive, t, t + 1, type);
    *req.add_experiments() = Exp(scoped, t, t + 1, type);
    v1::ExperimentStreamResponse resp;
    ASSERT_TRUE(stream->Write(req) && stream->Read(&resp));
    ASSERT_EQ(resp.outcomes_size(), 2);
    ASSERT_FALSE(resp.outcomes(0).has_error() || resp.outcomes(1).has_error());
  }
  stream->WritesDone();
  ASSERT_TRUE(stream->Finish().ok());

  auto watch = Ctx();
  v1::StreamTicksRequest req;
  req.set_session_id(info.session_id());
  auto reader = sessions_->StreamTicks(watch.get(), req);
  v1::StreamTicksResponse first;
  ASSERT_TRUE(reader->Read(&first) && first.has_keyframe());
  watch->TryCancel();
  const v1::Keyframe& kf = first.keyframe();
  ASSERT_EQ(kf.bodies_size(), 2);
  EXPECT_EQ(kf.bodies(0).score().reward(), 0);
  EXPECT_NE(kf.bodies(0).reward_sum(), 0) << "the enactive body has stepped";
  EXPECT_EQ(kf.bodies(1).score().reward(), kf.bodies(1).reward_sum());

  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(kf, &json).ok());
  const std::string path =
      absl::StrCat(::testing::TempDir(), "/keyframe_", getpid(), ".json");
  std::ofstream(path) << json;
  FILE* py =
      popen(absl::StrCat("/usr/bin/python3 ",
                         UMWELT_TEST_SOURCE("tests/server/keyframe_hash.py"),
                         " ", path, " 2>&1")
                .c_str(),
            "r");
  ASSERT_NE(py, nullptr);
  char line[256] = {};
  std::string out;
  while (fgets(line, sizeof line, py) != nullptr) out += line;
  EXPECT_EQ(pclose(py), 0) << out;
  std::remove(path.c_str());
  const std::string want = absl::StrFormat("%016x", kf.state_hash());
  EXPECT_EQ(out, want + "\n" + want + "\n");
}

// The binary: first line names the port, SIGTERM exits 0 promptly.
TEST(ServerBinary, PrintsPortAndStopsOnSigterm) {
  int out[2];
  ASSERT_EQ(pipe2(out, O_CLOEXEC), 0);
  const pid_t pid = test_child::Spawn(
      {UMWELT_SERVER_PATH, "--listen", "127.0.0.1:0", "--log-level", "warn"},
      {.out = out[1]});
  ASSERT_GE(pid, 0);
  close(out[1]);
  FILE* f = fdopen(out[0], "r");
  char line[256] = {0};
  ASSERT_NE(fgets(line, sizeof line, f), nullptr);
  std::string first(line);
  EXPECT_EQ(first.rfind("listening on 127.0.0.1:", 0), 0u) << first;
  const std::string address = first.substr(13, first.size() - 14);
  auto channel =
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::ServerService::NewStub(channel);
  v1::GetServerInfoResponse resp;
  EXPECT_TRUE(stub->GetServerInfo(Ctx().get(), {}, &resp).ok());
  const auto start = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  fclose(f);
}

// --parent-pid: the server ends (as on SIGTERM) when the process that
// started it ends, here killed with SIGKILL.
TEST(ServerBinary, EndsWithTheProcessThatStartedIt) {
  // The server, orphaned, becomes this process's child to reap.
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  int out[2];
  ASSERT_EQ(pipe2(out, O_CLOEXEC), 0);
  const pid_t shell = test_child::Spawn(
      {"/bin/sh", "-c",
       "\"$0\" --listen 127.0.0.1:0 --no-record --log-level warn "
       "--parent-pid $$ >/dev/null & echo $!; exec sleep 60",
       UMWELT_SERVER_PATH},
      {.out = out[1]});
  ASSERT_GT(shell, 0);
  close(out[1]);
  FILE* f = fdopen(out[0], "r");
  char line[64] = {0};
  ASSERT_NE(fgets(line, sizeof line, f), nullptr);
  fclose(f);
  const pid_t server = static_cast<pid_t>(std::atoi(line));
  ASSERT_GT(server, 0) << line;
  kill(shell, SIGKILL);
  waitpid(shell, nullptr, 0);
  int status = 0;
  const absl::Time until = absl::Now() + absl::Seconds(20);
  pid_t got = 0;
  while ((got = waitpid(server, &status, WNOHANG)) == 0 &&
         absl::Now() < until) {
    absl::SleepFor(absl::Milliseconds(10));
  }
  if (got != server) kill(server, SIGKILL);
  ASSERT_EQ(got, server) << "the server outlived its parent by 20 s";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

}  // namespace
}  // namespace umwelt::service
