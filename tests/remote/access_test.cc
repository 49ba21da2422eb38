// Access control over gRPC: the admin token of CreateSession and
// CloseSession, agent tokens for experiments and Leave, watch tokens of
// protected sessions. Each refusal has the right status code, and the
// session is unchanged afterwards.
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "client/connection.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/service/gate.h"
#include "tests/paths.h"
#include "tests/remote/support.h"
#include "umwelt/v1/recording.grpc.pb.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::remote_test {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kAdmin[] = "0123456789abcdef0123456789abcdef";

class AccessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.admin_token = kAdmin;
    server_ = Start(config);
    ASSERT_NE(server_, nullptr);
    auto channel = grpc::CreateChannel(server_->address(),
                                       grpc::InsecureChannelCredentials());
    sessions_ = v1::SessionService::NewStub(channel);
    agents_ = v1::AgentService::NewStub(channel);
  }

  // A context with a deadline and, unless empty, "authorization: Bearer
  // token".
  static std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token) {
    auto ctx = std::make_unique<grpc::ClientContext>();
    client::SetDeadline(ctx.get(), absl::Seconds(10));
    if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
    return ctx;
  }

  grpc::Status Create(const std::string& token, v1::CreateSessionResponse* r,
                      v1::WatchAccess watch = v1::WATCH_ACCESS_PUBLIC) {
    v1::CreateSessionRequest req;
    req.mutable_config()->set_agents(2);
    req.mutable_config()->set_tick_limit(50);
    req.mutable_config()->set_watch_access(watch);
    return sessions_->CreateSession(Ctx(token).get(), req, r);
  }

  grpc::Status Close(const std::string& token, const std::string& id) {
    v1::CloseSessionRequest req;
    req.set_session_id(id);
    v1::CloseSessionResponse resp;
    return sessions_->CloseSession(Ctx(token).get(), req, &resp);
  }

  v1::SessionInfo Info(const std::string& id) {
    v1::GetSessionRequest req;
    req.set_session_id(id);
    v1::GetSessionResponse resp;
    EXPECT_TRUE(sessions_->GetSession(Ctx("").get(), req, &resp).ok());
    return resp.session();
  }

  v1::JoinResponse Join(const std::string& id) {
    v1::JoinRequest req;
    req.set_session_id(id);
    v1::JoinResponse resp;
    EXPECT_TRUE(agents_->Join(Ctx("").get(), req, &resp).ok());
    return resp;
  }

  // The first message of StreamTicks with `token`, or its status.
  grpc::Status Watch(const std::string& id, const std::string& token,
                     v1::StreamTicksResponse* first) {
    auto ctx = Ctx(token);
    v1::StreamTicksRequest req;
    req.set_session_id(id);
    auto reader = sessions_->StreamTicks(ctx.get(), req);
    if (reader->Read(first)) {
      ctx->TryCancel();
      v1::StreamTicksResponse rest;
      while (reader->Read(&rest)) {
      }
      static_cast<void>(reader->Finish());
      return grpc::Status::OK;
    }
    return reader->Finish();
  }

  std::unique_ptr<service::Server> server_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
};

