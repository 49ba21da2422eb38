#include "client/connection.h"

#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"

namespace umwelt::client {
namespace {

using ::testing::HasSubstr;

v1::GetServerInfoResponse Info(const std::string& protocol, uint32_t revision) {
  v1::GetServerInfoResponse info;
  info.set_server_version("9.9.9");
  info.set_protocol(protocol);
  info.set_protocol_revision(revision);
  return info;
}

TEST(CheckServerInfo, AcceptsThisProtocolAtThisRevisionOrNewer) {
  EXPECT_TRUE(
      CheckServerInfo(Info("umwelt.v1", kProtocolRevision), "h:1").ok());
  EXPECT_TRUE(
      CheckServerInfo(Info("umwelt.v1", kProtocolRevision + 5), "h:1").ok());
}

TEST(CheckServerInfo, RefusesAnotherProtocol) {
  absl::Status s = CheckServerInfo(Info("umwelt.v2", 7), "h:1");
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(s.message(),
            "the server at h:1 speaks protocol 'umwelt.v2'; this client "
            "speaks umwelt.v1");
}

TEST(CheckServerInfo, RefusesAnOlderRevision) {
  absl::Status s = CheckServerInfo(Info("umwelt.v1", 0), "h:1");
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr(absl::StrCat(
                  "has protocol revision 0 of umwelt.v1; this client needs "
                  "revision ",
                  kProtocolRevision, " or later: upgrade the server")));
}

TEST(Connection, OpensToARealServer) {
  service::ServerConfig config;
  config.registry.limits.max_sessions = 7;
  testing::TestServer server(config);
  auto conn = Connection::Open({.server = server.address()});
  ASSERT_TRUE(conn.ok()) << conn.status();
  EXPECT_EQ((*conn)->server_info().protocol(), "umwelt.v1");
  EXPECT_EQ((*conn)->server_info().limits().max_sessions(), 7u);

  // The typed calls work.
  auto list = (*conn)->ListSessions();
  ASSERT_TRUE(list.ok()) << list.status();
  EXPECT_EQ(list->sessions_size(), 0);
}

TEST(Connection, ListsTheSessionsAskedForInTheirOrder) {
  testing::TestServer server;
  auto conn = Connection::Open({.server = server.address()});
  ASSERT_TRUE(conn.ok()) << conn.status();
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto created = (*conn)->CreateSession(v1::SessionConfig());
    ASSERT_TRUE(created.ok()) << created.status();
    ids.push_back(created->session().session_id());
  }
  auto all = (*conn)->ListSessions();
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->sessions_size(), 3);
  EXPECT_TRUE(all->sessions(0).has_config());

  // Each id once, in the order asked; an unknown one left out.
  v1::ListSessionsRequest request;
  for (const std::string& id :
       {ids[2], std::string("no-such-session"), ids[0], ids[2]}) {
    request.add_session_ids(id);
  }
  request.set_omit_config(true);
  auto some = (*conn)->ListSessions(request);
  ASSERT_TRUE(some.ok()) << some.status();
  ASSERT_EQ(some->sessions_size(), 2);
  EXPECT_EQ(some->sessions(0).session_id(), ids[2]);
  EXPECT_EQ(some->sessions(1).session_id(), ids[0]);
  EXPECT_FALSE(some->sessions(0).has_config());
  EXPECT_EQ(some->sessions(0).width(), all->sessions(2).width());
  EXPECT_EQ(some->sessions(0).status(), all->sessions(2).status());
}

TEST(Connection, UnreachableServerFailsFastNamingIt) {
  const std::string address = absl::StrCat("127.0.0.1:", testing::UnusedPort());
  const absl::Time start = absl::Now();
  auto conn =
      Connection::Open({.server = address, .timeout = absl::Seconds(5)});
  EXPECT_LT(absl::Now() - start, absl::Seconds(5));
  EXPECT_EQ(conn.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(std::string(conn.status().message()),
              HasSubstr(absl::StrCat("cannot reach the umwelt server at ",
                                     address, ": ")));
}

// A gRPC server that is not an umwelt server, or an umwelt server of
// another protocol, or one that does not answer in time.
class FakeServerService final : public v1::ServerService::Service {
 public:
  FakeServerService(std::string protocol, absl::Duration delay)
      : protocol_(std::move(protocol)), delay_(delay) {}
  grpc::Status GetServerInfo(grpc::ServerContext*,
                             const v1::GetServerInfoRequest*,
                             v1::GetServerInfoResponse* resp) override {
    absl::SleepFor(delay_);
    resp->set_protocol(protocol_);
    resp->set_protocol_revision(3);
    resp->set_server_version("2.0.0");
    return grpc::Status::OK;
  }

 private:
  const std::string protocol_;
  const absl::Duration delay_;
};

TEST(Connection, SomethingElseIsNotTakenForAnUmweltServer) {
  testing::GrpcServer other({});
  auto conn = Connection::Open({.server = other.address()});
  EXPECT_EQ(conn.status().code(), absl::StatusCode::kUnimplemented);
  EXPECT_THAT(std::string(conn.status().message()),
              HasSubstr("does not offer umwelt.v1.ServerService (is it an "
                        "umwelt server?)"));
}

TEST(Connection, AnotherProtocolIsRefused) {
  FakeServerService service("umwelt.v2", absl::ZeroDuration());
  testing::GrpcServer v2({&service});
  auto conn = Connection::Open({.server = v2.address()});
  EXPECT_EQ(conn.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(conn.status().message()),
              HasSubstr("speaks protocol 'umwelt.v2'"));

  // The command line says so too, and exits 1.
  testing::RunResult r =
      testing::RunCli({"--server", v2.address(), "session", "list"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("umwelt: FAILED_PRECONDITION: the server at " +
                               v2.address() + " speaks protocol 'umwelt.v2'"));
  EXPECT_EQ(r.out, "");
}

TEST(Connection, SlowServerExceedsTheDeadline) {
  FakeServerService service("umwelt.v1", absl::Milliseconds(800));
  testing::GrpcServer slow({&service});
  const absl::Time start = absl::Now();
  auto conn = Connection::Open(
      {.server = slow.address(), .timeout = absl::Milliseconds(150)});
  EXPECT_LT(absl::Now() - start, absl::Milliseconds(700));
  EXPECT_EQ(conn.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(std::string(conn.status().message()),
              HasSubstr(absl::StrCat("no answer from the umwelt server at ",
                                     slow.address(), " within 150ms")));
}

}  // namespace
}  // namespace umwelt::client
