// Stopping umwelt-server: the drain on SIGTERM (health NOT_SERVING, running
// sessions go on for --drain-timeout), and what the agents of the sessions
// it then closes are told: UNAVAILABLE for every call, pending or just
// arriving, unary or streamed, on any connection (docs/operations.md).
#include <signal.h>

#include <atomic>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "client/connection.h"
#include "gmock/gmock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/paths.h"
#include "tests/remote/support.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::remote_test {
namespace {

using ::testing::HasSubstr;

TEST(Drain, SigtermTurnsHealthNotServingWhileRunningSessionsGoOn) {
  ServerProcess server({"--listen", "127.0.0.1:0", "--drain-timeout", "20",
                        "--log-level", "warn", "--no-record"});
  ASSERT_FALSE(server.address().empty());
  auto channel = OwnChannel(server.address());
  auto health = grpc::health::v1::Health::NewStub(channel);
  auto sessions = v1::SessionService::NewStub(channel);
  auto agents = v1::AgentService::NewStub(channel);
  auto serving = [&] {
    grpc::health::v1::HealthCheckResponse resp;
    grpc::Status s = health->Check(Ctx().get(), {}, &resp);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return resp.status();
  };
  EXPECT_EQ(serving(), grpc::health::v1::HealthCheckResponse::SERVING);

  v1::CreateSessionRequest create;
  create.mutable_config()->set_tick_limit(1000);
  v1::CreateSessionResponse created;
  ASSERT_TRUE(sessions->CreateSession(Ctx().get(), create, &created).ok());
  v1::JoinRequest join;
  join.set_session_id(created.session().session_id());
  v1::JoinResponse j;
  ASSERT_TRUE(agents->Join(Ctx().get(), join, &j).ok());

  server.Signal(SIGTERM);
  // NOT_SERVING first, and it holds while the session runs on.
  const absl::Time until = absl::Now() + absl::Seconds(5);
  while (serving() != grpc::health::v1::HealthCheckResponse::NOT_SERVING &&
         absl::Now() < until) {
    absl::SleepFor(absl::Milliseconds(10));
  }
  for (uint64_t tick = 0; tick < 20; ++tick) {
    EXPECT_EQ(serving(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
    v1::ExperimentRequest req;
    *req.mutable_experiment() = Step(j, tick);
    v1::ExperimentResponse resp;
    grpc::Status s = agents->Experiment(Ctx().get(), req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    absl::SleepFor(absl::Milliseconds(20));
  }
  grpc::Status refused = sessions->CreateSession(Ctx().get(), create, &created);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_THAT(refused.error_message(), HasSubstr("draining"));
  EXPECT_EQ(server.WaitExit(absl::Milliseconds(100)), -1);  // still running

  // Once its last session ends the server stops at once.
  v1::CloseSessionRequest close;
  close.set_session_id(j.session_id());
  v1::CloseSessionResponse closed;
  ASSERT_TRUE(sessions->CloseSession(Ctx().get(), close, &closed).ok());
  EXPECT_EQ(server.WaitExit(absl::Seconds(5)), 0);
}

// The drain runs out while a session still runs: the server stops after
// --drain-timeout; an agent sending experiments back to back on its stream
// is answered UNAVAILABLE (never CANCELLED, never FAILED_PRECONDITION), and
// a watcher is told the server is stopping.
TEST(Drain, TheTimeoutRunsOutAndTheBusyAgentAndWatcherAreToldWhy) {
  ServerProcess server({"--listen", "127.0.0.1:0", "--drain-timeout", "2",
                        "--max-experiments-per-second", "0", "--log-level",
                        "warn", "--no-record"});
  ASSERT_FALSE(server.address().empty());
  auto channel = OwnChannel(server.address());
  auto sessions = v1::SessionService::NewStub(channel);
  auto agents = v1::AgentService::NewStub(channel);
  v1::CreateSessionRequest create;
  create.mutable_config()->set_tick_limit(10'000'000);
  v1::CreateSessionResponse created;
  ASSERT_TRUE(sessions->CreateSession(Ctx().get(), create, &created).ok());
  v1::JoinRequest join;
  join.set_session_id(created.session().session_id());
  v1::JoinResponse j;
  ASSERT_TRUE(agents->Join(Ctx().get(), join, &j).ok());

  std::promise<v1::StreamEnd> watcher_end;
  std::thread watcher([&] {
    grpc::ClientContext ctx;
    client::SetDeadline(&ctx, absl::Seconds(60));
    v1::StreamTicksRequest req;
    req.set_session_id(j.session_id());
    auto stream = sessions->StreamTicks(&ctx, req);
    v1::StreamTicksResponse msg;
    v1::StreamEnd end;
    while (stream->Read(&msg)) {
      if (msg.has_end()) end = msg.end();
    }
    EXPECT_TRUE(stream->Finish().ok());
    watcher_end.set_value(end);
  });

  std::atomic<uint64_t> ticks{0};
  std::vector<grpc::StatusCode> errors;  // every error the agent saw
  std::thread agent([&] {
    grpc::ClientContext ctx;
    client::SetDeadline(&ctx, absl::Seconds(60));
    auto stream = agents->ExperimentStream(&ctx);
    for (uint64_t tick = 0;; ++tick) {
      v1::ExperimentStreamRequest req;
      *req.add_experiments() = Step(j, tick);
      v1::ExperimentStreamResponse resp;
      if (!stream->Write(req) || !stream->Read(&resp)) break;
      if (resp.outcomes(0).has_error()) {
        errors.push_back(
            static_cast<grpc::StatusCode>(resp.outcomes(0).error().code()));
      } else {
        ticks = tick + 1;
      }
    }
    errors.push_back(stream->Finish().error_code());
  });

  // Signal once the agent plays; the session outlives the drain.
  const absl::Time playing_by = absl::Now() + absl::Seconds(30);
  while (ticks < 20 && absl::Now() < playing_by) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  ASSERT_GE(ticks.load(), 20u);
  const absl::Time signalled = absl::Now();
  server.Signal(SIGTERM);
  EXPECT_EQ(server.WaitExit(absl::Seconds(20)), 0);
  EXPECT_GE(absl::Now() - signalled, absl::Seconds(2));  // the whole drain
  agent.join();
  watcher.join();
  ASSERT_FALSE(errors.empty());
  for (grpc::StatusCode code : errors) {
    EXPECT_EQ(code, grpc::StatusCode::UNAVAILABLE)
        << "the agent saw code " << code << " after " << ticks << " ticks";
  }
  const v1::StreamEnd end = watcher_end.get_future().get();
  EXPECT_EQ(end.reason(), v1::StreamEnd::REASON_SERVER_STOPPING)
      << end.ShortDebugString();
}

TEST(Drain, ServerFlagsAreChecked) {
  std::string out;
  EXPECT_EQ(Shell(std::string(UMWELT_SERVER_PATH) +
                      " --listen 0.0.0.0:0 --log-level off --no-record",
                  &out),
            1);
  EXPECT_THAT(out, HasSubstr("--insecure-listen"));
  TempDir dir;
  // TLS off loopback without an admin token: refused unless --open-admin.
  Pki pki;
  const std::string tls = " --tls-cert " + pki.file("server.crt") +
                          " --tls-key " + pki.file("server.key");
  EXPECT_EQ(Shell(std::string(UMWELT_SERVER_PATH) +
                      " --listen 0.0.0.0:0 --log-level off --no-record" + tls,
                  &out),
            1);
  EXPECT_THAT(out, HasSubstr("--open-admin"));
  EXPECT_EQ(Shell(std::string(UMWELT_SERVER_PATH) + " --admin-token-file " +
                      dir.Write("short", "abc"),
                  &out),
            2);
  EXPECT_THAT(out, HasSubstr("at least 16"));
  EXPECT_NE(Shell(std::string(UMWELT_SERVER_PATH) + " --tls-cert " +
                      dir.Write("c.pem", "x"),
                  &out),
            0);
  EXPECT_THAT(out, HasSubstr("--tls-key"));
}

// Every error one agent saw, and the ticks it played.
struct AgentLog {
  uint64_t ticks = 0;
  std::vector<std::string> errors;  // "CODE: message"
  bool unavailable_only() const {
    for (const auto& e : errors) {
      if (e.rfind("UNAVAILABLE:", 0) != 0) return false;
    }
    return true;
  }
};

std::string Describe(const grpc::Status& s) {
  return absl::StrCat(s.error_code() == grpc::StatusCode::UNAVAILABLE
                          ? "UNAVAILABLE"
                          : absl::StrCat("code ", s.error_code()),
                      ": ", s.error_message());
}

// How an agent told UNAVAILABLE goes on, as docs/agents.md asks: it
// resends the same (tick, seq) after a backoff that starts at 100 ms and
// doubles. It stops once the server process has exited and a call after
// that has failed too.
class BusyAgent {
 public:
  BusyAgent(const std::string& address, const v1::JoinResponse& join,
            bool streamed, const std::atomic<bool>* exited)
      : address_(address), join_(join), streamed_(streamed), exited_(exited) {}

  AgentLog Play() {
    absl::Duration backoff = absl::Milliseconds(100);
    uint64_t tick = 0;
    while (true) {
      const bool after_exit = exited_->load();
      grpc::Status s = streamed_ ? Streamed(&tick) : Unary(&tick);
      log_.ticks = tick;
      log_.errors.push_back(Describe(s));
      if (s.error_code() != grpc::StatusCode::UNAVAILABLE || after_exit ||
          log_.errors.size() > 12) {
        return log_;
      }
      absl::SleepFor(backoff);
      backoff *= 2;
    }
  }

 private:
  // Unary Experiment calls back to back, each on a new channel after an
  // error (a reconnection); the first error.
  grpc::Status Unary(uint64_t* tick) {
    auto agents = v1::AgentService::NewStub(OwnChannel(address_));
    while (true) {
      v1::ExperimentRequest req;
      *req.mutable_experiment() = Step(join_, *tick);
      v1::ExperimentResponse resp;
      grpc::Status s = agents->Experiment(Ctx().get(), req, &resp);
      if (!s.ok()) return s;
      ++*tick;
    }
  }

  // One ExperimentStream, an experiment per request back to back; the
  // first error, of an outcome or of the stream.
  grpc::Status Streamed(uint64_t* tick) {
    auto agents = v1::AgentService::NewStub(OwnChannel(address_));
    auto ctx = Ctx();
    auto stream = agents->ExperimentStream(ctx.get());
    while (true) {
      v1::ExperimentStreamRequest req;
      *req.add_experiments() = Step(join_, *tick);
      v1::ExperimentStreamResponse resp;
      if (!stream->Write(req) || !stream->Read(&resp)) break;
      if (resp.outcomes(0).has_error()) {
        const v1::ExperimentError& e = resp.outcomes(0).error();
        ctx->TryCancel();
        (void)stream->Finish();
        return grpc::Status(static_cast<grpc::StatusCode>(e.code()),
                            e.message());
      }
      ++*tick;
    }
    return stream->Finish();
  }

  const std::string address_;
  const v1::JoinResponse join_;
  const bool streamed_;
  const std::atomic<bool>* const exited_;
  AgentLog log_;
};

// Four busy agents, each on a connection of its own, in one lockstep
// session that outlives the drain; SIGTERM. Three rounds, unary calls and
// streams: every error any agent sees, from the first to the one after the
// server has gone, is UNAVAILABLE.
void ShutdownTellsBusyAgentsUnavailable(bool streamed) {
  for (int round = 0; round < 3; ++round) {
    SCOPED_TRACE(
        absl::StrCat(streamed ? "streamed" : "unary", ", round ", round));
    ServerProcess server({"--listen", "127.0.0.1:0", "--drain-timeout", "1",
                          "--max-experiments-per-second", "0", "--log-level",
                          "warn", "--no-record"});
    ASSERT_FALSE(server.address().empty());
    auto sessions = v1::SessionService::NewStub(OwnChannel(server.address()));
    v1::CreateSessionRequest create;
    create.mutable_config()->set_tick_limit(10'000'000);
    create.mutable_config()->set_agents(4);
    v1::CreateSessionResponse created;
    ASSERT_TRUE(sessions->CreateSession(Ctx().get(), create, &created).ok());
    std::atomic<bool> exited{false};
    std::vector<std::future<AgentLog>> logs;
    for (int a = 0; a < 4; ++a) {
      auto agents = v1::AgentService::NewStub(OwnChannel(server.address()));
      v1::JoinRequest join;
      join.set_session_id(created.session().session_id());
      v1::JoinResponse j;
      ASSERT_TRUE(agents->Join(Ctx().get(), join, &j).ok());
      logs.push_back(std::async(std::launch::async, [&, j] {
        return BusyAgent(server.address(), j, streamed, &exited).Play();
      }));
    }
    absl::SleepFor(absl::Milliseconds(300));  // all four play
    server.Signal(SIGTERM);
    EXPECT_EQ(server.WaitExit(absl::Seconds(20)), 0);
    exited = true;
    for (auto& f : logs) {
      const AgentLog log = f.get();
      EXPECT_GT(log.ticks, 10u);
      EXPECT_TRUE(log.unavailable_only())
          << "after " << log.ticks << " ticks, the agent saw:\n"
          << absl::StrJoin(log.errors, "\n");
    }
  }
}

TEST(Drain, ShutdownTellsBusyUnaryAgentsUnavailable) {
  ShutdownTellsBusyAgentsUnavailable(/*streamed=*/false);
}

TEST(Drain, ShutdownTellsBusyStreamingAgentsUnavailable) {
  ShutdownTellsBusyAgentsUnavailable(/*streamed=*/true);
}

}  // namespace
}  // namespace umwelt::remote_test
