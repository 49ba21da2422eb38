#include "tests/agents/test_support.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/text_format.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "spdlog/spdlog.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::harness::testing {
namespace {

std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 30) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(seconds));
  return ctx;
}

// The servers' info lines (a session created, an agent joined) would drown
// the tests' own output; warnings still show.
const bool kQuietServers = [] {
  spdlog::set_level(spdlog::level::warn);
  return true;
}();

}  // namespace

std::unique_ptr<service::Server> StartServer() {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(config);
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

v1::SessionConfig Config(const std::string& text) {
  v1::SessionConfig config;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &config))
      << text;
  return config;
}

std::string CreateSession(const std::string& address,
                          const v1::SessionConfig& config) {
  auto stub = v1::SessionService::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  v1::CreateSessionRequest request;
  *request.mutable_config() = config;
  v1::CreateSessionResponse response;
  grpc::Status status = stub->CreateSession(Ctx().get(), request, &response);
  EXPECT_TRUE(status.ok()) << status.error_message();
  return response.session().session_id();
}

TickLog ReadTicks(const std::string& address, const std::string& session_id) {
  auto stub = v1::SessionService::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  v1::StreamTicksRequest request;
  request.set_session_id(session_id);
  request.set_from_tick(0);
  auto ctx = Ctx();
  auto reader = stub->StreamTicks(ctx.get(), request);
  TickLog log;
  bool first = true;
  v1::StreamTicksResponse message;
  while (reader->Read(&message)) {
    if (message.has_keyframe() && first) {
      log.initial_hash = message.keyframe().state_hash();
      EXPECT_EQ(message.keyframe().tick(), 0u);
    } else if (message.has_tick()) {
      log.hashes.push_back(message.tick().state_hash());
      log.ticks.push_back(message.tick());
    }
    first = false;
  }
  grpc::Status status = reader->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
  return log;
}

TickLog ReadTicks(service::Session& session) {
  auto watcher = session.Watch(0, [] {});
  EXPECT_TRUE(watcher.ok()) << watcher.status();
  TickLog log;
  if (!watcher.ok()) return log;
  service::TickEvent event;
  bool first = true;
  while ((*watcher)->Pop(&event)) {
    if (auto* kf = std::get_if<std::shared_ptr<const v1::Keyframe>>(&event)) {
      if (first) log.initial_hash = (*kf)->state_hash();
    } else if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&event)) {
      log.hashes.push_back((*t)->state_hash());
      log.ticks.push_back(**t);
    }
    first = false;
  }
  return log;
}

std::vector<std::string> Recorder::Results() const {
  std::vector<std::string> out;
  for (const auto& r : records) {
    v1::Result result = r.result;
    result.clear_session_id();
    out.push_back(result.ShortDebugString());
  }
  return out;
}

std::unique_ptr<ElPolicy> MakeEl(uint64_t seed, double alpha) {
  el::Options options;
  options.seed = seed;
  options.alpha = alpha;
  auto policy = ElPolicy::Create(options);
  EXPECT_TRUE(policy.ok()) << policy.status();
  return policy.ok() ? *std::move(policy) : nullptr;
}

std::unique_ptr<RlPolicy> MakeRl(uint64_t seed, double scope, rl::Algo algo) {
  rl::Options options;
  options.seed = seed;
  options.scope = scope;
  options.algo = algo;
  auto policy = RlPolicy::Create(options);
  EXPECT_TRUE(policy.ok()) << policy.status();
  return policy.ok() ? *std::move(policy) : nullptr;
}

AgentRunOptions JoinOptions(const std::string& address,
                            const std::string& session_id) {
  AgentRunOptions options;
  options.link.connect.server = address;
  options.link.connect.timeout = absl::Seconds(10);
  options.link.resume.initial_backoff = absl::Milliseconds(10);
  options.link.resume.max_backoff = absl::Milliseconds(200);
  options.link.resume.give_up_after = absl::Seconds(20);
  options.link.start_timeout = absl::Seconds(60);
  options.session_id = session_id;
  return options;
}

// TcpProxy -------------------------------------------------------------------

std::unique_ptr<TcpProxy> TcpProxy::Start(const std::string& upstream) {
  std::unique_ptr<TcpProxy> proxy(new TcpProxy());
  const size_t colon = upstream.rfind(':');
  proxy->upstream_host_ = upstream.substr(0, colon);
  if (colon == std::string::npos ||
      !absl::SimpleAtoi(upstream.substr(colon + 1), &proxy->upstream_port_)) {
    ADD_FAILURE() << "not HOST:PORT: " << upstream;
    return nullptr;
  }
  proxy->listen_fd_ = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  if (bind(proxy->listen_fd_, reinterpret_cast<sockaddr*>(&addr),
           sizeof addr) != 0 ||
      listen(proxy->listen_fd_, 16) != 0) {
    ADD_FAILURE() << "the proxy cannot listen";
    return nullptr;
  }
  socklen_t len = sizeof addr;
  getsockname(proxy->listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  proxy->port_ = ntohs(addr.sin_port);
  proxy->acceptor_ = std::thread([p = proxy.get()] { p->AcceptLoop(); });
  return proxy;
}

TcpProxy::~TcpProxy() {
  stopping_ = true;
  if (acceptor_.joinable()) acceptor_.join();
  CutAll();
  std::vector<std::thread> pumps;
  {
    absl::MutexLock lock(&mu_);
    pumps.swap(pumps_);
  }
  for (auto& t : pumps) t.join();
  if (listen_fd_ >= 0) close(listen_fd_);
}

std::string TcpProxy::address() const {
  return absl::StrCat("127.0.0.1:", port_);
}

void TcpProxy::CutAll() {
  absl::MutexLock lock(&mu_);
  for (auto [a, b] : open_) {
    shutdown(a, SHUT_RDWR);
    shutdown(b, SHUT_RDWR);
    ++cuts_;
  }
}

void TcpProxy::AcceptLoop() {
  while (!stopping_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    const int client = accept(listen_fd_, nullptr, nullptr);
    if (client < 0) continue;
    const int up = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(upstream_port_));
    inet_pton(AF_INET, upstream_host_.c_str(), &addr.sin_addr);
    if (connect(up, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      close(up);
      close(client);
      continue;
    }
    const int one = 1;
    setsockopt(client, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    setsockopt(up, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    absl::MutexLock lock(&mu_);
    open_.emplace_back(client, up);
    pumps_.emplace_back([this, client, up] {
      Pump(client, up);
      absl::MutexLock lock(&mu_);
      std::erase(open_, std::make_pair(client, up));
      close(client);
      close(up);
    });
  }
}

void TcpProxy::Pump(int a, int b) {
  char buf[16384];
  while (true) {
    pollfd p[2] = {{a, POLLIN, 0}, {b, POLLIN, 0}};
    if (poll(p, 2, 100) < 0) return;
    for (int i = 0; i < 2; ++i) {
      if (p[i].revents == 0) continue;
      const int from = i == 0 ? a : b;
      const int to = i == 0 ? b : a;
      const ssize_t n = read(from, buf, sizeof buf);
      if (n <= 0) return;
      for (ssize_t off = 0; off < n;) {
        const ssize_t w =
            send(to, buf + off, static_cast<size_t>(n - off), MSG_NOSIGNAL);
        if (w <= 0) return;
        off += w;
      }
    }
  }
}

}  // namespace umwelt::harness::testing
