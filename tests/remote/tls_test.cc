// TLS end to end, with certificates made at test time (make_pki.sh): the
// server refuses plaintext off loopback and names bad files; agents play
// through TLS; a wrong CA, a missing or a stranger's client certificate,
// and plaintext against TLS fail with messages that say what is wrong.
#include <future>
#include <string>
#include <thread>

#include "agents/harness/policies.h"
#include "agents/harness/run.h"
#include "client/connection.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/agents/test_support.h"
#include "tests/paths.h"
#include "tests/remote/support.h"

namespace umwelt::remote_test {
namespace {

using ::testing::HasSubstr;

std::string Message(const absl::Status& s) { return std::string(s.message()); }

TEST(ServerListen, RefusesPlaintextOffLoopbackUnlessInsecureListen) {
  for (const char* listen : {"0.0.0.0:0", "[::]:0", "192.0.2.1:0"}) {
    service::ServerConfig config;
    config.listen = listen;
    auto server = service::Server::Start(config);
    ASSERT_FALSE(server.ok()) << listen;
    EXPECT_EQ(server.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(Message(server.status()), HasSubstr("without TLS"));
    EXPECT_THAT(Message(server.status()), HasSubstr("--insecure-listen"));
  }
  for (const char* listen : {"127.0.0.1:0", "127.0.0.2:0", "[::1]:0"}) {
    service::ServerConfig config;
    config.listen = listen;
    auto server = service::Server::Start(config);
    EXPECT_TRUE(server.ok()) << listen << ": " << server.status();
  }
  service::ServerConfig config;
  config.listen = "0.0.0.0:0";
  config.insecure_listen = true;
  auto server = service::Server::Start(config);
  ASSERT_TRUE(server.ok()) << server.status();
  EXPECT_FALSE((*server)->tls());
}

// Secure by default: off loopback, TLS alone is not enough; someone must
// hold the keys to the sessions (an admin token or client certificates),
// unless open_admin (--open-admin) says otherwise.
TEST(ServerListen, TlsOffLoopbackNeedsAnAdminTokenOrClientCertificates) {
  Pki pki;
  service::ServerConfig open = TlsConfig(pki, false);
  open.listen = "0.0.0.0:0";
  auto refused = service::Server::Start(open);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(Message(refused.status()), HasSubstr("no admin token"));
  EXPECT_THAT(Message(refused.status()), HasSubstr("--admin-token-file"));
  EXPECT_THAT(Message(refused.status()), HasSubstr("--open-admin"));
  // On loopback nothing changes.
  service::ServerConfig local = TlsConfig(pki, false);
  EXPECT_TRUE(service::Server::Start(local).ok());

  service::ServerConfig with_token = open;
  with_token.admin_token = "0123456789abcdef0123456789abcdef";
  service::ServerConfig mutual = TlsConfig(pki, true);
  mutual.listen = "0.0.0.0:0";
  service::ServerConfig said_so = open;
  said_so.open_admin = true;
  for (auto* config : {&with_token, &mutual, &said_so}) {
    auto server = service::Server::Start(*config);
    ASSERT_TRUE(server.ok()) << server.status();
    EXPECT_TRUE((*server)->tls());
  }
}

TEST(ServerListen, BadTlsFilesAreNamed) {
  Pki pki;
  TempDir dir;
  const std::string garbage = dir.Write("garbage.pem", "not a certificate\n");
  struct Case {
    std::string cert, key, client_ca, flag, file, says;
  } cases[] = {
      {dir.file("missing.crt"), pki.file("server.key"), "", "--tls-cert",
       dir.file("missing.crt"), "No such file"},
      {garbage, pki.file("server.key"), "", "--tls-cert", garbage,
       "no PEM certificate"},
      {pki.file("server.crt"), garbage, "", "--tls-key", garbage,
       "no unencrypted PEM private key"},
      {pki.file("server.crt"), pki.file("client.key"), "", "--tls-key",
       pki.file("client.key"), "is not the private key of the certificate"},
      {pki.file("server.crt"), pki.file("server.key"), garbage,
       "--tls-client-ca", garbage, "no PEM certificate"},
  };
  for (const Case& c : cases) {
    service::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.tls = service::TlsConfig{c.cert, c.key, c.client_ca};
    auto server = service::Server::Start(config);
    ASSERT_FALSE(server.ok()) << c.flag;
    EXPECT_EQ(server.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(Message(server.status()), HasSubstr(c.flag + " " + c.file));
    EXPECT_THAT(Message(server.status()), HasSubstr(c.says));
  }
}

TEST(ClientFlags, BadFilesAreNamed) {
  Pki pki;
  TempDir dir;
  client::ConnectionFlags flags = TlsFlags(pki, "127.0.0.1:1", true);
  flags.tls_ca = dir.Write("ca.pem", "-----BEGIN NOTHING-----\n");
  auto r = client::ResolveConnection(flags, absl::Seconds(1));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(Message(r.status()), HasSubstr("--tls-ca " + flags.tls_ca));

  flags = TlsFlags(pki, "127.0.0.1:1", true);
  flags.tls_key = pki.file("server.key");
  r = client::ResolveConnection(flags, absl::Seconds(1));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(Message(r.status()), HasSubstr("--tls-key " + flags.tls_key));

  flags = TlsFlags(pki, "127.0.0.1:1", false);
  flags.admin_token_file = dir.Write("empty.token", "\n");
  r = client::ResolveConnection(flags, absl::Seconds(1));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(Message(r.status()), HasSubstr("--admin-token-file"));
  EXPECT_THAT(Message(r.status()), HasSubstr("holds no token"));
}

// An EL and an RL agent share a lockstep session through TLS.
void PlayBothAgents(bool mutual) {
  Pki pki;
  auto server = Start(TlsConfig(pki, mutual));
  ASSERT_NE(server, nullptr);
  auto connect = client::ResolveConnection(
      TlsFlags(pki, server->address(), mutual), absl::Seconds(10));
  ASSERT_TRUE(connect.ok()) << connect.status();
  auto conn = client::Connection::Open(*connect);
  ASSERT_TRUE(conn.ok()) << conn.status();
  v1::SessionConfig config;
  config.set_agents(2);
  config.set_tick_limit(300);
  config.set_seed(5);
  auto created = (*conn)->CreateSession(config);
  ASSERT_TRUE(created.ok()) << created.status();
  const std::string id = created->session().session_id();

  auto play = [&](harness::Policy* policy) {
    harness::AgentRunOptions options =
        harness::testing::JoinOptions(server->address(), id);
    options.link.connect = *connect;
    return harness::Run(*policy, options);
  };
  auto el = harness::testing::MakeEl(3);
  auto rl = harness::testing::MakeRl(4, 10);
  auto el_report = std::async(std::launch::async, play, el.get());
  auto rl_report = std::async(std::launch::async, play, rl.get());
  for (auto* f : {&el_report, &rl_report}) {
    absl::StatusOr<harness::Report> r = f->get();
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->status, v1::EPISODE_STATUS_TRUNCATED);
    EXPECT_EQ(r->totals.ticks, 300u);
  }
}

TEST(TlsEndToEnd, ElAndRlAgentsPlayThroughTls) { PlayBothAgents(false); }

TEST(TlsEndToEnd, ElAndRlAgentsPlayThroughMutualTls) { PlayBothAgents(true); }

absl::Status OpenWith(const client::ConnectionFlags& flags) {
  auto connect = client::ResolveConnection(flags, absl::Seconds(5));
  if (!connect.ok()) return connect.status();
  auto conn = client::Connection::Open(*connect);
  return conn.status();
}

TEST(TlsEndToEnd, WrongCaFailsWithAClearMessage) {
  Pki pki;
  auto server = Start(TlsConfig(pki, false));
  ASSERT_NE(server, nullptr);
  client::ConnectionFlags flags = TlsFlags(pki, server->address(), false);
  flags.tls_ca = pki.file("other-ca.crt");
  absl::Status s = OpenWith(flags);
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(Message(s), HasSubstr(server->address()));
  EXPECT_THAT(Message(s), HasSubstr("TLS handshake failed"));
  EXPECT_THAT(Message(s), HasSubstr("not signed by a CA in --tls-ca"));
}

TEST(TlsEndToEnd, WrongServerNameFails) {
  Pki pki;
  auto server = Start(TlsConfig(pki, false));
  ASSERT_NE(server, nullptr);
  client::ConnectionFlags flags = TlsFlags(pki, server->address(), false);
  flags.tls_server_name = "umwelt.example.org";
  absl::Status s = OpenWith(flags);
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(Message(s), HasSubstr("TLS handshake failed"));
  flags.tls_server_name = "localhost";  // in the certificate
  EXPECT_TRUE(OpenWith(flags).ok());
}

TEST(TlsEndToEnd, MutualTlsRefusesClientsWithoutAnAcceptedCertificate) {
  Pki pki;
  auto server = Start(TlsConfig(pki, true));
  ASSERT_NE(server, nullptr);
  absl::Status none = OpenWith(TlsFlags(pki, server->address(), false));
  EXPECT_EQ(none.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(Message(none), HasSubstr("may require a client certificate"));

  client::ConnectionFlags stranger = TlsFlags(pki, server->address(), true);
  stranger.tls_cert = pki.file("other-client.crt");
  stranger.tls_key = pki.file("other-client.key");
  absl::Status refused = OpenWith(stranger);
  EXPECT_EQ(refused.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(Message(refused), HasSubstr("may not accept the client"));

  EXPECT_TRUE(OpenWith(TlsFlags(pki, server->address(), true)).ok());
  // Nothing of the refused attempts changed the server.
  EXPECT_TRUE(server->registry().List().empty());
}

TEST(TlsEndToEnd, PlaintextClientOfATlsServerIsToldAboutTls) {
  Pki pki;
  auto server = Start(TlsConfig(pki, false));
  ASSERT_NE(server, nullptr);
  client::ConnectionFlags flags;
  flags.address = server->address();
  absl::Status s = OpenWith(flags);
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(Message(s), HasSubstr("--tls-ca"));
}

// The binaries and the example agents in other languages, through TLS.
class TlsBinaries : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = Start(TlsConfig(pki_, true));
    ASSERT_NE(server_, nullptr);
    tls_ = " --server " + server_->address() + " --tls-ca " +
           pki_.file("ca.crt") + " --tls-cert " + pki_.file("client.crt") +
           " --tls-key " + pki_.file("client.key");
  }
  Pki pki_;
  std::unique_ptr<service::Server> server_;
  std::string tls_;
};

TEST_F(TlsBinaries, ElAndRlBinariesPlayThroughMutualTls) {
  std::string out;
  ASSERT_EQ(Shell(std::string(UMWELT_CLI_PATH) + tls_ +
                      " session create --agents 2 --ticks 200 --seed 3",
                  &out),
            0)
      << out;
  const std::string id = out.substr(0, out.find('\n'));
  auto el = std::async(std::launch::async, [&] {
    std::string o;
    int c = Shell(std::string(UMWELT_EL_PATH) + tls_ + " --session " + id, &o);
    return std::make_pair(c, o);
  });
  std::string rl_out;
  EXPECT_EQ(
      Shell(std::string(UMWELT_RL_PATH) + tls_ + " --session " + id, &rl_out),
      0)
      << rl_out;
  auto [el_code, el_out] = el.get();
  EXPECT_EQ(el_code, 0) << el_out;
  ASSERT_EQ(
      Shell(std::string(UMWELT_CLI_PATH) + tls_ + " session show " + id, &out),
      0)
      << out;
  EXPECT_THAT(out, HasSubstr("TRUNCATED"));
  EXPECT_THAT(out, HasSubstr("200"));
}

TEST_F(TlsBinaries, CliWithoutClientCertificateExitsWithTheReason) {
  std::string out;
  EXPECT_EQ(
      Shell(std::string(UMWELT_CLI_PATH) + " --server " + server_->address() +
                " --tls-ca " + pki_.file("ca.crt") + " server-info",
            &out),
      1);
  EXPECT_THAT(out, HasSubstr("may require a client certificate"));
}

TEST_F(TlsBinaries, PythonAgentPlaysThroughMutualTls) {
  std::string out;
  EXPECT_EQ(Shell("/usr/bin/python3 " + std::string(UMWELT_PY_AGENT) + tls_ +
                      " --stubs " + UMWELT_PY_STUBS + " --create --ticks 100",
                  &out),
            0)
      << out;
  EXPECT_EQ(Shell("/usr/bin/python3 " + std::string(UMWELT_PY_AGENT) +
                      " --server " + server_->address() + " --tls-ca " +
                      pki_.file("other-ca.crt") + " --stubs " +
                      UMWELT_PY_STUBS + " --create --ticks 100 --timeout 3",
                  &out),
            1)
      << out;
}

TEST_F(TlsBinaries, NodeAgentPlaysThroughMutualTls) {
  std::string out;
  EXPECT_EQ(Shell("node " + std::string(UMWELT_NODE_AGENT) + tls_ +
                      " --create --ticks 100",
                  &out),
            0)
      << out;
  EXPECT_EQ(
      Shell("node " + std::string(UMWELT_NODE_AGENT) + " --server " +
                server_->address() + " --tls-ca " + pki_.file("other-ca.crt") +
                " --create --ticks 100 --timeout 3",
            &out),
      1)
      << out;
}

}  // namespace
}  // namespace umwelt::remote_test
