// Shared pieces of the remote-use tests: a throw-away PKI made by
// make_pki.sh (openssl) in a fresh directory, servers on 127.0.0.1:0 with
// TLS and tokens, and commands run in a shell with their output.
#ifndef UMWELT_TESTS_REMOTE_SUPPORT_H_
#define UMWELT_TESTS_REMOTE_SUPPORT_H_

#include <sys/types.h>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/time/time.h"
#include "client/connection.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "server/service/server.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::remote_test {

// A fresh directory under $TMPDIR (or /tmp), removed with the object.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  // Writes `text` to file(name) and returns its path.
  std::string Write(const std::string& name, const std::string& text) const;

 private:
  std::string path_;
};

// The PKI of make_pki.sh: ca.crt, server.crt/key (localhost, 127.0.0.1),
// client.crt/key (signed by ca), other-ca.crt, other-client.crt/key.
class Pki {
 public:
  // Fails the test (ADD_FAILURE) when openssl does not succeed.
  Pki();
  std::string file(const std::string& name) const { return dir_.file(name); }
  const TempDir& dir() const { return dir_; }

 private:
  TempDir dir_;
};

// A server config on 127.0.0.1:0 with TLS from `pki`; mutual TLS when
// `mutual`.
service::ServerConfig TlsConfig(const Pki& pki, bool mutual);

// Starts `config` (fails the test when it cannot).
std::unique_ptr<service::Server> Start(service::ServerConfig config);

// Client options for a TLS server of `pki`: the CA, and the client
// certificate when `client_cert`.
client::ConnectionFlags TlsFlags(const Pki& pki, const std::string& address,
                                 bool client_cert);

// A plaintext channel on a TCP connection of its own (no subchannel shared
// with other channels to the same address).
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& address);

// A client context with a 10 s deadline.
std::unique_ptr<grpc::ClientContext> Ctx();

// The turn_left experiment of the agent `j` for `tick`, with seq tick + 1.
v1::Experiment Step(const v1::JoinResponse& j, uint64_t tick);

// umwelt-server as a child process (tests/child_process.h), its first
// stdout line ("listening on ADDRESS") read back; killed with the object.
class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> args);
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Empty when the server printed no address.
  const std::string& address() const { return address_; }
  void Signal(int sig);
  // The exit status, or -1 when it has not exited within `timeout`.
  int WaitExit(absl::Duration timeout);

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
  FILE* stdout_ = nullptr;
  std::string address_;
};

// Runs `command` with /bin/sh; returns its exit status (-1 when it did not
// exit normally) and puts stdout and stderr together into *output.
int Shell(const std::string& command, std::string* output);

}  // namespace umwelt::remote_test

#endif  // UMWELT_TESTS_REMOTE_SUPPORT_H_
