// Helpers of the client tests: a real in-process server with a client of
// its own (to create sessions and drive agents), the `umwelt` binary run
// as a subprocess, and hand-made stream messages.
#ifndef UMWELT_TESTS_CLIENT_TEST_SUPPORT_H_
#define UMWELT_TESTS_CLIENT_TEST_SUPPORT_H_

#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/server.h"
#include "server/service/server.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::client::testing {

// What a finished subprocess left.
struct RunResult {
  int exit_code = -1;  // -1 when killed (timed out or by a signal)
  bool timed_out = false;
  std::string out;
  std::string err;
  absl::Duration elapsed;
};

// A child process whose stdout and stderr go to files (so that it never
// blocks on a full pipe while the test does other things).
class Subprocess {
 public:
  // Starts `args[0]` with `args`.
  static std::unique_ptr<Subprocess> Start(
      const std::vector<std::string>& args);
  // Kills the child if it still runs.
  ~Subprocess();

  // Waits for the child to exit, at most `timeout` (then kills it).
  RunResult Wait(absl::Duration timeout);
  // What the child has written to stdout so far.
  std::string OutputSoFar() const;
  pid_t pid() const { return pid_; }

 private:
  Subprocess() = default;
  pid_t pid_ = -1;
  bool reaped_ = false;
  std::string out_path_;
  std::string err_path_;
  absl::Time started_;
};

// Runs the `umwelt` binary with `args` and waits for it.
RunResult RunCli(const std::vector<std::string>& args,
                 absl::Duration timeout = absl::Seconds(20));
// Starts the `umwelt` binary with `args`.
std::unique_ptr<Subprocess> StartCli(const std::vector<std::string>& args);

// `text` split into lines (without the '\n's; no empty last line).
std::vector<std::string> Lines(const std::string& text);

// Writes `contents` to a new file in the test's temporary directory whose
// name ends with `suffix`, and returns its path.
std::string WriteTempFile(const std::string& suffix,
                          const std::string& contents);

// A TCP port on 127.0.0.1 on which nothing listens (bound, then closed).
int UnusedPort();

// A plain gRPC server on 127.0.0.1:0 offering `services` (none: a server
// that knows no umwelt service). The services must outlive it.
class GrpcServer {
 public:
  explicit GrpcServer(const std::vector<grpc::Service*>& services);
  ~GrpcServer();
  std::string address() const;

 private:
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

// A real umwelt server on 127.0.0.1:0 and a client for the test's own
// calls (every call with a deadline).
class TestServer {
 public:
  explicit TestServer(service::ServerConfig config = {});
  ~TestServer();

  const std::string& address() const { return server_->address(); }
  service::Server& server() { return *server_; }

  // Creates a session; fails the test on error.
  v1::SessionInfo Create(const v1::SessionConfig& config);
  v1::SessionInfo Get(const std::string& session_id);
  v1::JoinResponse Join(const std::string& session_id,
                        const std::string& name = "test agent");
  // One experiment for the agent's next tick; advances `*next_tick` and
  // `*seq` when it is answered.
  absl::StatusOr<v1::Result> Experiment(const v1::JoinResponse& agent,
                                        uint64_t* next_tick, uint64_t* seq,
                                        v1::ExperimentType type);
  // Every message of StreamTicks(session_id, from_tick) up to and
  // including the StreamEnd (the session must have ended).
  std::vector<v1::StreamTicksResponse> StreamAll(const std::string& session_id,
                                                 uint64_t from_tick);
  // The first message of StreamTicks(session_id) (the current keyframe).
  v1::Keyframe CurrentKeyframe(const std::string& session_id);

  v1::SessionService::Stub& sessions() { return *sessions_; }

 private:
  std::unique_ptr<service::Server> server_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
};

// A keyframe of session "s-test" for the maze `maze_text`, at `tick`,
// RUNNING, with the given food and no bodies.
v1::Keyframe MakeKeyframe(const std::string& maze_text, uint64_t tick,
                          const std::vector<std::pair<int, int>>& food);
// Adds an enactive body to `keyframe`.
void AddBody(v1::Keyframe* keyframe, const std::string& agent_id, int x, int y,
             v1::Heading heading);
// A tick of session "s-test"; add events with AddEvent.
v1::Tick MakeTick(uint64_t tick);
// Adds an event (and the agent's score) to `tick`.
v1::AgentEvent* AddEvent(v1::Tick* tick, const std::string& agent_id,
                         v1::ExperimentType experiment, bool success, int x,
                         int y, v1::Heading heading, uint64_t food = 0,
                         uint64_t bumps = 0, uint64_t steps = 0);

}  // namespace umwelt::client::testing

#endif  // UMWELT_TESTS_CLIENT_TEST_SUPPORT_H_
