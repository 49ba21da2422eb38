// Shared pieces of the agents tests: a real server on 127.0.0.1:0, session
// creation, reading a session's ticks back, policies with the paper's
// settings, and a TCP proxy whose connections a test can cut.
#ifndef UMWELT_TESTS_AGENTS_TEST_SUPPORT_H_
#define UMWELT_TESTS_AGENTS_TEST_SUPPORT_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "agents/harness/play.h"
#include "agents/harness/policies.h"
#include "agents/harness/run.h"
#include "server/service/server.h"
#include "server/service/session.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::harness::testing {

// A server on 127.0.0.1:0 (fails the test when it cannot start).
std::unique_ptr<service::Server> StartServer();

// A config in text format, e.g. "seed: 3 tick_limit: 200".
v1::SessionConfig Config(const std::string& text);

// Creates a session over gRPC and returns its id ("" after a test failure).
std::string CreateSession(const std::string& address,
                          const v1::SessionConfig& config);

// The state hash after every tick of an ended session, from its tick
// stream (StreamTicks from tick 0); the events of every tick with them.
struct TickLog {
  uint64_t initial_hash = 0;  // of S_0
  std::vector<uint64_t> hashes;
  std::vector<v1::Tick> ticks;
};
TickLog ReadTicks(const std::string& address, const std::string& session_id);
// The same, from a session in this process (Session::Watch).
TickLog ReadTicks(service::Session& session);

// Keeps every TickRecord (and so every Result) Play reports.
class Recorder final : public PlayObserver {
 public:
  void OnTick(const TickRecord& record) override { records.push_back(record); }
  void OnWindow(const WindowReport& window) override {
    windows.push_back(window);
  }
  // The Results without their session id, which differs between sessions.
  std::vector<std::string> Results() const;

  std::vector<TickRecord> records;
  std::vector<WindowReport> windows;
};

std::unique_ptr<ElPolicy> MakeEl(uint64_t seed, double alpha = 0);
std::unique_ptr<RlPolicy> MakeRl(uint64_t seed, double scope,
                                 rl::Algo algo = rl::Algo::kPlanner);

// Options for Run against `address`, joining `session_id`, with short
// timeouts and backoffs fit for tests.
AgentRunOptions JoinOptions(const std::string& address,
                            const std::string& session_id);

// A TCP forwarder from 127.0.0.1:<port()> to an upstream HOST:PORT, one
// connection upstream per connection accepted. CutAll() shuts every open
// connection down at once, as a network failure would; new connections
// are accepted afterwards. Thread-safe.
class TcpProxy {
 public:
  static std::unique_ptr<TcpProxy> Start(const std::string& upstream);
  ~TcpProxy();
  std::string address() const;
  void CutAll();
  // Connections cut so far.
  int cuts() const { return cuts_.load(); }

 private:
  TcpProxy() = default;
  void AcceptLoop();
  static void Pump(int a, int b);

  int listen_fd_ = -1;
  int port_ = 0;
  std::string upstream_host_;
  int upstream_port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<int> cuts_{0};
  std::thread acceptor_;
  absl::Mutex mu_;
  std::vector<std::thread> pumps_ ABSL_GUARDED_BY(mu_);
  // Open connections: client and upstream file descriptors.
  std::vector<std::pair<int, int>> open_ ABSL_GUARDED_BY(mu_);
};

}  // namespace umwelt::harness::testing

#endif  // UMWELT_TESTS_AGENTS_TEST_SUPPORT_H_
