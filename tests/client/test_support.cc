#include "tests/client/test_support.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/connection.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "gtest/gtest.h"
#include "tests/child_process.h"
#include "tests/paths.h"

namespace umwelt::client::testing {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TempPath(const std::string& suffix) {
  static std::atomic<int> counter{0};
  return absl::StrCat(::testing::TempDir(), "/client_test_", getpid(), "_",
                      counter++, suffix);
}

}  // namespace

std::unique_ptr<Subprocess> Subprocess::Start(
    const std::vector<std::string>& args) {
  std::unique_ptr<Subprocess> p(new Subprocess());
  p->out_path_ = TempPath(".out");
  p->err_path_ = TempPath(".err");
  const int flags = O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC;
  test_child::Stdio stdio = {.in = open("/dev/null", O_RDONLY | O_CLOEXEC),
                             .out = open(p->out_path_.c_str(), flags, 0644),
                             .err = open(p->err_path_.c_str(), flags, 0644)};
  p->started_ = absl::Now();
  if (stdio.in >= 0 && stdio.out >= 0 && stdio.err >= 0) {
    p->pid_ = test_child::Spawn(args, stdio);
  }
  const int error = errno;
  for (int fd : {stdio.in, stdio.out, stdio.err}) {
    if (fd >= 0) close(fd);
  }
  if (p->pid_ < 0) {
    ADD_FAILURE() << "cannot start " << args[0] << ": " << strerror(error);
    p->reaped_ = true;
  }
  return p;
}

Subprocess::~Subprocess() {
  if (!reaped_ && pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

RunResult Subprocess::Wait(absl::Duration timeout) {
  RunResult r;
  if (pid_ <= 0) return r;  // it never started (already reported)
  const absl::Time deadline = absl::Now() + timeout;
  int status = 0;
  while (!reaped_) {
    const pid_t got = waitpid(pid_, &status, WNOHANG);
    if (got == pid_) {
      reaped_ = true;
      break;
    }
    if (absl::Now() > deadline) {
      r.timed_out = true;
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      reaped_ = true;
      break;
    }
    absl::SleepFor(absl::Milliseconds(2));
  }
  r.elapsed = absl::Now() - started_;
  if (!r.timed_out && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  r.out = ReadFile(out_path_);
  r.err = ReadFile(err_path_);
  return r;
}

std::string Subprocess::OutputSoFar() const { return ReadFile(out_path_); }

RunResult RunCli(const std::vector<std::string>& args, absl::Duration timeout) {
  std::vector<std::string> argv = {UMWELT_CLI_PATH};
  argv.insert(argv.end(), args.begin(), args.end());
  return Subprocess::Start(argv)->Wait(timeout);
}

std::unique_ptr<Subprocess> StartCli(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {UMWELT_CLI_PATH};
  argv.insert(argv.end(), args.begin(), args.end());
  return Subprocess::Start(argv);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines = absl::StrSplit(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  return lines;
}

std::string WriteTempFile(const std::string& suffix,
                          const std::string& contents) {
  const std::string path = TempPath(suffix);
  std::ofstream(path, std::ios::binary) << contents;
  return path;
}

int UnusedPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

GrpcServer::GrpcServer(const std::vector<grpc::Service*>& services) {
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                           &port_);
  for (grpc::Service* service : services) builder.RegisterService(service);
  server_ = builder.BuildAndStart();
  if (server_ == nullptr) ADD_FAILURE() << "cannot start a gRPC server";
}

GrpcServer::~GrpcServer() {
  if (server_ == nullptr) return;
  server_->Shutdown(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(100));
}

std::string GrpcServer::address() const {
  return absl::StrCat("127.0.0.1:", port_);
}

TestServer::TestServer(service::ServerConfig config) {
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(std::move(config));
  if (!server.ok()) {
    ADD_FAILURE() << "cannot start the server: " << server.status();
    std::abort();
  }
  server_ = *std::move(server);
  auto channel = grpc::CreateChannel(server_->address(),
                                     grpc::InsecureChannelCredentials());
  sessions_ = v1::SessionService::NewStub(channel);
  agents_ = v1::AgentService::NewStub(channel);
}

TestServer::~TestServer() { server_->Shutdown(absl::Milliseconds(200)); }

v1::SessionInfo TestServer::Create(const v1::SessionConfig& config) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::CreateSessionRequest req;
  *req.mutable_config() = config;
  v1::CreateSessionResponse resp;
  grpc::Status s = sessions_->CreateSession(&ctx, req, &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return resp.session();
}

v1::SessionInfo TestServer::Get(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::GetSessionRequest req;
  req.set_session_id(session_id);
  v1::GetSessionResponse resp;
  grpc::Status s = sessions_->GetSession(&ctx, req, &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return resp.session();
}

v1::JoinResponse TestServer::Join(const std::string& session_id,
                                  const std::string& name) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::JoinRequest req;
  req.set_session_id(session_id);
  req.set_name(name);
  v1::JoinResponse resp;
  grpc::Status s = agents_->Join(&ctx, req, &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return resp;
}

absl::StatusOr<v1::Result> TestServer::Experiment(const v1::JoinResponse& agent,
                                                  uint64_t* next_tick,
                                                  uint64_t* seq,
                                                  v1::ExperimentType type) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::ExperimentRequest req;
  v1::Experiment* e = req.mutable_experiment();
  e->set_session_id(agent.session_id());
  e->set_agent_id(agent.agent_id());
  e->set_agent_token(agent.agent_token());
  e->set_tick(*next_tick);
  e->set_seq(*seq + 1);
  e->set_experiment(type);
  v1::ExperimentResponse resp;
  grpc::Status s = agents_->Experiment(&ctx, req, &resp);
  if (!s.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(s.error_code()),
                        s.error_message());
  }
  *next_tick = resp.result().tick() + 1;
  *seq += 1;
  return resp.result();
}

std::vector<v1::StreamTicksResponse> TestServer::StreamAll(
    const std::string& session_id, uint64_t from_tick) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::StreamTicksRequest req;
  req.set_session_id(session_id);
  req.set_from_tick(from_tick);
  auto reader = sessions_->StreamTicks(&ctx, req);
  std::vector<v1::StreamTicksResponse> out;
  v1::StreamTicksResponse msg;
  while (reader->Read(&msg)) out.push_back(msg);
  grpc::Status s = reader->Finish();
  EXPECT_TRUE(s.ok()) << s.error_message();
  return out;
}

v1::Keyframe TestServer::CurrentKeyframe(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(10));
  v1::StreamTicksRequest req;
  req.set_session_id(session_id);
  auto reader = sessions_->StreamTicks(&ctx, req);
  v1::StreamTicksResponse msg;
  const bool got = reader->Read(&msg);
  EXPECT_TRUE(got && msg.has_keyframe());
  ctx.TryCancel();
  static_cast<void>(reader->Finish());  // CANCELLED: we stopped reading
  return msg.keyframe();
}

