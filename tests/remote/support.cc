#include "tests/remote/support.h"

#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "absl/time/clock.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "tests/child_process.h"
#include "tests/paths.h"

namespace umwelt::remote_test {

TempDir::TempDir() {
  const char* base = getenv("TMPDIR");
  std::string pattern =
      std::string(base != nullptr && *base ? base : "/tmp") + "/umwelt-XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) {
    ADD_FAILURE() << "mkdtemp " << pattern << " failed";
  }
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string TempDir::Write(const std::string& name,
                           const std::string& text) const {
  std::ofstream(file(name), std::ios::binary) << text;
  return file(name);
}

Pki::Pki() {
  std::string output;
  const int code =
      Shell(std::string(UMWELT_MAKE_PKI) + " " + dir_.path(), &output);
  if (code != 0)
    ADD_FAILURE() << "make_pki.sh failed (" << code << "): " << output;
}

service::ServerConfig TlsConfig(const Pki& pki, bool mutual) {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  service::TlsConfig tls;
  tls.cert_file = pki.file("server.crt");
  tls.key_file = pki.file("server.key");
  if (mutual) tls.client_ca_file = pki.file("ca.crt");
  config.tls = tls;
  return config;
}

std::unique_ptr<service::Server> Start(service::ServerConfig config) {
  auto server = service::Server::Start(std::move(config));
  if (!server.ok()) {
    ADD_FAILURE() << server.status();
    return nullptr;
  }
  return *std::move(server);
}

client::ConnectionFlags TlsFlags(const Pki& pki, const std::string& address,
                                 bool client_cert) {
  client::ConnectionFlags flags;
  flags.address = address;
  flags.tls_ca = pki.file("ca.crt");
  if (client_cert) {
    flags.tls_cert = pki.file("client.crt");
    flags.tls_key = pki.file("client.key");
  }
  return flags;
}

// A channel on a TCP connection of its own.
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(),
                                   args);
}

std::unique_ptr<grpc::ClientContext> Ctx() {
  auto ctx = std::make_unique<grpc::ClientContext>();
  client::SetDeadline(ctx.get(), absl::Seconds(10));
  return ctx;
}

v1::Experiment Step(const v1::JoinResponse& j, uint64_t tick) {
  v1::Experiment e;
  e.set_session_id(j.session_id());
  e.set_agent_id(j.agent_id());
  e.set_agent_token(j.agent_token());
  e.set_tick(tick);
  e.set_seq(tick + 1);
  e.set_experiment(v1::EXPERIMENT_TYPE_TURN_LEFT);
  return e;
}

ServerProcess::ServerProcess(std::vector<std::string> args) {
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) return;
  args.insert(args.begin(), UMWELT_SERVER_PATH);
  pid_ = test_child::Spawn(args, {.out = out[1]});
  close(out[1]);
  stdout_ = fdopen(out[0], "r");
  char line[256] = {};
  if (stdout_ != nullptr && fgets(line, sizeof line, stdout_) != nullptr) {
    std::string l(line);
    const std::string prefix = "listening on ";
    if (l.rfind(prefix, 0) == 0) {
      address_ = l.substr(prefix.size(), l.find('\n') - prefix.size());
    }
  }
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0 && !waited_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  if (stdout_ != nullptr) fclose(stdout_);
}

void ServerProcess::Signal(int sig) { kill(pid_, sig); }

int ServerProcess::WaitExit(absl::Duration timeout) {
  const absl::Time until = absl::Now() + timeout;
  while (absl::Now() < until) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      waited_ = true;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    }
    absl::SleepFor(absl::Milliseconds(20));
  }
  return -1;
}

int Shell(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0)
    output->append(buffer, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace umwelt::remote_test
