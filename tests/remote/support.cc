#include "tests/remote/support.h"

#include <stdlib.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "gtest/gtest.h"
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

client::ConnectionOptions TlsFlags(const Pki& pki, const std::string& address,
                                   bool client_cert) {
  client::ConnectionOptions flags;
  flags.address = address;
  flags.tls_ca = pki.file("ca.crt");
  if (client_cert) {
    flags.tls_cert = pki.file("client.crt");
    flags.tls_key = pki.file("client.key");
  }
  return flags;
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