v1::Keyframe MakeKeyframe(const std::string& maze_text, uint64_t tick,
                          const std::vector<std::pair<int, int>>& food) {
  v1::Keyframe kf;
  kf.set_session_id("s-test");
  kf.set_tick(tick);
  kf.set_maze_text(maze_text);
  const std::vector<std::string> rows = Lines(maze_text);
  kf.set_height(static_cast<uint32_t>(rows.size()));
  kf.set_width(rows.empty() ? 0 : static_cast<uint32_t>(rows[0].size()));
  for (const auto& [x, y] : food) {
    v1::Position* p = kf.add_food();
    p->set_x(x);
    p->set_y(y);
  }
  kf.set_status(v1::EPISODE_STATUS_RUNNING);
  return kf;
}

void AddBody(v1::Keyframe* keyframe, const std::string& agent_id, int x, int y,
             v1::Heading heading) {
  v1::BodyState* b = keyframe->add_bodies();
  b->set_agent_id(agent_id);
  b->mutable_position()->set_x(x);
  b->mutable_position()->set_y(y);
  b->set_heading(heading);
  b->mutable_score()->set_agent_id(agent_id);
  b->set_active(true);
  b->mutable_spec()->mutable_enactive();
}

v1::Tick MakeTick(uint64_t tick) {
  v1::Tick t;
  t.set_session_id("s-test");
  t.set_tick(tick);
  t.set_status(v1::EPISODE_STATUS_RUNNING);
  return t;
}

v1::AgentEvent* AddEvent(v1::Tick* tick, const std::string& agent_id,
                         v1::ExperimentType experiment, bool success, int x,
                         int y, v1::Heading heading, uint64_t food,
                         uint64_t bumps, uint64_t steps) {
  v1::AgentEvent* ev = tick->add_events();
  ev->set_agent_id(agent_id);
  ev->set_experiment(experiment);
  ev->set_success(success);
  ev->set_idle(experiment == v1::EXPERIMENT_TYPE_UNSPECIFIED);
  ev->mutable_position()->set_x(x);
  ev->mutable_position()->set_y(y);
  ev->set_heading(heading);
  v1::AgentScore* s = tick->add_scores();
  s->set_agent_id(agent_id);
  s->set_food(food);
  s->set_bumps(bumps);
  s->set_steps(steps);
  return ev;
}

}  // namespace umwelt::client::testing