TEST_F(AccessTest, CreateSessionNeedsTheAdminToken) {
  v1::CreateSessionResponse r;
  grpc::Status none = Create("", &r);
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(none.error_message(), HasSubstr("CreateSession needs"));
  EXPECT_THAT(none.error_message(), HasSubstr("authorization: Bearer"));
  grpc::Status wrong = Create("fedcba9876543210fedcba9876543210", &r);
  EXPECT_EQ(wrong.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  // A refusal never echoes the token it got or the one it wanted.
  EXPECT_THAT(wrong.error_message(), Not(HasSubstr("fedcba")));
  EXPECT_THAT(wrong.error_message(), Not(HasSubstr(kAdmin)));
  EXPECT_TRUE(server_->registry().List().empty());
  ASSERT_TRUE(Create(kAdmin, &r).ok());
  EXPECT_EQ(server_->registry().List().size(), 1u);
  EXPECT_TRUE(r.watch_token().empty());  // a public session
}

TEST_F(AccessTest, ForkSessionNeedsTheAdminToken) {
  auto recordings = v1::RecordingService::NewStub(grpc::CreateChannel(
      server_->address(), grpc::InsecureChannelCredentials()));
  v1::ForkSessionRequest req;    // empty: refused for its content only after
  v1::ForkSessionResponse resp;  // the token check
  EXPECT_EQ(recordings->ForkSession(Ctx("").get(), req, &resp).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(recordings
                ->ForkSession(Ctx("0123456789abcdef0123456789abcdee").get(),
                              req, &resp)
                .error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  const grpc::Status admitted =
      recordings->ForkSession(Ctx(kAdmin).get(), req, &resp);
  EXPECT_NE(admitted.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(admitted.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(server_->registry().List().empty());
}

TEST_F(AccessTest, CloseSessionNeedsTheAdminTokenAndRefusalsChangeNothing) {
  v1::CreateSessionResponse r;
  ASSERT_TRUE(Create(kAdmin, &r).ok());
  const std::string id = r.session().session_id();
  const v1::JoinResponse a = Join(id);
  EXPECT_EQ(Close("", id).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Close("x" + std::string(kAdmin).substr(1), id).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  // An agent token is not the admin token.
  EXPECT_EQ(Close(a.agent_token(), id).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Info(id).status(), v1::EPISODE_STATUS_WAITING);
  ASSERT_TRUE(Close(kAdmin, id).ok());
  EXPECT_EQ(Info(id).status(), v1::EPISODE_STATUS_CLOSED);
}

TEST_F(AccessTest, AgentTokensAreCheckedForExperimentsAndLeave) {
  v1::CreateSessionResponse r;
  ASSERT_TRUE(Create(kAdmin, &r).ok());
  const std::string id = r.session().session_id();
  const v1::JoinResponse a = Join(id), b = Join(id);
  ASSERT_EQ(Info(id).status(), v1::EPISODE_STATUS_RUNNING);
  // Tokens are 128 random bits, 32 hex digits, and differ.
  EXPECT_EQ(a.agent_token().size(), 32u);
  EXPECT_NE(a.agent_token(), b.agent_token());

  auto experiment = [&](const std::string& token) {
    v1::ExperimentRequest req;
    auto* e = req.mutable_experiment();
    e->set_session_id(id);
    e->set_agent_id(a.agent_id());
    e->set_agent_token(token);
    e->set_tick(0);
    e->set_seq(1);
    e->set_experiment(v1::EXPERIMENT_TYPE_STEP);
    v1::ExperimentResponse resp;
    return agents_->Experiment(Ctx("").get(), req, &resp);
  };
  auto leave = [&](const std::string& token) {
    v1::LeaveRequest req;
    req.set_session_id(id);
    req.set_agent_id(a.agent_id());
    req.set_agent_token(token);
    v1::LeaveResponse resp;
    return agents_->Leave(Ctx("").get(), req, &resp);
  };
  for (const std::string& token :
       {std::string(), std::string("00000000000000000000000000000000"),
        b.agent_token(), std::string(kAdmin)}) {
    grpc::Status e = experiment(token);
    EXPECT_EQ(e.error_code(), grpc::StatusCode::UNAUTHENTICATED) << token;
    grpc::Status l = leave(token);
    EXPECT_EQ(l.error_code(), grpc::StatusCode::UNAUTHENTICATED) << token;
    EXPECT_THAT(l.error_message(), Not(HasSubstr(b.agent_token())));
  }
  // Nothing changed: the tick is still open, agent-1 is still in, and no
  // experiment of it is pending (b's experiment alone resolves nothing).
  v1::SessionInfo info = Info(id);
  EXPECT_EQ(info.tick(), 0u);
  ASSERT_EQ(info.agents_size(), 2);
  EXPECT_TRUE(info.agents(0).active());
  EXPECT_TRUE(leave(a.agent_token()).ok());
  EXPECT_FALSE(Info(id).agents(0).active());
}

TEST_F(AccessTest, ProtectedSessionsNeedTheWatchToken) {
  v1::CreateSessionResponse r;
  ASSERT_TRUE(Create(kAdmin, &r, v1::WATCH_ACCESS_TOKEN).ok());
  const std::string id = r.session().session_id();
  ASSERT_EQ(r.watch_token().size(), 32u);
  EXPECT_EQ(r.session().config().watch_access(), v1::WATCH_ACCESS_TOKEN);
  // GetSession never shows it.
  EXPECT_THAT(Info(id).DebugString(), Not(HasSubstr(r.watch_token())));

  v1::StreamTicksResponse first;
  grpc::Status none = Watch(id, "", &first);
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(none.error_message(), HasSubstr("watch token"));
  EXPECT_EQ(Watch(id, "0123456789abcdef0123456789abcdee", &first).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Info(id).watchers(), 0u);
  ASSERT_TRUE(Watch(id, r.watch_token(), &first).ok());
  EXPECT_TRUE(first.has_keyframe());
  ASSERT_TRUE(Watch(id, kAdmin, &first).ok());  // the admin may watch too
  EXPECT_TRUE(first.has_keyframe());

  // A public session needs nothing.
  v1::CreateSessionResponse open;
  ASSERT_TRUE(Create(kAdmin, &open).ok());
  EXPECT_EQ(open.session().config().watch_access(), v1::WATCH_ACCESS_PUBLIC);
  EXPECT_TRUE(Watch(open.session().session_id(), "", &first).ok());
}

// A session watched by token keeps its protection in its recording: only
// the admin token reads it (the watch token is not in the file).
TEST(RecordingAccess, RecordingsOfProtectedSessionsNeedTheAdminToken) {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.admin_token = kAdmin;
  config.record.dir =
      absl::StrCat(::testing::TempDir(), "/access_recordings_",
                   ::testing::UnitTest::GetInstance()->random_seed());
  auto server = Start(config);
  ASSERT_NE(server, nullptr);
  auto channel = grpc::CreateChannel(server->address(),
                                     grpc::InsecureChannelCredentials());
  auto sessions = v1::SessionService::NewStub(channel);
  auto recordings = v1::RecordingService::NewStub(channel);
  auto ctx = [](const std::string& token) {
    auto c = std::make_unique<grpc::ClientContext>();
    client::SetDeadline(c.get(), absl::Seconds(10));
    if (!token.empty()) c->AddMetadata("authorization", "Bearer " + token);
    return c;
  };
  std::string protected_id, public_id, watch_token;
  for (auto access : {v1::WATCH_ACCESS_TOKEN, v1::WATCH_ACCESS_PUBLIC}) {
    v1::CreateSessionRequest req;
    req.mutable_config()->set_watch_access(access);
    v1::CreateSessionResponse resp;
    ASSERT_TRUE(sessions->CreateSession(ctx(kAdmin).get(), req, &resp).ok());
    v1::CloseSessionRequest close;
    close.set_session_id(resp.session().session_id());
    v1::CloseSessionResponse closed;
    ASSERT_TRUE(sessions->CloseSession(ctx(kAdmin).get(), close, &closed).ok());
    if (access == v1::WATCH_ACCESS_TOKEN) {
      protected_id = resp.session().session_id();
      watch_token = resp.watch_token();
    } else {
      public_id = resp.session().session_id();
    }
  }
  auto first = [&](const std::string& id, const std::string& token) {
    auto c = ctx(token);
    v1::StreamRecordingRequest req;
    req.set_name(id + ".umwrec");
    auto reader = recordings->StreamRecording(c.get(), req);
    v1::StreamRecordingResponse msg;
    while (reader->Read(&msg)) {
    }
    return reader->Finish();
  };
  // The recorder writes on its own thread: wait until both headers read.
  for (int i = 0; i < 400; ++i) {
    v1::ListRecordingsResponse list;
    ASSERT_TRUE(
        recordings
            ->ListRecordings(ctx("").get(), v1::ListRecordingsRequest(), &list)
            .ok());
    int readable = 0;
    for (const auto& r : list.recordings()) {
      readable += !r.session_id().empty() && r.error().empty() ? 1 : 0;
    }
    if (readable == 2) break;
    absl::SleepFor(absl::Milliseconds(25));
  }
  EXPECT_TRUE(first(public_id, "").ok());
  const grpc::Status none = first(protected_id, "");
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(none.error_message(), HasSubstr("admin token only"));
  EXPECT_EQ(first(protected_id, watch_token).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(first(protected_id, kAdmin).ok());
  server->Shutdown(absl::Seconds(1));
}

TEST(Tokens, RandomAndComparedWhole) {
  const std::string a = service::RandomToken(), b = service::RandomToken();
  EXPECT_EQ(a.size(), 32u);  // 128 bits
  EXPECT_NE(a, b);
  EXPECT_TRUE(service::SecretEquals(a, a));
  EXPECT_FALSE(service::SecretEquals(a, b));
  EXPECT_FALSE(service::SecretEquals(a, a.substr(0, 31)));
  EXPECT_FALSE(service::SecretEquals(a, ""));
  // One differing byte anywhere, in the words or in a tail shorter than a
  // word, is found.
  for (const size_t size : {size_t{32}, size_t{37}, size_t{5}}) {
    const std::string s = (a + b).substr(0, size);
    for (size_t i = 0; i < size; ++i) {
      std::string t = s;
      t[i] ^= 0x40;
      EXPECT_FALSE(service::SecretEquals(s, t)) << size << " " << i;
    }
    EXPECT_TRUE(service::SecretEquals(s, std::string(s)));
  }
}

TEST(Tokens, AdminTokenFileIsChecked) {
  TempDir dir;
  EXPECT_EQ(
      *service::ReadAdminToken(dir.Write("ok", std::string(kAdmin) + "\n")),
      kAdmin);
  auto short_token = service::ReadAdminToken(dir.Write("short", "secret\n"));
  ASSERT_FALSE(short_token.ok());
  EXPECT_THAT(std::string(short_token.status().message()),
              HasSubstr("at least 16"));
  auto spaced = service::ReadAdminToken(
      dir.Write("spaced", "0123456789 abcdef0123456789"));
  EXPECT_FALSE(spaced.ok());
  auto missing = service::ReadAdminToken(dir.file("missing"));
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(std::string(missing.status().message()),
              HasSubstr("--admin-token-file " + dir.file("missing")));
}

// The CLI end to end: --admin-token-file, --watch-token-out and
// --watch-token-file.
TEST_F(AccessTest, CliCarriesTheTokens) {
  TempDir dir;
  const std::string admin = dir.Write("admin.token", std::string(kAdmin));
  const std::string cli =
      std::string(UMWELT_CLI_PATH) + " --server " + server_->address();
  std::string out;
  EXPECT_EQ(Shell(cli + " session create", &out), 1) << out;
  EXPECT_THAT(out, HasSubstr("UNAUTHENTICATED"));
  const std::string watch = dir.file("watch.token");
  ASSERT_EQ(Shell(cli + " --admin-token-file " + admin +
                      " session create --ticks 5 --watch-token-out " + watch,
                  &out),
            0)
      << out;
  const std::string id = out.substr(0, out.find('\n'));
  EXPECT_EQ(Shell(cli + " watch " + id + " --once", &out), 1) << out;
  EXPECT_THAT(out, HasSubstr("watch token"));
  EXPECT_EQ(
      Shell(cli + " --watch-token-file " + watch + " watch " + id + " --once",
            &out),
      0)
      << out;
  EXPECT_EQ(Shell(cli + " session close " + id, &out), 1) << out;
  EXPECT_EQ(Shell(cli + " --admin-token-file " + admin + " session close " + id,
                  &out),
            0)
      << out;
}

}  // namespace
}  // namespace umwelt::remote_test
