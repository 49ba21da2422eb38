// Shared pieces of the remote-use tests: a throw-away PKI made by
// make_pki.sh (openssl) in a fresh directory, servers on 127.0.0.1:0 with
// TLS and tokens, and commands run in a shell with their output.
#ifndef UMWELT_TESTS_REMOTE_SUPPORT_H_
#define UMWELT_TESTS_REMOTE_SUPPORT_H_

#include <memory>
#include <string>

#include "client/connection.h"
#include "server/service/server.h"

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
client::ConnectionOptions TlsFlags(const Pki& pki, const std::string& address,
                                   bool client_cert);

// Runs `command` with /bin/sh; returns its exit status (-1 when it did not
// exit normally) and puts stdout and stderr together into *output.
int Shell(const std::string& command, std::string* output);

}  // namespace umwelt::remote_test

#endif  // UMWELT_TESTS_REMOTE_SUPPORT_H_
